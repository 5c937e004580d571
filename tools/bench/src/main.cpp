// trocar-bench paper: every scenario of issue 3 (square/sawtooth × raw/smoothed × pd /
// pd_adaptive_gains / adaptive / computed_torque on joints 10–11), offline and deterministic,
// printed beside the paper's Table 2.

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <iostream>
#include <thread>
#include <vector>

#include "arm.hpp"
#include "replay.hpp"
#include "report.hpp"
#include "scenario.hpp"
#include "trocar/control/config.hpp"
#include "trocar/plant/config.hpp"

namespace {

constexpr int kUsageError = 2;

}  // namespace

int main(int argc, char** argv) {
  using namespace trocar;
  // `trocar-bench perf …` is the performance benchmark of issue 9, a separate executable beside
  // this one (it links the allocation counter, which never goes into this tool).
  if (argc >= 2 && std::string(argv[1]) == "perf") {
    const std::string self = std::filesystem::read_symlink("/proc/self/exe").string();
    const std::string perf = (std::filesystem::path(self).parent_path() / "trocar-perf").string();
    std::vector<char*> args;
    args.push_back(const_cast<char*>(perf.c_str()));
    for (int i = 2; i < argc; ++i) args.push_back(argv[i]);
    args.push_back(nullptr);
    execv(perf.c_str(), args.data());
    std::fprintf(stderr, "trocar-bench: cannot run %s: %s\n", perf.c_str(), std::strerror(errno));
    return 2;
  }
  CLI::App app{"trocar-bench: offline benchmarks of the trocar controllers on the simulated arm"};
  app.require_subcommand(1);
  CLI::App* paper =
      app.add_subcommand("paper", "Table 2 / Figures 8–23 of the paper, and the baselines");
  std::string plant_file, reference = "all", strategy = "all", plot_dir, timing = "sampled";
  double amplitude = 0.5, period = 2.0, duration = 0.0, prefilter = 25.0, stiffness_scale = 1.0,
         w3_limit = 0.0;
  int adaptive_periods = 20, periods = 6;
  unsigned jobs = std::clamp(std::thread::hardware_concurrency(), 1u, 2u);
  std::uint64_t seed = 1;
  bool json = false, anti_windup = false;
  paper->add_option("--plant", plant_file, "plant YAML (default: the built-in laparoscopic arm)");
  paper
      ->add_option("--reference", reference,
                   "square|sawtooth|sine|chirp|all (all = square and sawtooth)")
      ->check(CLI::IsMember({"square", "sawtooth", "sine", "chirp", "all"}));
  paper->add_option("--amplitude", amplitude, "reference amplitude [rad]")
      ->check(CLI::Range(1e-6, 3.0));
  paper->add_option("--period", period, "reference period [s]")->check(CLI::Range(0.05, 1000.0));
  paper
      ->add_option("--duration", duration,
                   "run length [s] of every scenario (default: --periods, --adaptive-periods)")
      ->check(CLI::Range(0.0, 10000.0));
  paper
      ->add_option("--periods", periods,
                   "run length in periods of pd, pd_adaptive_gains, computed_torque")
      ->check(CLI::Range(2, 10000));
  paper
      ->add_option(
          "--adaptive-periods", adaptive_periods,
          "run length in periods of adaptive: learning time before the last two (measured) periods")
      ->check(CLI::Range(2, 10000));
  paper
      ->add_option(
          "--timing", timing,
          "derivatives of the smoothed reference: sampled (θ̇d over the last tick, θ̈d over the "
          "coming one, matching the encoder difference and the ZOH) or instant")
      ->check(CLI::IsMember({"sampled", "instant"}));
  paper->add_option("--jobs", jobs, "scenarios run in parallel (results do not depend on it)")
      ->check(CLI::Range(1u, 64u));
  paper->add_option("--prefilter", prefilter, "ω of the smoothing prefilter ω⁴/(s+ω)⁴ [rad/s]")
      ->check(CLI::Range(0.1, 1000.0));
  paper->add_option("--seed", seed, "seed of the network weights (and sensor noise)");
  paper
      ->add_option("--strategy", strategy,
                   "pd|pd_adaptive_gains|adaptive|computed_torque|adaptive_deflection|"
                   "adaptive_link_encoder|computed_torque_deflection|ideal_elastic|all")
      ->check(CLI::IsMember({"pd", "pd_adaptive_gains", "adaptive", "computed_torque",
                             "adaptive_deflection", "adaptive_link_encoder",
                             "computed_torque_deflection", "ideal_elastic", "all"}));
  paper
      ->add_option("--stiffness-scale", stiffness_scale,
                   "transmission stiffness the deflection-shaped strategies are configured with, "
                   "relative to the plant's (ideal_elastic always knows the plant)")
      ->check(CLI::Range(0.1, 10.0));
  paper->add_flag("--anti-windup", anti_windup,
                  "anti-windup on the paper's adaptive strategy too (adaptive_deflection always)");
  paper
      ->add_option("--w3-limit", w3_limit,
                   "bound on |w3| of the adaptive strategies' networks (< 1 keeps Theorem 1's "
                   "premise online); 0: none for adaptive, 0.99 for adaptive_deflection")
      ->check(CLI::Range(0.0, 1000.0));
  paper->add_flag("--json", json, "print JSON rows instead of the Markdown table");
  paper->add_option("--plot", plot_dir, "write CSV files and gnuplot PNG figures into DIR");

  CLI::App* arm = app.add_subcommand(
      "arm",
      "the whole arm in simulated time: the paper's references on joints 10-11 while joints "
      "1-3, 7-9 move, adaptive and PD, every joint, the tool tip and the passive joints");
  bench::ArmOptions arm_options;
  arm->add_option("--config", arm_options.config_file,
                  "daemon config (default: the shipped trocard-sim-arm.yaml)");
  arm->add_option("--reference", arm_options.reference, "square|sawtooth|all")
      ->check(CLI::IsMember({"square", "sawtooth", "all"}));
  arm->add_option("--periods", arm_options.periods, "PD run length in periods")
      ->check(CLI::Range(2, 1000));
  arm->add_option("--adaptive-periods", arm_options.adaptive_periods,
                  "adaptive run length in periods (learning before the last two)")
      ->check(CLI::Range(2, 1000));
  arm->add_option("--jobs", arm_options.jobs, "runs in parallel (results do not depend on it)")
      ->check(CLI::Range(1u, 64u));
  arm->add_option("--positioning-scale", arm_options.positioning_scale,
                  "scale of the positioning joints' motions (0: they hold their pose)")
      ->check(CLI::Range(0.0, 3.0));
  arm->add_flag("--gains", arm_options.gains,
                "print each joint's home-pose inertia and the gains derived from it, and exit");
  CLI::App* replay = app.add_subcommand(
      "replay",
      "a trocar-record MCAP file replayed into the simulated arm (the real trocard, on a fresh "
      "loopback DDS domain) and compared with the recording; exit 0 same, 1 differs, 2 bad input");
  bench::ReplayOptions replay_options;
  replay->add_option("file", replay_options.file, "the recording (read only)")->required();
  replay
      ->add_option("--config", replay_options.config_file,
                   "daemon config replacing the recorded one (same commands, changed controller)")
      ->check(CLI::ExistingFile);
  replay->add_flag("--sim", replay_options.sim,
                   "replace a hardware backend (canopen) of the recorded config with sim");
  replay->add_option("--out", replay_options.out_csv, "per-tick comparison CSV");
  replay
      ->add_option("--tolerance", replay_options.tolerance,
                   "allowed |RMS error replayed - recorded| per joint, relative to the recorded")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 100.0));
  replay
      ->add_option("--floor", replay_options.floor,
                   "allowed difference at least this fraction of the joint's RMS motion")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  replay
      ->add_option("--domain", replay_options.domain, "DDS domain of the replay (not the recorded)")
      ->check(CLI::Range(0, 232));
  replay->add_option("--arm-id", replay_options.arm_id, "arm id of the replay (default: recorded)");
  replay->add_option("--trocard", replay_options.trocard,
                     "the daemon (default: beside trocar-bench)");
  replay
      ->add_option("--margin-ticks", replay_options.margin_ticks,
                   "ticks the replay runs past the recording's last one")
      ->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return kUsageError;
  }
  if (arm->parsed()) return bench::run_arm_bench(arm_options);
  if (replay->parsed()) return bench::run_replay(replay_options);
  if (duration > 0.0 && duration < 2.0 * period) {
    std::cerr << "trocar-bench: --duration " << duration
              << " must cover the two steady-state periods (>= " << 2.0 * period << " s)\n";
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
    strategies.assign(std::begin(bench::kAllStrategies), std::end(bench::kAllStrategies));
  } else {
    bench::Strategy s{};
    bench::parse(strategy, s);
    strategies = {s};
  }

  reference::Timing ref_timing{};
  reference::parse(timing, ref_timing);
  std::vector<bench::ScenarioSpec> specs;
  for (bench::Shape shape : shapes) {
    for (bench::Variant variant : {bench::Variant::kRaw, bench::Variant::kSmoothed}) {
      for (bench::Strategy s : strategies) {
        bench::ScenarioSpec spec;
        spec.reference.shape = shape;
        spec.reference.variant = variant;
        spec.reference.amplitude = amplitude;
        spec.reference.period = period;
        spec.reference.prefilter_omega = prefilter;
        spec.reference.timing = ref_timing;
        spec.strategy = s;
        // Only the adaptive strategies learn, so only they get learning time; the others are
        // periodic after the first period (their steady rows do not change with the length).
        spec.duration =
            duration > 0.0
                ? duration
                : static_cast<double>(bench::learns(s) ? adaptive_periods : periods) * period;
        spec.seed = seed;
        spec.stiffness_scale = stiffness_scale;
        spec.anti_windup = anti_windup;
        spec.w3_limit = w3_limit;
        specs.push_back(spec);
      }
    }
  }
  // A chirp's frequency depends on t: every strategy runs through the same sweep (as long as the
  // longest run) and a shorter run starts later in it, so all measured windows (the last two
  // periods) see the same frequencies. Square and sawtooth runs are whole periods long and
  // already end on the same samples.
  double longest = 0.0;
  for (const bench::ScenarioSpec& spec : specs) longest = std::max(longest, spec.duration);
  for (bench::ScenarioSpec& spec : specs) {
    spec.reference.duration = longest;
    if (spec.reference.shape == bench::Shape::kChirp) {
      spec.reference.start_time = longest - spec.duration;
    }
  }
  try {
    // Every controller configuration is checked up front, so a refusal is a usage error
    // reported before any work (and never from inside a worker thread).
    for (const bench::ScenarioSpec& spec : specs) {
      control::validate(
          bench::controller_config(spec.strategy, pc, spec.seed, spec.stiffness_scale));
    }
  } catch (const base::ConfigError& e) {
    std::cerr << "trocar-bench: controller configuration refused: " << e.what() << "\n";
    return kUsageError;
  }

  // Scenarios are independent (own plant, controller, reference, seeds): run them on `jobs`
  // threads, each writing only its own slot, so the results are the same for any --jobs.
  std::vector<bench::ScenarioResult> results(specs.size());
  std::vector<std::exception_ptr> errors(specs.size());
  std::atomic<std::size_t> next{0};
  const int trace_every = plot_dir.empty() ? 0 : 5;
  auto worker = [&] {
    for (std::size_t i = next++; i < specs.size(); i = next++) {
      try {
        results[i] = bench::run_scenario(pc, specs[i], trace_every);
      } catch (...) {
        errors[i] = std::current_exception();
      }
    }
  };
  const auto t0 = std::chrono::steady_clock::now();
  {
    std::vector<std::thread> pool;
    const unsigned n_threads = std::min<unsigned>(jobs, static_cast<unsigned>(specs.size()));
    for (unsigned t = 1; t < n_threads; ++t) pool.emplace_back(worker);
    worker();
    for (std::thread& t : pool) t.join();
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  for (const std::exception_ptr& e : errors) {
    if (!e) continue;
    try {
      std::rethrow_exception(e);
    } catch (const base::ConfigError& x) {
      std::cerr << "trocar-bench: controller configuration refused: " << x.what() << "\n";
    } catch (const plant::PlantConfigError& x) {
      std::cerr << "trocar-bench: " << x.what() << "\n";
    } catch (const std::exception& x) {
      std::cerr << "trocar-bench: " << x.what() << "\n";
    }
    return kUsageError;
  }

  if (json) {
    bench::print_json(std::cout, results);
  } else {
    bench::print_markdown(std::cout, results, seconds);
  }
  if (!plot_dir.empty() && !bench::write_plots(plot_dir, results, std::cerr)) return 1;
  return 0;
}
