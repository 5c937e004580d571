// trocard: the fixed-rate joint-control daemon of one arm.
//
// The main thread is the service thread: it owns every non-RT call of the control loop (commands,
// trajectories, polls), logs the RT side's events, pings the systemd watchdog while the loop makes
// progress, and performs the controlled stop on SIGTERM/SIGINT (hold → disable → HAL shutdown).
// With dds.enabled, the DDS bridge (trocar::bridge) is a client of that same thread: every DDS call
// of the daemon happens there, none on the RT thread.
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <thread>

#include "trocar/app/daemon_config.hpp"
#include "trocar/base/clock.hpp"
#include "trocar/bridge/dds_bridge.hpp"
#include "trocar/process/logging.hpp"
#include "trocar/runtime/service.hpp"
#include "trocar/text/printable.hpp"

namespace {

// A value as YAML reads it back: plain when it is a plain scalar, else double-quoted.
std::string yaml_scalar(const std::string& v) {
  bool plain = !v.empty();
  for (const char c : v) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '-' || c == '.' || c == '/' || c == '+' || c == '@';
    if (!ok) plain = false;
  }
  if (plain && v.front() != '-') return v;
  std::string q = "\"";
  for (const char c : v) {
    if (static_cast<unsigned char>(c) < 0x20) {
      char esc[8];
      std::snprintf(esc, sizeof esc, "\\x%02x", static_cast<unsigned>(c));
      q += esc;
      continue;
    }
    if (c == '"' || c == '\\') q += '\\';
    q += c;
  }
  return q + "\"";
}

// One "key.path: value" line per override, in the order they are applied.
void add_override(std::string& text, const char* key, const std::string& value) {
  if (!text.empty()) text += '\n';
  text += std::string(key) + ": " + value;
}

}  // namespace

#ifdef TROCARD_FAULT_HOOKS
// The test build (tests/assets/runtime): the shipped main plus a loop stall the watchdog and soak
// tests arm from the command line. The shipped trocard has neither.
#include "trocar/testing/loop_faults.hpp"
#endif

