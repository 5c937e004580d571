#pragma once
/// @file
/// One row of the trocar-perf table: a figure beside the limit measured in the same run, their
/// ratio and the target (a goal, never asserted), or the reason it was not measured.

#include <optional>
#include <ostream>
#include <string>
#include <vector>

namespace trocar::perf {

struct Row {
  std::string id;      ///< stable key (the CTest check looks rows up by it)
  std::string group;   ///< table section: "wake-up", "compute", ...
  std::string metric;  ///< what is measured, in words
  std::optional<double> figure;
  std::string unit;
  std::optional<double> limit;  ///< the machine's own limit, same run, same unit as the figure
  std::string limit_text;       ///< what the limit is (or why there is none)
  std::optional<double> ratio;  ///< usually figure / limit
  std::string target;           ///< the issue's goal, printed only
  std::string not_measured;     ///< non-empty: why there is no figure
  std::string note;
};

/// Everything a run prints besides the rows.
struct RunInfo {
  std::string command;
  std::string date_utc;
  std::string machine;
  std::string load_before;
  std::string load_after;
  double wall_s = 0.0;
  bool short_mode = false;
};

void print_markdown(std::ostream& out, const RunInfo& info, const std::vector<Row>& rows);
void print_json(std::ostream& out, const RunInfo& info, const std::vector<Row>& rows);

/// "12.3" with `digits` significant digits, "—" for none.
std::string format_number(std::optional<double> v, int digits = 3);

}  // namespace trocar::perf
