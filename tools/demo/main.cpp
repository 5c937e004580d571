// trocar-demo: the main job. Runs the daemon (the real control loop, RT thread and supervisor) on
// the simulated arm, sends it the paper's smoothed sawtooth and square references on joints 10
// and 11 through its command interface, and prints the tracking RMSE of PD and of PD + DRNN
// beside the paper's Table 2.
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <string>
#include <vector>

#include "trocar/app/daemon_config.hpp"
#include "trocar/process/logging.hpp"
#include "trocar/runtime/service.hpp"
#include "trocar/scenario/paper_run.hpp"

namespace {

using namespace trocar;

int run_mode(const app::DaemonConfig& base, control::ControlMode mode,
             const std::vector<scenario::PaperRunSpec>& specs,
             std::vector<scenario::RunResult>& all) {
  app::DaemonConfig cfg = base;
  cfg.controller.mode = mode;
  cfg.safety.initial_mode = mode == control::ControlMode::kPd ? control::ControlMode::kPd
                                                              : control::ControlMode::kAdaptive;
  const auto svc_owner = app::make_service(cfg);
  runtime::Service& svc = *svc_owner;
  scenario::PaperRunClient client(specs);
  svc.add_client(&client);
  runtime::ServiceOptions opt;
  const int rc = svc.run(opt);
  for (const auto& r : client.results()) all.push_back(r);
  if (!client.error().empty()) {
    std::fprintf(stderr, "trocar-demo: %s run: %s\n", control::to_string(mode),
                 client.error().c_str());
    return 1;
  }
  return rc;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"trocar-demo: trocard on the simulated arm tracking the paper's references"};
  std::string config_path;
  int periods = 6;
  bool adaptive_only = false;
  std::string log_level = "warn";
  app.add_option("--config", config_path, "daemon config (default: the shipped sim config)")
      ->check(CLI::ExistingFile);
  app.add_option("--periods", periods, "reference periods per run")->check(CLI::Range(3, 100));
  app.add_flag("--adaptive-only", adaptive_only, "skip the PD comparison run");
  app.add_option("--log-level", log_level, "daemon log level");
  CLI11_PARSE(app, argc, argv);

  app::DaemonConfig cfg;
  try {
    cfg = config_path.empty()
              ? app::parse_daemon_config(app::default_config_yaml(), "<default config>")
              : app::load_daemon_config(config_path);
    process::setup_logging(log_level);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "trocar-demo: %s\n", e.what());
    return 2;
  }

  std::vector<scenario::PaperRunSpec> specs;
  for (auto shape : {reference::Shape::kSawtooth, reference::Shape::kSquare}) {
    scenario::PaperRunSpec s;
    s.reference.shape = shape;
    s.reference.variant = reference::Variant::kSmoothed;
    s.periods = periods;
    specs.push_back(s);
  }
  std::printf(
      "trocar-demo: trocard (sim backend, %zu joints, %.0f Hz) tracking smoothed sawtooth "
      "and square references on joints 10-11, %d periods of %.1f s each, real time\n",
      cfg.controller.joints.size(), 1.0 / cfg.period_s, periods, specs[0].reference.period);
  std::fflush(stdout);

  std::vector<scenario::RunResult> results;
  int rc = 0;
  if (!adaptive_only) rc |= run_mode(cfg, control::ControlMode::kPd, specs, results);
  rc |= run_mode(cfg, control::ControlMode::kAdaptive, specs, results);
  std::printf("\n%s", scenario::format_results(results).c_str());
  if (!adaptive_only) {
    std::printf("\nsteady-state RMSE ratio PD / PD + DRNN (same daemon, same plant):\n");
    const std::size_t n = specs.size();
    for (std::size_t i = 0; i < n && i + n < results.size(); ++i) {
      for (std::size_t j = 0; j < results[i].joints.size(); ++j) {
        const double pd = results[i].joints[j].rmse_steady;
        const double ad = results[i + n].joints[j].rmse_steady;
        std::printf("  %-8s %s: %.1fx\n", results[i].reference.c_str(),
                    results[i].joints[j].joint.c_str(), ad > 0 ? pd / ad : 0.0);
      }
    }
  }
  return rc;
}
