// trocar-dds-bench: the DDS interface's figures, all in one run on this machine:
//  1. latency from a JointTrajectory write (client, CLOCK_REALTIME) to the first control tick
//     that uses it (the daemon's "running since tick" TrajectoryStatus, stamped with that tick's
//     time), median and p99, over --trajectories writes;
//  2. Cyclone's own `ddsperf` ping-pong on the same loopback config, meanwhile;
//  3. telemetry at the loop rate (1 kHz) for --telemetry-s: samples lost by a best-effort reader
//     and by a reliable recorder (trocard --dds-reliable-telemetry), side by side.
// It starts its own trocard (sim config) on --domain and stops it with SIGTERM.
//
// --teleop instead measures streaming (servo_jp / interpolate_jp) beside ddsperf in the same run:
// the synthetic hand streamed as servo at 200, 500 and 1000 Hz, then at 500 Hz with 1 ms jitter
// and 2 % drops as servo and as interpolate; per run the write → first tick that followed the
// sample (matched by JointTelemetry.stream_sequence_number; both stamps CLOCK_REALTIME of this
// host), the link-side tracking of joints 10-11 with the delay fitted, the refused / skipped /
// unused samples and the time from the last sample to the hold.
//
// --ros2 instead measures the ROS 2 / CRTK profile: the write → first tick that followed it of a
// 1 kHz servo stream on the native servo_jp and then on the ROS profile's (sensor_msgs/JointState
// on rt/<arm>/servo_jp), and measured_js's rate and loss at 1 kHz on a reliable ROS-default
// reader over --ros2-s (ros2_bench.cpp).
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <regex>
#include <sstream>
#include <thread>

#include "ros2_bench.hpp"
#include "trocar/ctl/client.hpp"
#include "trocar/ctl/recorder.hpp"
#include "trocar/ctl/teleop.hpp"
#include "trocar/dds/loopback_config.hpp"

extern char** environ;

namespace {

using namespace trocar;
using namespace trocar::ctl;

pid_t spawn(const std::vector<std::string>& argv, const std::string& log) {
  std::vector<char*> args;
  std::vector<std::string> copy = argv;
  for (auto& a : copy) args.push_back(a.data());
  args.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                   0644);
  posix_spawn_file_actions_adddup2(&fa, STDOUT_FILENO, STDERR_FILENO);
  pid_t pid = -1;
  const int rc = posix_spawnp(&pid, args[0], &fa, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) throw CtlError(kExitError, "cannot start " + argv[0]);
  return pid;
}

