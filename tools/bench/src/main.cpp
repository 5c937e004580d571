// trocar-bench paper: every scenario of issue 3 (square/sawtooth × raw/smoothed × pd /
// pd_adaptive_gains / adaptive / computed_torque on joints 10–11), offline and deterministic,
// printed beside the paper's Table 2.

#include <CLI/CLI.hpp>

#include <chrono>
#include <iostream>
#include <vector>

#include "report.hpp"
#include "scenario.hpp"
#include "trocar/control/config.hpp"
#include "trocar/plant/config.hpp"

namespace {

constexpr int kUsageError = 2;

}  // namespace

int main(int argc, char** argv) {
  using namespace trocar;
  CLI::App app{"trocar-bench: offline benchmarks of the trocar controllers on the simulated arm"};
  app.require_subcommand(1);
  CLI::App* paper = app.add_subcommand("paper", "Table 2 / Figures 8–23 of the paper, and the baselines");
  std::string plant_file, reference = "all", strategy = "all", plot_dir;
  double amplitude = 0.5, period = 2.0, duration = 0.0, prefilter = 25.0;
  std::uint64_t seed = 1;
  bool json = false;
  paper->add_option("--plant", plant_file, "plant YAML (default: the built-in laparoscopic arm)");
  paper->add_option("--reference", reference, "square|sawtooth|sine|chirp|all (all = square and sawtooth)")
      ->check(CLI::IsMember({"square", "sawtooth", "sine", "chirp", "all"}));
  paper->add_option("--amplitude", amplitude, "reference amplitude [rad]")->check(CLI::Range(1e-6, 3.0));
  paper->add_option("--period", period, "reference period [s]")->check(CLI::Range(0.05, 1000.0));
  paper->add_option("--duration", duration, "run length [s] (default 6 periods)")->check(CLI::Range(0.0, 10000.0));
  paper->add_option("--prefilter", prefilter, "ω of the smoothing prefilter ω⁴/(s+ω)⁴ [rad/s]")
      ->check(CLI::Range(0.1, 1000.0));
  paper->add_option("--seed", seed, "seed of the network weights (and sensor noise)");
  paper->add_option("--strategy", strategy, "pd|pd_adaptive_gains|adaptive|computed_torque|all")
      ->check(CLI::IsMember({"pd", "pd_adaptive_gains", "adaptive", "computed_torque", "all"}));
  paper->add_flag("--json", json, "print JSON rows instead of the Markdown table");
  paper->add_option("--plot", plot_dir, "write CSV files and gnuplot PNG figures into DIR");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return kUsageError;
  }
  if (duration <= 0.0) duration = 6.0 * period;
  if (duration < 2.0 * period) {
    std::cerr << "trocar-bench: --duration " << duration << " must cover the two steady-state periods (>= "
              << 2.0 * period << " s)\n";
    return kUsageError;
  }

  plant::PlantConfig pc;
  try {
    if (!plant_file.empty()) pc = plant::load_plant_config(plant_file);
    pc.sensors.seed = seed;
    plant::validate(pc);
  } catch (const plant::PlantConfigError& e) {
    std::cerr << "trocar-bench: " << e.what() << "\n";
    return kUsageError;
  }
  if (pc.scenario.tracked.size() != 2) {
    std::cerr << "trocar-bench: the plant tracks " << pc.scenario.tracked.size()
              << " joints; the paper benchmark needs exactly 2 (scenario.tracked: [10, 11])\n";
    return kUsageError;
  }

  std::vector<bench::Shape> shapes;
  if (reference == "all") {
    shapes = {bench::Shape::kSquare, bench::Shape::kSawtooth};
  } else {
    bench::Shape s{};
    bench::parse(reference, s);
    shapes = {s};
  }
  std::vector<bench::Strategy> strategies;
  if (strategy == "all") {
    strategies = {bench::Strategy::kPd, bench::Strategy::kPdAdaptiveGains, bench::Strategy::kAdaptive,
                  bench::Strategy::kComputedTorque};
  } else {
    bench::Strategy s{};
    bench::parse(strategy, s);
    strategies = {s};
  }

  std::vector<bench::ScenarioResult> results;
  const auto t0 = std::chrono::steady_clock::now();
  try {
    for (bench::Shape shape : shapes) {
      for (bench::Variant variant : {bench::Variant::kRaw, bench::Variant::kSmoothed}) {
        for (bench::Strategy s : strategies) {
          bench::ScenarioSpec spec;
          spec.reference.shape = shape;
          spec.reference.variant = variant;
          spec.reference.amplitude = amplitude;
          spec.reference.period = period;
          spec.reference.prefilter_omega = prefilter;
          spec.strategy = s;
          spec.duration = duration;
          spec.seed = seed;
          results.push_back(bench::run_scenario(pc, spec, plot_dir.empty() ? 0 : 5));
        }
      }
    }
  } catch (const control::ConfigError& e) {
    std::cerr << "trocar-bench: controller configuration refused: " << e.what() << "\n";
    return kUsageError;
  } catch (const plant::PlantConfigError& e) {
    std::cerr << "trocar-bench: " << e.what() << "\n";
    return kUsageError;
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  if (json) {
    bench::print_json(std::cout, results);
  } else {
    bench::print_markdown(std::cout, results, seconds);
  }
  if (!plot_dir.empty() && !bench::write_plots(plot_dir, results, std::cerr)) return 1;
  return 0;
}
