// trocar-record: records one arm's DDS topics, losslessly, to an MCAP file (see
// tools/record/README.md), or rebuilds a cut recording (--recover IN OUT).

#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <string>
#include <vector>

#include "trocar/mcap/reader.hpp"
#include "trocar/record/recorder.hpp"

namespace {

int recover(const std::string& in, const std::string& out) {
  try {
    const trocar::mcap::RecoverReport r = trocar::mcap::recover(in, out);
    std::printf("recovered %llu messages in %llu chunks from %s into %s (input %s)\n",
                static_cast<unsigned long long>(r.messages_written),
                static_cast<unsigned long long>(r.chunks_written), in.c_str(), out.c_str(),
                r.scan.complete    ? "complete"
                : r.scan.truncated ? "cut short: it ends inside a record"
                                   : "without DataEnd");
    if (!r.scan.corruption.empty()) {
      std::fprintf(stderr,
                   "trocar-record: --recover: %s: corrupt record, recovered everything before it: "
                   "%s\n",
                   in.c_str(), r.scan.corruption.c_str());
      return 1;
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "trocar-record: --recover: %s\n", e.what());
    return 2;
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"trocar-record: lossless MCAP recording of one arm's DDS topics"};
  trocar::record::RecorderOptions o;
  double duration_s = 0.0;
  std::vector<std::string> recover_files;
  app.add_option("--arm", o.arm, "arm id (the DDS partition)");
  app.add_option("--domain", o.domain, "DDS domain id")->check(CLI::Range(0, 232));
  app.add_option("--dds-config", o.dds_config,
                 "Cyclone config file/URI/XML (default: the built-in loopback config)");
  app.add_option("-o,--output", o.output,
                 "the MCAP file to write (never replaced; strftime fields such as %Y%m%d-%H%M%S "
                 "are expanded, in UTC)");
  app.add_option("--duration", duration_s, "stop after this many seconds (0: until SIGTERM)")
      ->check(CLI::Range(0.0, 1e9));
  app.add_option("--ros2-namespace", o.ros2_namespace,
                 "the ROS 2 namespace of the daemon's ROS 2 / CRTK profile (default: trocard's, "
                 "/<arm>)");
  bool no_ros2 = false;
  auto* no_ros2_flag =
      app.add_flag("--no-ros2", no_ros2, "do not record the ROS 2 / CRTK profile's topics");
  app.add_flag("--ros2-telemetry", o.ros2_telemetry,
               "also record the profile's per-tick mirrors of the telemetry (measured_js, "
               "setpoint_js, measured_cp: about 0.7 % of a core each at 1 kHz)")
      ->excludes(no_ros2_flag);
  app.add_option("--queue", o.queue_capacity, "samples queued for the writer thread")
      ->check(CLI::Range(16, 1 << 24));
  app.add_option("--chunk-period", o.chunk_period_s,
                 "write a chunk at least this often [s] (what a killed recorder can lose)")
      ->check(CLI::Range(0.01, 60.0));
  app.add_option("--test-write-delay-ms", o.test_write_delay_ms,
                 "test only: delay every write batch (a slow disk)")
      ->group("");
  app.add_option("--recover", recover_files,
                 "IN OUT: rebuild a complete, indexed file from a cut recording")
      ->expected(2);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  }
  if (!recover_files.empty()) return recover(recover_files[0], recover_files[1]);
  o.ros2 = !no_ros2;
  if (o.output.empty()) {
    std::fprintf(stderr, "trocar-record: -o/--output FILE is required\n");
    return 2;
  }
  if (o.output.find('%') != std::string::npos) {
    // strftime fields (UTC): a service's every start gets a file of its own.
    const std::time_t now = std::time(nullptr);
    std::tm tm{};
    gmtime_r(&now, &tm);
    char buf[4096];
    if (std::strftime(buf, sizeof buf, o.output.c_str(), &tm) == 0) {
      std::fprintf(stderr, "trocar-record: -o %s: the strftime pattern expands to nothing\n",
                   o.output.c_str());
      return 2;
    }
    o.output = buf;
  }

  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGTERM);
  sigaddset(&stop_signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

  std::unique_ptr<trocar::record::Recorder> rec;
  try {
    rec = std::make_unique<trocar::record::Recorder>(o);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "trocar-record: %s\n", e.what());
    return 2;
  }
  rec->start();
  std::printf("recording arm '%s' (domain %d) to %s\n", o.arm.c_str(), o.domain, o.output.c_str());
  std::fflush(stdout);
  timespec timeout{};
  const bool forever = duration_s <= 0.0;
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(duration_s);
  while (true) {
    timeout.tv_sec = 0;
    timeout.tv_nsec = 200'000'000;
    if (sigtimedwait(&stop_signals, nullptr, &timeout) > 0) break;
    if (!forever && std::chrono::steady_clock::now() >= deadline) break;
  }
  rec->stop();
  const trocar::record::RecorderReport r = rec->report();
  std::uint64_t written = 0;
  for (const auto& c : r.channels) {
    written += c.written;
    if (c.ticks_missing > 0) {
      std::printf("  %-36s ticks missing (DDS dropped them): %llu\n", c.topic.c_str(),
                  static_cast<unsigned long long>(c.ticks_missing));
    }
    if (c.superseded > 0) {
      std::printf("  %-36s %llu not recorded: the reliable setpoints carry them\n", c.topic.c_str(),
                  static_cast<unsigned long long>(c.superseded));
    }
    if (c.taken > 0 || c.lost_queue + c.lost_write > 0) {
      std::printf("  %-36s taken %llu written %llu lost %llu (queue %llu, write %llu)\n",
                  c.topic.c_str(), static_cast<unsigned long long>(c.taken),
                  static_cast<unsigned long long>(c.written),
                  static_cast<unsigned long long>(c.lost_queue + c.lost_write),
                  static_cast<unsigned long long>(c.lost_queue),
                  static_cast<unsigned long long>(c.lost_write));
    }
  }
  std::printf("recorded %llu messages, %llu chunks, %llu bytes; lost %llu\n",
              static_cast<unsigned long long>(written), static_cast<unsigned long long>(r.chunks),
              static_cast<unsigned long long>(r.bytes), static_cast<unsigned long long>(r.lost));
  if (r.daemon_infos == 0) {
    std::printf(
        "no DaemonInfo came from the daemon: the file has no trocar.daemon metadata (what "
        "trocard ran is not recorded)\n");
  }
  if (!r.write_error.empty()) {
    std::fprintf(stderr, "trocar-record: %s\n", r.write_error.c_str());
    return 1;
  }
  return r.lost > 0 ? 1 : 0;
}