int wait_pid(pid_t pid, double timeout_s) {
  const std::int64_t end = monotonic_ns() + static_cast<std::int64_t>(timeout_s * 1e9);
  for (;;) {
    int st = 0;
    if (waitpid(pid, &st, WNOHANG) == pid)
      return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    if (monotonic_ns() > end) {
      kill(pid, SIGKILL);
      waitpid(pid, &st, 0);
      return -1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const auto k = static_cast<std::size_t>(p * static_cast<double>(v.size() - 1) + 0.5);
  return v[std::min(k, v.size() - 1)];
}

// ddsperf ping-pong on the run's config (its own domain, the daemon still running).
struct DdsperfResult {
  std::vector<double> rtt50, rtt99;  ///< per-second medians and p99 [us], discovery second left out
};

DdsperfResult run_ddsperf(int domain, double seconds, const std::string& work) {
  const std::string pd = std::to_string(domain);
  const std::string secs = std::to_string(static_cast<int>(seconds));
  const pid_t pong =
      spawn({"ddsperf", "-D", std::to_string(static_cast<int>(seconds) + 3), "-i", pd, "pong"},
            work + "/ddsperf-pong.log");
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const pid_t ping = spawn({"ddsperf", "-D", secs, "-i", pd, "ping"}, work + "/ddsperf-ping.log");
  (void)wait_pid(ping, seconds + 10);
  kill(pong, SIGTERM);
  (void)wait_pid(pong, 5);
  DdsperfResult r;
  std::istringstream in(read_file(work + "/ddsperf-ping.log"));
  std::string line;
  const std::regex re(R"(50% ([0-9.]+)us .*99% ([0-9.]+)us)");
  bool first = true;
  while (std::getline(in, line)) {
    std::smatch m;
    if (!std::regex_search(line, m, re)) continue;
    if (first) {  // the first second includes discovery
      first = false;
      continue;
    }
    r.rtt50.push_back(std::stod(m[1]));
    r.rtt99.push_back(std::stod(m[2]));
  }
  return r;
}

// The teleoperation figures (--teleop): one table row per stream.
void run_teleop(Client& c, const DdsperfResult& perf, double stream_s, const std::string& work) {
  struct Run {
    StreamKind kind;
    double rate_hz, jitter_ms, drop;
  };
  const std::vector<Run> runs{{StreamKind::kServo, 200, 0, 0},
                              {StreamKind::kServo, 500, 0, 0},
                              {StreamKind::kServo, 1000, 0, 0},
                              {StreamKind::kServo, 500, 1, 0.02},
                              {StreamKind::kInterpolate, 500, 1, 0.02}};
  const double one_way_p99_us = percentile(perf.rtt99, 0.5) / 2;
  std::printf(
      "## trocar-dds-bench --teleop (synthetic hand: 0.15 rad at 0.1-1.5 Hz + 2e-4 rad tremor at "
      "8-12 Hz, seed 1; %.0f s per stream)\n\n"
      "ddsperf one-way (round trip / 2, per-second medians over %zu s): median %.1f us, p99 %.1f "
      "us\n\n",
      stream_s, perf.rtt50.size(), percentile(perf.rtt50, 0.5) / 2, one_way_p99_us);
  std::printf(
      "| stream | rate | jitter | drops | sent | accepted | refused | skipped | unused | write → "
      "first tick median | p99 | one period + 2× ddsperf one-way p99 | link RMS j10-11 (delay "
      "removed) | fitted delay | stated delay | largest θd step | last sample's write → hold; "
      "ticks "
      "from its first tick → hold |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  std::FILE* details = std::fopen((work + "/teleop-runs.txt").c_str(), "w");
  for (const Run& run : runs) {
    ServoOptions o;
    o.kind = run.kind;
    o.schedule.rate_hz = run.rate_hz;
    o.schedule.duration_s = stream_s;
    o.schedule.jitter_s = run.jitter_ms * 1e-3;
    o.schedule.drop = run.drop;
    o.console_id = "bench-console";
    const ServoResult r =
        run_servo(c, o, [](const std::vector<std::string>&, const std::vector<double>& origin) {
          return std::make_unique<SyntheticHand>(HandConfig{}, origin);
        });
    if (details) std::fprintf(details, "%s\n", format_servo_result(r).c_str());
    const auto& a = r.analysis;
    const double period_us = r.period_s * 1e6;
    char hold[64] = "-";
    if (a.hold_s) {
      std::snprintf(hold, sizeof hold, "%.1f ms (%.1f periods); %llu ticks", *a.hold_s * 1e3,
                    *a.hold_s / r.period_s,
                    static_cast<unsigned long long>(a.hold_ticks_after_use));
    }
    std::printf(
        "| %s | %.0f Hz | ±%.0f ms | %.0f %% | %zu | %llu | %llu | %llu | %zu | %.0f us | %.0f us "
        "| %.0f us | %.2e rad | %.2f ms | %.1f ms | %.2e rad | %s |\n",
        to_string(run.kind), run.rate_hz, run.jitter_ms, 100 * run.drop, r.written,
        static_cast<unsigned long long>(r.counts.accepted),
        static_cast<unsigned long long>(r.counts.refused),
        static_cast<unsigned long long>(r.counts.skipped), a.unused, quantile(a.latency_us, 0.5),
        quantile(a.latency_us, 0.99), period_us + 2 * one_way_p99_us, a.rms_at_fitted,
        a.fitted_delay_s * 1e3, a.stated_delay_s * 1e3, a.max_step, hold);
    std::fflush(stdout);
    // The next stream starts from rest (run_servo waits for it): let the hold settle.
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
  }
  if (details) std::fclose(details);
  std::printf("\nper-run details: %s/teleop-runs.txt\n", work.c_str());
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"trocar-dds-bench: DDS interface latency and telemetry loss on loopback"};
  std::string trocard =
      (std::filesystem::read_symlink("/proc/self/exe").parent_path() / "trocard").string();
  std::string config_file;
  int domain = 99, trajectories = 200;
  double telemetry_s = 60.0, ddsperf_s = 10.0;
  std::string work = "/tmp/trocar-dds-bench";
  app.add_option("--trocard", trocard, "trocard binary")->capture_default_str();
  app.add_option("--domain", domain, "DDS domain for the run (ddsperf uses the next one)")
      ->capture_default_str()
      ->check(CLI::Range(0, trocar::dds::kMaxDomainId - 1));
  app.add_option("--dds-config", config_file,
                 "Cyclone config file (default: the built-in loopback config)");
  app.add_option("--trajectories", trajectories, "writes measured")
      ->capture_default_str()
      ->check(CLI::Range(10, 100000));
  app.add_option("--telemetry-s", telemetry_s, "telemetry window [s]")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 3600.0));
  app.add_option("--ddsperf-s", ddsperf_s, "ddsperf ping-pong duration [s]")
      ->capture_default_str()
      ->check(CLI::Range(2.0, 600.0));
  app.add_option("--work-dir", work, "logs")->capture_default_str();
  bool teleop = false;
  double teleop_s = 5.0;
  app.add_flag("--teleop", teleop,
               "measure streaming (servo/interpolate) instead of trajectories and telemetry");
  app.add_option("--teleop-s", teleop_s, "seconds per stream in --teleop")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 600.0));
  bool ros2 = false;
  double ros2_s = 60.0, ros2_stream_s = 5.0;
  app.add_flag("--ros2", ros2,
               "measure the ROS 2 profile (servo_jp latency beside the native one, measured_js "
               "loss) instead of trajectories and telemetry");
  app.add_option("--ros2-s", ros2_s, "measured_js window in --ros2 [s]")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 3600.0));
  app.add_option("--ros2-stream-s", ros2_stream_s, "seconds per servo stream in --ros2")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 600.0));
  CLI11_PARSE(app, argc, argv);

  std::filesystem::create_directories(work);
  const std::string config_text =
      config_file.empty() ? dds::loopback_config_xml() : read_file(config_file);
  if (!dds::is_loopback_only(config_text)) {
    std::fprintf(stderr, "trocar-dds-bench: the Cyclone config is not loopback-only; refusing\n");
    return kExitUsage;
  }
  // Every process of the run (trocard, ddsperf) on the same loopback config.
  const std::string uri = config_file.empty() ? config_text : "file://" + config_file;
  setenv("CYCLONEDDS_URI", uri.c_str(), 1);

  const std::string arm = "bench" + std::to_string(getpid());
  const pid_t daemon = spawn({trocard, "--arm-id", arm, "--dds-domain", std::to_string(domain),
                              "--dds-reliable-telemetry", "--log-level", "warn"},
                             work + "/trocard.log");
  int rc = kExitOk;
  try {
    ClientOptions co;
    co.arm = arm;
    co.domain = domain;
    co.config = config_file;
    co.timeout_s = 20.0;
    Client c(co);
    dds::ArmState s = c.wait_status(20.0);
    if (c.command(dds::CommandKind::kEnable).outcome == dds::Outcome::kRejected) {
      throw CtlError(kExitRejected, "enable rejected");
    }
    if (!c.wait_status_until(
            [](const dds::ArmState& a) { return a.state == dds::SupervisorState::kEnabled; },
            10.0)) {
      throw CtlError(kExitAborted, "not enabled");
    }

    if (ros2) {
      Ros2BenchOptions ro;
      ro.arm = arm;
      ro.domain = domain;
      ro.config = config_file;
      ro.window_s = ros2_s;
      ro.stream_s = ros2_stream_s;
      ro.work = work;
      run_ros2_bench(c, ro);
      (void)c.command(dds::CommandKind::kDisable);
      kill(daemon, SIGTERM);
      const int drc = wait_pid(daemon, 15);
      if (drc != 0) {
        std::fprintf(stderr, "trocar-dds-bench: trocard exited %d (log %s/trocard.log)\n", drc,
                     work.c_str());
        return kExitError;
      }
      return kExitOk;
    }

    if (teleop) {
      const DdsperfResult perf = run_ddsperf(domain + 1, ddsperf_s, work);
      run_teleop(c, perf, teleop_s, work);
      (void)c.command(dds::CommandKind::kDisable);
      kill(daemon, SIGTERM);
      const int drc = wait_pid(daemon, 15);
      if (drc != 0) {
        std::fprintf(stderr, "trocar-dds-bench: trocard exited %d (log %s/trocard.log)\n", drc,
                     work.c_str());
        return kExitError;
      }
      return kExitOk;
    }

    // 1. Trajectory write → first tick that uses it.
    std::mt19937 rng(42);
    std::uniform_int_distribution<int> jitter_us(0, 5000);
    std::vector<double> latency_us;
    for (int i = 0; i < trajectories; ++i) {
      trajectory::JointTrajectory t;
      t.joint_names = {"joint_10"};
      t.points.push_back({{(i % 2) ? 0.01 : 0.0}, {}, {}, 0.05});
      const std::string id = c.send(t);
      const std::int64_t written = c.last_write_realtime_ns();
      std::optional<std::int64_t> first_tick;
      for (;;) {
        auto r = c.next_status(id, 5.0);
        if (!r) throw CtlError(kExitNoDaemon, "no status for " + id);
        if (is_duplicate_refusal(*r)) continue;
        if (r->outcome == dds::Outcome::kAccepted &&
            r->reason_text.rfind("running since tick", 0) == 0) {
          first_tick = r->stamp_realtime_ns;
        }
        if (r->outcome != dds::Outcome::kAccepted) {
          if (r->outcome != dds::Outcome::kSucceeded) {
            throw CtlError(kExitAborted, id + ": " + r->reason_text);
          }
          break;
        }
      }
      if (first_tick) latency_us.push_back(static_cast<double>(*first_tick - written) / 1e3);
      std::this_thread::sleep_for(std::chrono::microseconds(jitter_us(rng)));
    }

    // 2. ddsperf ping-pong on the same config, the daemon still running.
    const DdsperfResult perf = run_ddsperf(domain + 1, ddsperf_s, work);
    const std::vector<double>& rtt50 = perf.rtt50;
    const std::vector<double>& rtt99 = perf.rtt99;

    // 3. Telemetry for telemetry_s: best effort and reliable, read side by side.
    ClientOptions co2 = co;
    Client c2(co2);
    Recorder best(c), reliable(c2, true);
    const std::uint64_t dropped0 = c.wait_status(5.0).counters.telemetry_dropped;
    // Both readers matched: wait for the first samples.
    const std::int64_t until = monotonic_ns() + 10'000'000'000;
    while ((best.poll() == 0 || reliable.poll() == 0) && monotonic_ns() < until) {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    best.clear();
    reliable.clear();
    const std::int64_t end = monotonic_ns() + static_cast<std::int64_t>(telemetry_s * 1e9);
    while (monotonic_ns() < end) {
      best.poll();
      reliable.poll();
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    best.poll();
    reliable.poll();
    const dds::ArmState last = c.wait_status(5.0);
    const LossReport lb = best.loss(), lr = reliable.loss();

    std::printf("## trocar-dds-bench (domain %d, loopback config, %s)\n\n", domain,
                config_file.empty() ? "built-in tools/config/cyclonedds-loopback.xml"
                                    : config_file.c_str());
    std::printf("| figure | median | p99 | n |\n|---|---|---|---|\n");
    std::printf("| JointTrajectory write → first tick using it | %.0f us | %.0f us | %zu |\n",
                percentile(latency_us, 0.5), percentile(latency_us, 0.99), latency_us.size());
    std::printf(
        "| ddsperf ping-pong round trip (12-byte samples, per-second medians) | %.1f us | "
        "%.1f us | %zu s |\n",
        percentile(rtt50, 0.5), percentile(rtt99, 0.5), rtt50.size());
    std::printf("| ddsperf one-way (round trip / 2) | %.1f us | %.1f us | |\n",
                percentile(rtt50, 0.5) / 2, percentile(rtt99, 0.5) / 2);
    std::printf(
        "\n| telemetry %.0f s at %.0f Hz | expected | received | lost | lost %% |\n"
        "|---|---|---|---|---|\n",
        telemetry_s, s.period_ns > 0 ? 1e9 / static_cast<double>(s.period_ns) : 0.0);
    for (auto [name, l] :
         {std::pair{"best-effort reader (trocar/v1/joint_telemetry)", lb},
          std::pair{"reliable recorder (trocar/v1/joint_telemetry_reliable)", lr}}) {
      std::printf(
          "| %s | %llu | %llu | %llu | %.3f |\n", name, static_cast<unsigned long long>(l.expected),
          static_cast<unsigned long long>(l.received), static_cast<unsigned long long>(l.lost),
          l.expected ? 100.0 * static_cast<double>(l.lost) / static_cast<double>(l.expected) : 0.0);
    }
    std::printf(
        "\ndaemon side during the window: %llu records dropped by the RT ring; "
        "%llu overruns in total\n",
        static_cast<unsigned long long>(last.counters.telemetry_dropped - dropped0),
        static_cast<unsigned long long>(last.overruns));
    (void)c.command(dds::CommandKind::kDisable);
  } catch (const CtlError& e) {
    std::fprintf(stderr, "trocar-dds-bench: %s\n", e.what());
    rc = e.code();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "trocar-dds-bench: %s\n", e.what());
    rc = kExitError;
  }
  kill(daemon, SIGTERM);
  const int drc = wait_pid(daemon, 15);
  if (drc != 0) {
    std::fprintf(stderr, "trocar-dds-bench: trocard exited %d (log %s/trocard.log)\n", drc,
                 work.c_str());
    if (rc == 0) rc = kExitError;
  }
  return rc;
}
