#pragma once
/// @file
/// Output of trocar-bench: the Markdown table beside the paper's Table 2, JSON, and gnuplot
/// figures equivalent to Figures 8–23.

#include <iosfwd>
#include <string>
#include <vector>

#include "scenario.hpp"

namespace trocar::bench {

void print_markdown(std::ostream& out, const std::vector<ScenarioResult>& results, double seconds);
void print_json(std::ostream& out, const std::vector<ScenarioResult>& results);
/// Writes one CSV per scenario and PNGs (gnuplot). @return false if gnuplot failed.
bool write_plots(const std::string& dir, const std::vector<ScenarioResult>& results,
                 std::ostream& log);

}  // namespace trocar::bench