int main(int argc, char** argv) {
  using namespace trocar;
  CLI::App app{"trocard: real-time joint-control daemon of a laparoscopic surgical arm"};
  std::string config_path, check_path, log_level;
  bool print_default = false, print_sim_arm = false;
  double duration_s = 0.0;
  std::string arm_id, dds_config;
  int dds_domain = -1;
  bool reliable_telemetry = false, no_dds = false;
  app.add_option("--config", config_path, "daemon config (YAML)")->check(CLI::ExistingFile);
  app.add_option("--check-config", check_path,
                 "validate a config and exit (0 valid, 2 invalid with the reason)");
  app.add_flag("--print-default-config", print_default, "print the shipped sim config and exit");
  app.add_flag("--print-sim-arm-config", print_sim_arm,
               "print the shipped whole-arm sim config (trocard-sim-arm.yaml) and exit");
  app.add_option("--log-level", log_level, "override log_level of the config");
  app.add_option("--duration", duration_s,
                 "stop by itself after this many seconds (0: run until SIGTERM)")
      ->check(CLI::Range(0.0, 1e9));
  app.add_option("--arm-id", arm_id, "override arm_id of the config (also the DDS partition)");
  app.add_option("--dds-domain", dds_domain, "override dds.domain_id of the config")
      ->check(CLI::Range(0, dds::kMaxDomainId));
  app.add_option("--dds-config", dds_config,
                 "override dds.config: Cyclone XML file or URI (default: the built-in loopback "
                 "config)");
  app.add_flag("--dds-reliable-telemetry", reliable_telemetry,
               "also publish JointTelemetry reliably on trocar/v1/joint_telemetry_reliable");
  app.add_flag("--no-dds", no_dds, "run without the DDS interface (dds.enabled: false)");
#ifdef TROCARD_FAULT_HOOKS
  std::uint64_t stall_at_tick = 0;
  std::int64_t stall_ms = 0;
  app.add_option("--test-stall-at-tick", stall_at_tick, "test build: stall the loop once at...");
  app.add_option("--test-stall-ms", stall_ms, "test build: ...for this long");
  testing::LoopFaults faults;
#endif
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  }

  if (print_default) {
    std::cout << app::default_config_yaml();
    return 0;
  }
  if (print_sim_arm) {
    std::cout << app::sim_arm_config_yaml();
    return 0;
  }
  if (!check_path.empty()) {
    try {
      const auto c = app::load_daemon_config(check_path);
      std::printf("%s: valid (%zu joints, backend %s, period %.6g s)\n",
                  text::printable(check_path).c_str(), c.controller.joints.size(),
                  text::printable(c.backend).c_str(), c.period_s);
      return 0;
    } catch (const std::exception& e) {
      // Config errors echo keys and values from the file: escaped, one printable line.
      std::fprintf(stderr, "trocard: invalid config: %s\n", text::printable(e.what()).c_str());
      return 2;
    }
  }

  const std::int64_t started_realtime_ns = base::clock_ns(CLOCK_REALTIME);
  app::DaemonConfig config;
  bridge::DaemonInfo info;
  try {
    // Read once: the bytes parsed are the bytes DaemonInfo reports.
    const std::string source = config_path.empty() ? bridge::kDefaultConfigSource : config_path;
    std::string yaml =
        config_path.empty() ? app::default_config_yaml() : app::read_config_text(config_path);
    config = app::parse_daemon_config(yaml, source);
    std::string overrides;
    if (!log_level.empty()) {
      config.log_level = log_level;
      add_override(overrides, "log_level", yaml_scalar(log_level));
    }
    if (!arm_id.empty()) {
      config.arm_id = arm_id;
      add_override(overrides, "arm_id", yaml_scalar(arm_id));
    }
    if (dds_domain >= 0) {
      config.dds.domain_id = dds_domain;
      add_override(overrides, "dds.domain_id", std::to_string(dds_domain));
    }
    if (!dds_config.empty()) {
      config.dds.config = dds_config;
      add_override(overrides, "dds.config", yaml_scalar(dds_config));
    }
    if (no_dds) {
      config.dds.enabled = false;
      add_override(overrides, "dds.enabled", "false");
    }
    if (reliable_telemetry) add_override(overrides, "dds.reliable_telemetry", "true");
    app::validate(config);
    info = app::daemon_info(config, source, std::move(yaml), std::move(overrides));
    info.started_realtime_ns = started_realtime_ns;
    // Whole or not at all: a recording of a cut config could not be replayed.
    if (config.dds.enabled) bridge::validate(info);
    process::setup_logging(config.log_level);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "trocard: %s\n", text::printable(e.what()).c_str());
    return 2;
  }

  // Block the stop signals in every thread (the loop and DDS threads inherit the mask); the
  // service thread takes them synchronously.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGTERM);
  sigaddset(&stop_signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

  try {
    const std::unique_ptr<runtime::Service> svc = app::make_service(config);
    std::unique_ptr<bridge::DdsBridge> dds_bridge;
    if (config.dds.enabled) {
      bridge::BridgeOptions bo;
      bo.reliable_telemetry = reliable_telemetry;
      info.weights_status = svc->weights_status();
      info.weights_hash_start = svc->weights_hash_start();
      info.weight_count = static_cast<std::uint32_t>(svc->weight_count());
      bo.daemon_info = std::move(info);
      if (config.ros2.enabled) bo.tool_pose = app::make_tool_pose(config);
      dds_bridge = std::make_unique<bridge::DdsBridge>(app::bridge_config(config), bo);
      svc->add_client(dds_bridge.get());
    } else {
      spdlog::info("DDS interface disabled (dds.enabled: false)");
    }
    runtime::ServiceOptions opt;
    opt.duration_s = duration_s;
#ifdef TROCARD_FAULT_HOOKS
    if (stall_at_tick > 0 && stall_ms > 0) {
      faults.stall_at_tick(stall_at_tick, stall_ms);
      svc->loop().set_fault_injector(&faults);
    }
#endif
    opt.stop_signals = &stop_signals;
    return svc->run(opt);
  } catch (const std::exception& e) {
    spdlog::critical("trocard: {}", text::printable(e.what()));
    return 1;
  }
}
