// Hardware-in-the-loop with the REAL daemon (issue 6): runtime::Service (the control loop, RT
// thread, supervisor, adaptive PD + DRNN) on the canopen backend, configured from
// tests/hil/trocard-canopen-hil.yaml, against trocar-sim-drive serving joints 10 and 11 of
// the project's plant (trocar::plant, one coupled plant stepped per SYNC) on a kernel vcan0, with
// candump (can-utils) logging the wire beside every test as an independent observer.
//
// Runs inside the qemu guest (run-in-qemu.sh, CTest hil_daemon_vcan_qemu). TCG timing is noisy,
// so the control period is 4 ms and every budget is stated in control cycles. Each fault test
// measures, from the daemon's telemetry, the cycles from the injection to the latched fault and to
// the safe state (torque off, every drive reported disabled / fault), and, from the candump log,
// the SYNCs until the drive's own statusword shows its power stage off.
//
// SimBackendTracksTheSameSawtooth needs no CAN: it runs the same config on the sim backend (the
// same plant in-process) as the reference the CAN figures are compared with.

#include <fcntl.h>
#include <gtest/gtest.h>
#include <net/if.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "timer_probe.hpp"
#include "trocar/canopen/bus_load.hpp"
#include "trocar/canopen/canopen_bus.hpp"
#include "trocar/canopen/sdo_client.hpp"
#include "trocar/ctl/client.hpp"
#include "trocar/dds/convert.hpp"
#include "trocar/rt/clock.hpp"
#include "trocar/runtime/daemon_config.hpp"
#include "trocar/runtime/service.hpp"
#include "trocar/scenario/paper_run.hpp"

extern char** environ;

namespace trocar::hil {
namespace {

using canopen::Frame;
using canopen::State;

constexpr const char* kControl = "/tmp/trocar-hil-control";
constexpr const char* kEmulatorOut = "/tmp/trocar-hil-emulator.out";
constexpr const char* kEmulatorErr = "/tmp/trocar-hil-emulator.err";
constexpr const char* kCandumpLog = "/tmp/trocar-hil-candump.log";
constexpr std::uint8_t kNode10 = 10;
constexpr std::uint8_t kNode11 = 11;
// RK4 step bound of the emulator's plant [s]. Under TCG a plant step costs ~100x what it does
// natively; at the sim backend's 1e-4 s (40 steps per 4 ms SYNC) stepping alone took 5 ms per
// SYNC on a loaded host. 2e-4 s stays inside RK4's stability bound for the stiffest term (joint
// 11's smoothed Coulomb seal friction, h < 2.8e-4 s); the sim-backend reference uses the same.
constexpr double kMaxSubstep = 2e-4;
constexpr const char* kMaxSubstepArg = "2e-4";

bool vcan_available() {
  const int fd = ::socket(PF_CAN, SOCK_RAW, 1);
  if (fd < 0) return false;
  ::close(fd);
  return ::if_nametoindex("vcan0") != 0;
}

std::string config_path() {
  const char* p = std::getenv("TROCAR_HIL_CONFIG");
  return p != nullptr ? p : TROCAR_HIL_CONFIG_DEFAULT;
}

runtime::DaemonConfig hil_config() { return runtime::load_daemon_config(config_path()); }

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

pid_t spawn(const std::vector<std::string>& args, const char* out, const char* err) {
  std::vector<std::string> a = args;
  std::vector<char*> argv;
  for (auto& s : a) argv.push_back(s.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  if (out != nullptr) {
    posix_spawn_file_actions_addopen(&actions, 1, out, O_WRONLY | O_CREAT | O_TRUNC, 0644);
  }
  if (err != nullptr) {
    posix_spawn_file_actions_addopen(&actions, 2, err, O_WRONLY | O_CREAT | O_TRUNC, 0644);
  }
  pid_t pid = 0;
  const int rc = posix_spawnp(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  return rc == 0 ? pid : -1;
}

void stop_process(pid_t& pid, int sig = SIGTERM) {
  if (pid <= 0) return;
  ::kill(pid, sig);
  for (int i = 0; i < 200; ++i) {
    int status = 0;
    if (::waitpid(pid, &status, WNOHANG) == pid) {
      pid = 0;
      return;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ::kill(pid, SIGKILL);
  ::waitpid(pid, nullptr, 0);
  pid = 0;
}

/// Runs `args` to completion (at most `timeout_s`), stdout and stderr to `log`; its exit code,
/// 124 when it had to be killed.
int run_to_end(const std::vector<std::string>& args, const char* log, double timeout_s) {
  pid_t pid = spawn(args, log, log);
  if (pid <= 0) return -1;
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < until) {
    int status = 0;
    if (::waitpid(pid, &status, WNOHANG) == pid) {
      return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ::kill(pid, SIGKILL);
  ::waitpid(pid, nullptr, 0);
  return 124;
}

/// One line of `candump -L`: "(1700000000.123456) vcan0 18A#2700E80300000000".
struct WireFrame {
  double t = 0.0;
  std::uint32_t id = 0;
  std::vector<std::uint8_t> data;
  [[nodiscard]] std::uint16_t u16(std::size_t at) const {
    return static_cast<std::uint16_t>(data.at(at) | (data.at(at + 1) << 8));
  }
};

std::vector<WireFrame> parse_candump(const std::string& text) {
  std::vector<WireFrame> out;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    const auto open = line.find('(');
    const auto close = line.find(')');
    const auto hash = line.find('#');
    if (open == std::string::npos || close == std::string::npos || hash == std::string::npos) {
      continue;
    }
    WireFrame f;
    f.t = std::stod(line.substr(open + 1, close - open - 1));
    const auto space = line.rfind(' ', hash);
    f.id = static_cast<std::uint32_t>(
        std::stoul(line.substr(space + 1, hash - space - 1), nullptr, 16));
    std::string hex = line.substr(hash + 1);
    if (!hex.empty() && hex[0] == 'R') continue;
    for (std::size_t i = 0; i + 1 < hex.size(); i += 2) {
      if (!std::isxdigit(static_cast<unsigned char>(hex[i]))) break;
      f.data.push_back(static_cast<std::uint8_t>(std::stoul(hex.substr(i, 2), nullptr, 16)));
    }
    out.push_back(std::move(f));
  }
  return out;
}

bool power_stage_off(State s) {
  return s == State::kSwitchOnDisabled || s == State::kReadyToSwitchOn || s == State::kSwitchedOn ||
         s == State::kFault || s == State::kNotReadyToSwitchOn;
}

/// SYNCs on the wire from the first frame at or after `t0` up to the first TPDO1 of `node` whose
/// statusword shows the power stage off (or -1 if it never did).
int syncs_until_drive_off(const std::vector<WireFrame>& wire, double t0, std::uint8_t node) {
  int syncs = 0;
  for (const WireFrame& f : wire) {
    if (f.t < t0) continue;
    if (f.id == 0x080) ++syncs;
    if (f.id == 0x180U + node && f.data.size() >= 2 &&
        power_stage_off(canopen::decode_statusword(f.u16(0)))) {
      return syncs;
    }
  }
  return -1;
}

/// Wall time of the kernel clock candump stamps with (CLOCK_REALTIME) [s].
double wall_now() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

/// The outcome of waiting for settled timing on the wire.
struct WireSettle {
  bool settled = false;
  std::string text;
};

/// Waits (at most kSettleTimeoutS) until kSettledPeriods consecutive SYNC periods on vcan0 are
/// within ±50 % of `period_s` (kernel receive stamps); says how long it waited and the longest
/// SYNC gap seen meanwhile.
WireSettle wait_settled_on_wire(double period_s);

void control(const std::string& line) {
  std::ofstream out(kControl);
  out << line << "\n";
}

/// Whether the guest's timing has settled: `needed` consecutive control periods (from the
/// loop's own tick times) within ±50 % of the nominal period. Under TCG the guest stalls for tens
/// of ms to seconds when the host is busy; a case acts (enables, injects) only once the loop has
/// run steadily again, so that its verdict judges the code, not the host. The longest period
/// seen while waiting is kept: it is printed with the case's figures.
class TimingSettle {
 public:
  TimingSettle(double period_s, std::uint64_t needed)
      : period_ns_(static_cast<std::int64_t>(period_s * 1e9)), needed_(needed) {}
  /// Feeds one tick (its number and CLOCK_MONOTONIC time). @return settled after this tick.
  bool feed(std::uint64_t tick, std::int64_t time_ns) {
    if (last_tick_ != 0 && tick == last_tick_ + 1) {
      const std::int64_t dt = time_ns - last_ns_;
      worst_ns_ = std::max(worst_ns_, dt);
      run_ = 2 * std::abs(dt - period_ns_) <= period_ns_ ? run_ + 1 : 0;
    } else {
      run_ = 0;  // a tick not seen: no period to judge
    }
    last_tick_ = tick;
    last_ns_ = time_ns;
    return settled();
  }
  [[nodiscard]] bool settled() const noexcept { return run_ >= needed_; }
  /// Restarts the count (a new phase: the next action waits for its own steady run).
  void restart() noexcept { run_ = 0; }
  [[nodiscard]] double worst_period_ms() const noexcept {
    return static_cast<double>(worst_ns_) * 1e-6;
  }
  [[nodiscard]] std::uint64_t run() const noexcept { return run_; }

 private:
  std::int64_t period_ns_;
  std::uint64_t needed_;
  std::uint64_t run_ = 0;
  std::uint64_t last_tick_ = 0;
  std::int64_t last_ns_ = 0;
  std::int64_t worst_ns_ = 0;
};

/// Consecutive periods within tolerance before a case enables the arm or injects a fault
/// (100 ms at 4 ms), and how long it may wait for them.
constexpr std::uint64_t kSettledPeriods = 25;
constexpr double kSettleTimeoutS = 30.0;

/// Starts `inner` (the paper-run client, which enables at on_start) only once the loop has read
/// steady, fresh feedback from every drive for `steady` ticks: TCG start-up transients (first
/// SYNCs, page faults) would otherwise have the enable refused as stale.
class DelayedStart : public runtime::ServiceClient {
 public:
  DelayedStart(runtime::ServiceClient& inner, std::uint64_t steady, double period_s)
      : inner_(inner), steady_(steady), settle_(period_s, kSettledPeriods) {}
  bool poll(runtime::ControlLoop& loop) override {
    if (!started_) {
      if (wait_until_ == 0) {
        wait_until_ = rt::monotonic_ns() + static_cast<std::int64_t>(kSettleTimeoutS * 1e9);
      }
      // After the bounded wait start anyway: the inner client then reports why it cannot
      // enable, and the stall seen is printed.
      const bool ready = ticks_ >= steady_ && settle_.settled();
      if (!ready && rt::monotonic_ns() < wait_until_) return true;
      started_ = true;
      std::printf("HIL settle: %s after waiting; longest period seen %.1f ms\n",
                  ready ? "settled" : "NOT settled (bounded wait over)", settle_.worst_period_ms());
      std::fflush(stdout);
      inner_.on_start(loop);
    }
    return inner_.poll(loop);
  }
  void on_telemetry(const runtime::TelemetryRecord& r) override {
    bool known = r.joint_count > 0;
    for (std::uint32_t j = 0; j < r.joint_count; ++j) {
      known = known && r.joints[j].drive_state == hal::DriveState::kDisabled;
    }
    ticks_ = known ? ticks_ + 1 : 0;
    if (!started_) (void)settle_.feed(r.tick, r.time_ns);
    if (started_) inner_.on_telemetry(r);
  }
  void on_outcome(runtime::ControlLoop& loop, const trajectory::Outcome& o) override {
    if (started_) inner_.on_outcome(loop, o);
  }
  void on_reply(const safety::CommandReply& reply) override {
    if (started_) inner_.on_reply(reply);
  }

 private:
  runtime::ServiceClient& inner_;
  std::uint64_t steady_;
  TimingSettle settle_;
  std::uint64_t ticks_ = 0;
  std::int64_t wait_until_ = 0;
  bool started_ = false;
};

class HilDaemonTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!vcan_available()) {
      if (std::getenv("TROCAR_REQUIRE_VCAN") != nullptr) FAIL() << "vcan0 is not usable";
      GTEST_SKIP() << "no vcan0: run through tests/hil/run-in-qemu.sh";
    }
    config_ = hil_config();
    const char* candump = std::getenv("TROCAR_CANDUMP");
    candump_ =
        spawn({candump != nullptr ? candump : "candump", "-L", "vcan0"}, kCandumpLog, nullptr);
    ASSERT_GT(candump_, 0) << "cannot start candump (Debian can-utils)";
    const char* emulator = std::getenv("TROCAR_DRIVE_EMULATOR");
    char counts[32];
    std::snprintf(counts, sizeof counts, "%.9g", config_.canopen.drives[0].counts_per_unit);
    char rated[32];
    std::snprintf(rated, sizeof rated, "%.9g", config_.canopen.drives[0].rated_torque);
    ::unlink(kControl);
    // SCHED_FIFO 70, below the daemon's control thread (80): the drives answer each SYNC as
    // independent hardware would, whatever the daemon's non-RT threads and candump are doing.
    emulator_ = spawn({emulator != nullptr ? emulator : "trocar-sim-drive", "--interface", "vcan0",
                       "--plant", "default", "--node", std::to_string(kNode10), "--node",
                       std::to_string(kNode11), "--counts-per-rad", counts, "--rated-torque", rated,
                       "--control", kControl, "--max-substep", kMaxSubstepArg, "--priority", "70"},
                      kEmulatorOut, kEmulatorErr);
    ASSERT_GT(emulator_, 0) << "cannot start trocar-sim-drive";
    canopen::SocketcanTransport probe("vcan0", {});
    canopen::SdoClient sdo(probe, std::chrono::milliseconds(100));
    for (int i = 0; i < 50; ++i) {
      try {
        if (sdo.upload(kNode11, canopen::od::kDeviceType, 0) == 0x00020192U) return;
      } catch (const canopen::SdoError&) {
      }
    }
    FAIL() << "the drive emulator did not answer within 5 s:\n" << read_file(kEmulatorErr);
  }
  void TearDown() override {
    stop_process(candump_);
    stop_process(emulator_);
  }
  /// Stops candump and the emulator; returns the wire log, after printing the longest gaps
  /// between SYNCs and between each node's heartbeats (what a TCG stall looks like on the wire)
  /// and the emulator's own summary (frames the kernel refused to send).
  std::vector<WireFrame> finish() {
    TearDown();
    std::vector<WireFrame> wire = parse_candump(read_file(kCandumpLog));
    print_gaps(wire);
    std::printf("HIL emulator summary:\n%s", read_file(kEmulatorOut).c_str());
    return wire;
  }
  static void print_gaps(const std::vector<WireFrame>& wire) {
    for (const std::uint32_t id : {0x080U, 0x700U + kNode10, 0x700U + kNode11, 0x77FU}) {
      double last = -1.0;
      double worst = 0.0;
      double at = 0.0;
      std::size_t n = 0;
      for (const WireFrame& w : wire) {
        if (w.id != id) continue;
        ++n;
        if (last >= 0.0 && w.t - last > worst) {
          worst = w.t - last;
          at = w.t;
        }
        last = w.t;
      }
      std::printf(
          "HIL wire: COB-ID 0x%03X: %zu frames, longest gap %.1f ms (ending %.3f s into "
          "the log)\n",
          id, n, worst * 1e3, wire.empty() ? 0.0 : at - wire.front().t);
    }
  }
  runtime::DaemonConfig config_;
  pid_t emulator_ = 0;
  pid_t candump_ = 0;
};

double period_ms(const runtime::DaemonConfig& c) { return c.period_s * 1e3; }

WireSettle wait_settled_on_wire(double period_s) {
  socketcan::Channel wire("vcan0");
  const double start = wall_now();
  const auto period_ns = static_cast<std::int64_t>(period_s * 1e9);
  std::int64_t last = 0, worst = 0;
  std::uint64_t run = 0;
  while (wall_now() < start + kSettleTimeoutS && run < kSettledPeriods) {
    if (!wire.wait_readable(std::chrono::milliseconds(100))) continue;
    Frame f;
    while (wire.receive(f) == socketcan::IoStatus::kOk) {
      if (f.id != 0x080 || f.timestamp_ns == 0) continue;
      if (last != 0) {
        const std::int64_t dt = f.timestamp_ns - last;
        worst = std::max(worst, dt);
        run = 2 * std::abs(dt - period_ns) <= period_ns ? run + 1 : 0;
      }
      last = f.timestamp_ns;
    }
  }
  WireSettle s;
  s.settled = run >= kSettledPeriods;
  char b[256];
  std::snprintf(b, sizeof b,
                "%s after %.1f s: %llu consecutive SYNC periods within 50 %% of %.1f ms; longest "
                "SYNC gap meanwhile %.1f ms",
                s.settled ? "timing settled" : "timing NOT settled", wall_now() - start,
                static_cast<unsigned long long>(run), period_s * 1e3,
                static_cast<double>(worst) * 1e-6);
  s.text = b;
  return s;
}

// ------------------------------------------------------------------ the shipped trocard over DDS

/// The HIL config with DDS on (domain 7, the built-in loopback-only Cyclone config on the guest's
/// lo), written for trocard. @return its path.
std::string write_dds_config() {
  std::string yaml = read_file(config_path());
  const std::string off = "dds:\n  enabled: false";
  if (yaml.find(off) == std::string::npos) return "";
  yaml.replace(yaml.find(off), off.size(), "dds:\n  enabled: true\n  domain_id: 7");
  const char* path = "/tmp/trocard-hil-dds.yaml";
  std::ofstream out(path);
  out << yaml;
  return path;
}

/// What one injection did, seen by the daemon (its ArmStatus and reliable telemetry, in its tick
/// numbers) and, after the run, by candump (in SYNCs).
struct Injection {
  std::string name;
  std::string error;                  ///< why the case could not run ("" if it did)
  double settle_worst_ms = 0.0;       ///< longest control period seen while waiting to settle
  std::uint64_t injected_tick = 0;    ///< last telemetry tick taken at the injection
  double inject_wall = 0.0;           ///< CLOCK_REALTIME of the injection (candump's clock)
  double watch_end_wall = 0.0;        ///< CLOCK_REALTIME at the end of the watch
  std::uint64_t fault_tick = 0;       ///< ArmStatus counters.ticks of the first FAULT status
  std::uint64_t drives_off_tick = 0;  ///< first tick every drive reported disabled or fault
  std::optional<dds::FaultInfo> fault;
  std::uint64_t lost_before = 0;  ///< telemetry ticks missing before the injection
  // From the wire (after finish()): SYNCs from the injection until the master first commands a
  // drive out of operation enabled, and until it commands every drive off (torque 0).
  int reaction_syncs = -1;
  int off_syncs = -1;

  [[nodiscard]] bool faulted() const { return fault.has_value(); }
  [[nodiscard]] std::string fault_text() const { return fault ? fault->text : "no fault"; }
};

/// The shipped `trocard` on the canopen backend with the reliable telemetry stream, commanded
/// over DDS with trocarctl's client library (the same code `trocarctl enable` runs): each
/// injection waits for settled timing and `inject_after` enabled ticks, injects through the
/// emulator's control FIFO, then watches `watch` ticks of telemetry.
class TrocardSession {
 public:
  explicit TrocardSession(const runtime::DaemonConfig& config) : config_(config) {
    const std::string path = write_dds_config();
    if (path.empty()) {
      error_ = "the HIL config no longer says dds: enabled: false";
      return;
    }
    const char* trocard = std::getenv("TROCAR_TROCARD");
    pid_ = spawn(
        {trocard != nullptr ? trocard : "trocard", "--config", path, "--dds-reliable-telemetry"},
        kLog, kLog);
    if (pid_ <= 0) {
      error_ = "cannot start trocard";
      return;
    }
    co_.arm = config.arm_id;
    co_.domain = 7;
    // Each command waits this long for its reply; a command left unanswered is retried, and
    // after three a new participant is made (see connect()).
    co_.timeout_s = 5.0;
    try {
      connect();
    } catch (const std::exception& e) {
      error_ = std::string("trocard did not come up: ") + e.what() + "\n" + read_file(kLog);
    }
  }
  TrocardSession(const TrocardSession&) = delete;
  TrocardSession& operator=(const TrocardSession&) = delete;
  ~TrocardSession() { (void)stop(); }

  /// A new participant: status, the reliable telemetry and the command endpoints, matched
  /// before the case acts (commands created late were seen to go unanswered for tens of seconds
  /// in the guest, while the streams flowed).
  void connect() {
    client_.reset();
    client_ = std::make_unique<ctl::Client>(co_);
    (void)client_->wait_status(60.0);
    (void)client_->telemetry(true);
    client_->wait_matched_commands();
  }
  /// Sends `kind`; @return whether a reply came. Three unanswered in a row: reconnect.
  bool command(const char* name, dds::CommandKind kind) {
    try {
      (void)client_->command(kind);
      unanswered_ = 0;
      return true;
    } catch (const ctl::CtlError& e) {
      std::printf("HIL %s: %s: %s; retried\n", name, dds::to_string(kind), e.what());
      if (++unanswered_ >= 3) {
        unanswered_ = 0;
        std::printf("HIL %s: a new DDS participant\n", name);
        connect();
      }
      return false;
    }
  }
  [[nodiscard]] const std::string& error() const { return error_; }
  [[nodiscard]] std::uint64_t telemetry_lost() const { return lost_; }

  /// SIGTERM; @return trocard's exit code (-1 if it had to be killed or never ran).
  int stop() {
    client_.reset();
    if (pid_ <= 0) return exit_code_;
    ::kill(pid_, SIGTERM);
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    int status = 0;
    while (::waitpid(pid_, &status, WNOHANG) != pid_) {
      if (std::chrono::steady_clock::now() > until) {
        ::kill(pid_, SIGKILL);
        ::waitpid(pid_, &status, 0);
        pid_ = 0;
        return exit_code_ = -1;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    pid_ = 0;
    exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    return exit_code_;
  }
  [[nodiscard]] static std::string log() { return read_file(kLog); }

  /// Enables (once settled), waits for `inject_after` settled enabled ticks, injects, watches.
  Injection inject(const char* name, const std::function<void()>& act, std::uint64_t watch = 150,
                   std::uint64_t inject_after = 100) {
    Injection in;
    in.name = name;
    if (!error_.empty()) {
      in.error = error_;
      return in;
    }
    TimingSettle settle(config_.period_s, kSettledPeriods);
    const std::int64_t give_up = rt::monotonic_ns() + 90'000'000'000;
    std::int64_t last_enable = 0;
    std::uint64_t enabled_run = 0;
    int stall_faults = 0;
    bool all_enabled = false, all_known = false;
    try {
      // Enable once settled; inject after `inject_after` enabled ticks, the last
      // kSettledPeriods of them within tolerance.
      while (enabled_run < inject_after || !settle.settled()) {
        if (rt::monotonic_ns() > give_up) {
          in.error = "the host never let the guest run " + std::to_string(inject_after) +
                     " enabled ticks ending in " + std::to_string(kSettledPeriods) +
                     " settled periods within 90 s (settled run " + std::to_string(settle.run()) +
                     ", longest period " + std::to_string(settle.worst_period_ms()) +
                     " ms): no verdict on the code\n" + log();
          return in;
        }
        take([&](const dds::JointTelemetrySample& t) {
          (void)settle.feed(t.tick, t.monotonic_ns);
          all_enabled = t.drive_state._length > 0;
          all_known = t.drive_state._length > 0;
          for (std::uint32_t j = 0; j < t.drive_state._length; ++j) {
            all_enabled = all_enabled && t.drive_state._buffer[j] == trocar_v1_DRIVE_ENABLED;
            all_known = all_known && t.drive_state._buffer[j] != trocar_v1_DRIVE_UNKNOWN &&
                        t.drive_state._buffer[j] != trocar_v1_DRIVE_FAULT;
          }
          enabled_run = all_enabled ? enabled_run + 1 : 0;
        });
        const auto& status = client_->poll_status();
        const bool enabled = status && (status->state == dds::SupervisorState::kEnabled ||
                                        status->state == dds::SupervisorState::kTracking);
        if (status && status->state == dds::SupervisorState::kFault) {
          // Before the injection a fault is the host's doing (a stall of the guest ages the
          // feedback): say so, reset and start again, a bounded number of times.
          const std::string why =
              status->faults.empty() ? std::string("?") : status->faults.front().text;
          if (++stall_faults > 3) {
            in.error = "faulted before the injection 4 times (longest period " +
                       std::to_string(settle.worst_period_ms()) + " ms): " + why;
            return in;
          }
          std::printf("HIL %s: faulted before the injection (longest period %.1f ms): %s; reset\n",
                      name, settle.worst_period_ms(), why.c_str());
          (void)command(name, dds::CommandKind::kReset);
          (void)client_->wait_status_until(
              [](const dds::ArmState& a) { return a.state != dds::SupervisorState::kFault; }, 10.0);
          settle.restart();
          enabled_run = 0;
          last_enable = 0;
          continue;
        }
        // Enable once settled, and again every 500 ms while not enabled (an enable refused
        // for feedback that is not steady yet).
        const std::int64_t now = rt::monotonic_ns();
        if (!enabled && settle.settled() && all_known && now - last_enable > 500'000'000) {
          if (in.settle_worst_ms == 0.0) in.settle_worst_ms = settle.worst_period_ms();
          (void)command(name, dds::CommandKind::kEnable);
          last_enable = rt::monotonic_ns();
        }
        if (!enabled) enabled_run = 0;
        // The reader's history is deep: polling slowly leaves the guest's CPU to the loop.
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
      if (in.settle_worst_ms == 0.0) in.settle_worst_ms = settle.worst_period_ms();
      in.inject_wall = wall_now();
      // The telemetry taken so far lags the loop (DDS, the poll): the injection's tick is the
      // first whose CLOCK_REALTIME stamp is at or after it, found while watching.
      const auto inject_ns = static_cast<std::int64_t>(in.inject_wall * 1e9);
      const std::uint64_t taken_at_injection = last_tick_;
      // Ticks lost before the injection (a starved guest while enabling) are printed; the ones
      // that count are those of the watch.
      in.lost_before = lost_;
      lost_ = 0;
      act();
      // Watch: the first FAULT status, the first tick every drive reports off.
      while (in.injected_tick == 0 || last_tick_ <= in.injected_tick + watch) {
        if (rt::monotonic_ns() > give_up) {
          in.error = "telemetry stopped at tick " + std::to_string(last_tick_) + "\n" + log();
          return in;
        }
        take([&](const dds::JointTelemetrySample& t) {
          if (in.injected_tick == 0 && t.tick > taken_at_injection &&
              dds::to_ns(t.stamp) >= inject_ns) {
            in.injected_tick = t.tick;
          }
          if (in.injected_tick == 0) return;
          bool off = t.drive_state._length > 0;
          for (std::uint32_t j = 0; j < t.drive_state._length; ++j) {
            off = off && (t.drive_state._buffer[j] == trocar_v1_DRIVE_DISABLED ||
                          t.drive_state._buffer[j] == trocar_v1_DRIVE_FAULT);
          }
          if (off && in.drives_off_tick == 0 && t.tick >= in.injected_tick) {
            in.drives_off_tick = t.tick;
          }
        });
        const auto& status = client_->poll_status();
        if (status && status->state == dds::SupervisorState::kFault && !in.fault) {
          in.fault = status->faults.empty() ? dds::FaultInfo{} : status->faults.front();
          in.fault_tick = status->counters.ticks;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
      in.watch_end_wall = wall_now();
      // The ArmStatus comes from the service thread, which a busy guest starves (its FAULT was
      // seen up to 93 ticks late): when the drives went off in the watch, wait for it (bounded).
      if (!in.fault && in.drives_off_tick != 0) {
        const auto status = client_->wait_status_until(
            [](const dds::ArmState& a) { return a.state == dds::SupervisorState::kFault; }, 5.0);
        if (status) {
          in.fault = status->faults.empty() ? dds::FaultInfo{} : status->faults.front();
          in.fault_tick = status->counters.ticks;
        }
      }
    } catch (const std::exception& e) {
      in.error = std::string("DDS: ") + e.what() + "\n" + log();
    }
    return in;
  }

 private:
  static constexpr const char* kLog = "/tmp/trocar-hil-trocard.log";
  template <class Fn>
  void take(Fn&& fn) {
    auto& reader = client_->telemetry(true);
    for (;;) {
      const dds_return_t n = reader.take(
          [&](const dds::JointTelemetrySample& t, const dds_sample_info_t&) {
            if (last_tick_ != 0 && t.tick > last_tick_ + 1) lost_ += t.tick - last_tick_ - 1;
            last_tick_ = std::max(last_tick_, static_cast<std::uint64_t>(t.tick));
            fn(t);
          },
          256);
      if (n < 256) break;
    }
  }

  runtime::DaemonConfig config_;
  ctl::ClientOptions co_;
  int unanswered_ = 0;
  pid_t pid_ = 0;
  int exit_code_ = -1;
  std::string error_;
  std::unique_ptr<ctl::Client> client_;
  std::uint64_t last_tick_ = 0;
  std::uint64_t lost_ = 0;
};

/// Fills the injection's wire figures from candump's log: SYNCs from the injection (exclusive of
/// what came before it) until the master's first RPDO1 that takes a drive out of operation
/// enabled, and until the master commands every drive off (controlword not "enable operation",
/// torque 0), within the watch.
void measure_on_wire(Injection& in, const std::vector<WireFrame>& wire) {
  std::array<bool, 2> off{false, false};
  int syncs = 0;
  for (const WireFrame& w : wire) {
    if (w.t < in.inject_wall) continue;
    if (in.watch_end_wall > 0.0 && w.t > in.watch_end_wall) break;
    if (w.id == 0x080) ++syncs;
    for (std::size_t k = 0; k < 2; ++k) {
      const std::uint8_t node = k == 0 ? kNode10 : kNode11;
      if (w.id != 0x200U + node || w.data.size() < 4) continue;
      off[k] = w.u16(0) != 0x0F && w.u16(2) == 0;
      if (w.u16(0) != 0x0F && in.reaction_syncs < 0) in.reaction_syncs = syncs;
    }
    if (off[0] && off[1] && in.off_syncs < 0) in.off_syncs = syncs;
  }
}

void print_injection(const Injection& in) {
  const auto rel = [&](std::uint64_t t) {
    return t != 0 ? static_cast<long long>(t) - static_cast<long long>(in.injected_tick) : -1LL;
  };
  std::printf(
      "HIL %s (trocard over DDS): settled (longest period before %.1f ms); inject at tick %llu; "
      "daemon: fault status at +%lld ticks, drives report off at +%lld ticks; wire: master "
      "reacts after %d SYNCs, all drives commanded off after %d SYNCs; %llu telemetry ticks "
      "missing before the injection; %s\n",
      in.name.c_str(), in.settle_worst_ms, static_cast<unsigned long long>(in.injected_tick),
      rel(in.fault_tick), rel(in.drives_off_tick), in.reaction_syncs, in.off_syncs,
      static_cast<unsigned long long>(in.lost_before), in.fault_text().c_str());
  std::fflush(stdout);
}

std::uint32_t code_of(safety::FaultCode c) { return static_cast<std::uint32_t>(c); }

/// Bits of a CAN FD frame with an 11-bit identifier, `data_bytes` rounded up to a valid FD
/// length, and bit rate switch (ISO 11898-1:2015), worst-case stuffing: {nominal-rate bits,
/// data-rate bits}. Arbitration (SOF, ID, RRS, IDE, FDF, res, BRS: 17 + 4 stuff) and the end
/// (CRC delimiter, ACK, ACK delimiter, EOF, IFS: 13) run at the nominal rate; ESI, DLC, data,
/// stuff count, CRC-17/21 and their stuff bits at the data rate.
std::pair<double, double> fd_frame_bits(std::size_t data_bytes) {
  const double n = socketcan::fd_valid_length(data_bytes);
  const double crc = n <= 16 ? 17.0 : 21.0;
  const double data = 5.0 + 8.0 * n + std::floor((5.0 + 8.0 * n - 1.0) / 4.0) + 4.0 + crc +
                      std::ceil((4.0 + crc) / 4.0);
  return {17.0 + 4.0 + 13.0, data};
}

/// Worst-case load of `config`'s frames sent as CAN FD frames (same PDO layout: no packing).
double fd_load(const canopen::CanopenBusConfig& c, double data_rate) {
  const auto t = [&](std::size_t bytes) {
    const auto [nominal, data] = fd_frame_bits(bytes);
    return nominal / c.bit_rate + data / data_rate;
  };
  const double n = static_cast<double>(c.drives.size());
  const double per_cycle = t(0) + n * (t(4) + t(8) + t(4));
  const double heartbeats = 1000.0 / c.master_heartbeat_ms + n * 1000.0 / c.drive_heartbeat_ms;
  return per_cycle / c.period_s + heartbeats * t(1);
}

// ---------------------------------------------------------------------------------- (a) tracking

struct TrackingFigures {
  std::vector<scenario::RunResult> results;
  std::string error;
};

TrackingFigures track_sawtooth(const runtime::DaemonConfig& config, int periods) {
  scenario::PaperRunSpec spec;
  spec.reference.shape = reference::Shape::kSawtooth;
  spec.reference.variant = reference::Variant::kSmoothed;
  spec.periods = periods;
  scenario::PaperRunClient client({spec}, 60.0);
  DelayedStart delayed(client, 50, config.period_s);
  runtime::Service svc(config);
  svc.add_client(&delayed);
  runtime::ServiceOptions opt;
  opt.hold_timeout_s = 1.0;
  svc.run(opt);
  return {client.results(), client.error()};
}

// Bounds from what the guest measured (docs/BENCHMARKS.md, "CAN (vcan under qemu)"), with margin.
constexpr double kCanRmseBound = 0.02;  // [rad], whole reference part, adaptive, 4 ms over CAN
constexpr int kPeriods = 3;

void print_results(const char* what, const TrackingFigures& f) {
  for (const auto& r : f.results) {
    for (const auto& j : r.joints) {
      std::printf(
          "HIL %s: %s %s %s: RMSE %.5f rad (steady %.5f), max |e| %.4f, peak torque %.3f "
          "N·m, %llu samples, outcome %s\n",
          what, r.reference.c_str(), r.variant.c_str(), j.joint.c_str(), j.rmse, j.rmse_steady,
          j.max_abs_error, j.peak_torque, static_cast<unsigned long long>(j.samples),
          r.outcome.c_str());
    }
  }
}

TEST(HilReferenceTest, SimBackendTracksTheSameSawtooth) {
  runtime::DaemonConfig c = hil_config();
  c.backend = runtime::Backend::kSim;
  c.sim.plant.integration.control_period = c.period_s;
  c.sim.plant.integration.substeps = static_cast<int>(std::ceil(c.period_s / kMaxSubstep - 1e-9));
  const TrackingFigures f = track_sawtooth(c, kPeriods);
  ASSERT_TRUE(f.error.empty()) << f.error;
  ASSERT_EQ(f.results.size(), 1U);
  print_results("sim backend (reference)", f);
  EXPECT_TRUE(f.results[0].succeeded) << f.results[0].outcome;
}

TimerFigures probe_figures(double mean_period_ms, double p99_late_ms) {
  TimerFigures f;
  f.wakeups = 250;
  f.period_ms = 4.0;
  f.mean_period_ms = mean_period_ms;
  f.mean_late_ms = p99_late_ms / 4.0;
  f.p99_late_ms = p99_late_ms;
  f.max_late_ms = p99_late_ms;
  return f;
}

TEST(HilReferenceTest, SyncPeriodWithinTenPercentIsKeptWhateverTheMachineDid) {
  const PeriodVerdict v = judge_period("SYNC", 3.92, probe_figures(4.5, 92.0));
  EXPECT_TRUE(v.judgeable) << v.text;
  EXPECT_TRUE(v.ok) << v.text;
}

TEST(HilReferenceTest, SlowSyncPeriodIsJudgedBesideTheBareSleeperOfTheSameRun) {
  // 4.79 ms beside a sleeper that ran at 4.40 ms without losing whole periods: the machine's.
  PeriodVerdict v = judge_period("SYNC", 4.79, probe_figures(4.40, 3.0));
  EXPECT_TRUE(v.judgeable) << v.text;
  EXPECT_TRUE(v.ok) << v.text;
  EXPECT_NEAR(v.allowance_ms, 0.8, 1e-9);
  // The same 4.79 ms beside a sleeper that kept 4 ms: the code's.
  v = judge_period("SYNC", 4.79, probe_figures(4.0, 0.5));
  EXPECT_TRUE(v.judgeable) << v.text;
  EXPECT_FALSE(v.ok) << v.text;
  // Too fast is never the machine's.
  v = judge_period("SYNC", 3.5, probe_figures(4.6, 90.0));
  EXPECT_TRUE(v.judgeable) << v.text;
  EXPECT_FALSE(v.ok) << v.text;
}

TEST(HilReferenceTest, SlowSyncPeriodBesideAStalledSleeperFailsAsTooSlowToJudge) {
  const PeriodVerdict v = judge_period("SYNC", 4.79, probe_figures(4.2, 60.0));
  EXPECT_FALSE(v.judgeable);
  EXPECT_FALSE(v.ok);
  EXPECT_NE(v.text.find("too slow to judge"), std::string::npos) << v.text;
  EXPECT_NE(v.text.find("p99 60.000"), std::string::npos) << v.text;
}

TEST(HilReferenceTest, TimingSettlesOnlyAfterConsecutivePeriodsWithinHalfAPeriod) {
  TimingSettle settle(0.004, 3);
  std::int64_t t = 0;
  std::uint64_t tick = 1;
  const auto step = [&](double ms) {
    return settle.feed(tick++, t += static_cast<std::int64_t>(ms * 1e6));
  };
  EXPECT_FALSE(step(4.0));  // the first tick: no period yet
  EXPECT_FALSE(step(4.0));
  EXPECT_FALSE(step(4.0));
  EXPECT_TRUE(step(5.9));   // three periods within ±2 ms
  EXPECT_FALSE(step(6.1));  // a stall restarts the count
  EXPECT_FALSE(step(4.0));
  ++tick;  // a tick not seen: no period to judge
  EXPECT_FALSE(step(8.0));
  EXPECT_FALSE(step(4.0));
  EXPECT_FALSE(step(2.1));
  EXPECT_TRUE(step(4.0));
  EXPECT_NEAR(settle.worst_period_ms(), 6.1, 1e-9);
}

TEST(HilReferenceTest, ExampleConfigsLoadAndFitTheBus) {
  for (const char* path : {TROCAR_HIL_CONFIG_DEFAULT, TROCAR_CART_CONFIG_EXAMPLE}) {
    SCOPED_TRACE(path);
    const runtime::DaemonConfig c = runtime::load_daemon_config(path);
    EXPECT_EQ(c.backend, runtime::Backend::kCanopen);
    ASSERT_EQ(c.canopen.drives.size(), 2U);
    EXPECT_EQ(c.canopen.drives[0].name, "joint_10");
    const canopen::BusBudget b = canopen::bus_budget(c.canopen);
    std::printf("%s: %s at %u bit/s, %.1f ms: %zu frames/cycle, load %.1f %%\n", path,
                c.canopen.interface.c_str(), c.canopen.bit_rate, c.period_s * 1e3,
                b.frames_per_cycle, b.load * 100.0);
    EXPECT_LT(b.load, c.canopen.max_bus_load);
  }
  // A third drive on the cart's bus at 1 kHz does not fit: refused at load, with the reason.
  runtime::DaemonConfig cart = runtime::load_daemon_config(TROCAR_CART_CONFIG_EXAMPLE);
  cart.canopen.drives.push_back(cart.canopen.drives.back());
  cart.canopen.drives.back().node_id = 12;
  cart.canopen.drives.back().name = "joint_12";
  EXPECT_THROW(canopen::validate(cart.canopen), std::invalid_argument);
}

TEST_F(HilDaemonTest, TracksSmoothedSawtoothOnJoints10And11InAdaptiveModeOverCan) {
  ASSERT_EQ(config_.controller.mode, control::ControlMode::kAdaptive);
  // The machine's own timing over the same run: a bare sleeper at the control period and the
  // control thread's priority.
  TimerProbe probe(config_.period_s, config_.rt.priority);
  const TrackingFigures f = track_sawtooth(config_, kPeriods);
  const TimerFigures machine = probe.stop();
  const std::vector<WireFrame> wire = finish();
  ASSERT_TRUE(f.error.empty()) << f.error;
  ASSERT_EQ(f.results.size(), 1U);
  print_results("CAN (vcan0, emulated drives)", f);
  EXPECT_TRUE(f.results[0].succeeded) << f.results[0].outcome;
  for (const auto& j : f.results[0].joints) {
    EXPECT_LT(j.rmse, kCanRmseBound) << j.joint;
    EXPECT_GT(j.samples, 1000U) << j.joint;  // 6 s of reference at 4 ms: 1500
  }

  // The wire, from candump's log: COB-IDs, SYNC period, the controlword sequence, and the
  // per-cycle figures (SYNC → TPDO, TPDO → next RPDO, frames per cycle, bus load).
  ASSERT_GT(wire.size(), 1000U);
  std::array<bool, 0x800> seen{};
  std::vector<std::uint16_t> controlwords;
  std::vector<double> syncs;
  for (const WireFrame& f2 : wire) {
    seen[f2.id & 0x7FF] = true;
    if (f2.id == 0x200U + kNode10 && f2.data.size() == 4) {
      const std::uint16_t c = f2.u16(0);
      if (controlwords.empty() || controlwords.back() != c) controlwords.push_back(c);
    }
    if (f2.id == 0x080) syncs.push_back(f2.t);
  }
  for (const std::uint32_t id : {0x000U, 0x080U, 0x18AU, 0x18BU, 0x20AU, 0x20BU, 0x28AU, 0x28BU,
                                 0x58AU, 0x58BU, 0x60AU, 0x60BU, 0x70AU, 0x70BU, 0x77FU}) {
    EXPECT_TRUE(seen[id]) << "no frame with COB-ID 0x" << std::hex << id;
  }
  // Enable sequence, tracking, then the controlled stop (hold, disable voltage).
  ASSERT_GE(controlwords.size(), 4U);
  EXPECT_EQ(std::vector<std::uint16_t>(controlwords.begin(), controlwords.begin() + 4),
            (std::vector<std::uint16_t>{0x00, 0x06, 0x07, 0x0F}));
  EXPECT_EQ(controlwords.back(), 0x00);
  ASSERT_GT(syncs.size(), 1000U);
  std::vector<double> gaps;
  for (std::size_t k = 1; k < syncs.size(); ++k) gaps.push_back((syncs[k] - syncs[k - 1]) * 1e3);
  const double mean = (syncs.back() - syncs.front()) * 1e3 / static_cast<double>(gaps.size());
  // The SYNC period in wall time, judged against what this run's machine did to a bare sleeper.
  const PeriodVerdict sync_period = judge_period("SYNC period", mean, machine);
  std::printf("HIL timing: %s\n", sync_period.text.c_str());
  EXPECT_TRUE(sync_period.judgeable) << sync_period.text;
  EXPECT_TRUE(!sync_period.judgeable || sync_period.ok) << sync_period.text;

  // Per cycle: SYNC → both TPDO1 (drive response), last TPDO → next RPDO (master's cycle).
  std::vector<double> sync_to_tpdo, tpdo_to_rpdo;
  std::vector<int> frames_per_cycle;
  std::uint64_t bits = 0;
  for (std::size_t k = 0; k + 1 < syncs.size(); ++k) {
    double last_tpdo = -1.0;
    int tpdos = 0;
    int frames = 0;
    double rpdo = -1.0;
    for (const WireFrame& w : wire) {
      if (w.t < syncs[k] || w.t >= syncs[k + 1]) continue;
      ++frames;
      bits += canopen::classic_frame_bits(w.data.size(), true);
      if (w.id == 0x180U + kNode10 || w.id == 0x180U + kNode11) {
        ++tpdos;
        last_tpdo = w.t;
      }
      if (w.id == 0x200U + kNode10 && last_tpdo >= 0 && rpdo < 0) rpdo = w.t;
    }
    frames_per_cycle.push_back(frames);
    if (tpdos == 2) sync_to_tpdo.push_back((last_tpdo - syncs[k]) * 1e6);
    if (tpdos == 2 && rpdo >= 0) tpdo_to_rpdo.push_back((rpdo - last_tpdo) * 1e6);
  }
  const auto pct = [](std::vector<double> v, double p) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    return v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())))];
  };
  double fpc = 0;
  for (int n : frames_per_cycle) fpc += n;
  fpc /= static_cast<double>(frames_per_cycle.size());
  const double span = syncs.back() - syncs.front();
  std::printf(
      "HIL wire: %zu frames, %zu SYNCs, SYNC period mean %.3f ms, p99 %.3f ms, max %.3f ms\n",
      wire.size(), syncs.size(), mean, pct(gaps, 0.99), pct(gaps, 1.0));
  std::printf(
      "HIL wire: SYNC -> both TPDO1 median %.0f us, p99 %.0f us, max %.0f us (%zu cycles)\n",
      pct(sync_to_tpdo, 0.5), pct(sync_to_tpdo, 0.99), pct(sync_to_tpdo, 1.0), sync_to_tpdo.size());
  std::printf("HIL wire: TPDO1 -> next RPDO median %.0f us, p99 %.0f us, max %.0f us\n",
              pct(tpdo_to_rpdo, 0.5), pct(tpdo_to_rpdo, 0.99), pct(tpdo_to_rpdo, 1.0));
  std::printf(
      "HIL wire: %.2f frames per cycle; measured load (worst-case stuffing) %.1f %% of "
      "%u bit/s\n",
      fpc, static_cast<double>(bits) / span / config_.canopen.bit_rate * 100.0,
      config_.canopen.bit_rate);
  EXPECT_GT(sync_to_tpdo.size(), syncs.size() / 2);

  // The computed budget, classic CAN, for 2 and 11 joints at this period and at 1 kHz.
  for (const double period : {config_.period_s, 0.001}) {
    for (const std::size_t joints : {std::size_t{2}, std::size_t{11}}) {
      canopen::CanopenBusConfig b = config_.canopen;
      b.period_s = period;
      b.drives.resize(joints, b.drives.back());
      const canopen::BusBudget budget = canopen::bus_budget(b);
      std::printf(
          "HIL budget: classic CAN %u bit/s, %zu joints, %.1f ms: %zu frames/cycle, %u "
          "bits/cycle, load %.1f %% (best case %.1f %%), limit %.0f %%\n",
          b.bit_rate, joints, period * 1e3, budget.frames_per_cycle, budget.bits_per_cycle,
          budget.load * 100.0, budget.load_best_case * 100.0, b.max_bus_load * 100.0);
      std::printf(
          "HIL budget: CAN FD (same frames, BRS) %u bit/s nominal, %zu joints, %.1f ms: "
          "load %.1f %% at 2 Mbit/s data, %.1f %% at 5 Mbit/s data\n",
          b.bit_rate, joints, period * 1e3, fd_load(b, 2e6) * 100.0, fd_load(b, 5e6) * 100.0);
    }
  }
}

// ------------------------------------------------------------------------------- (b) .. (f)

// Each fault case runs the shipped trocard (canopen backend, DDS on, reliable telemetry), enabled
// over DDS once the guest's timing has settled; the budgets are in cycles: SYNCs on the wire
// (candump) and the daemon's own tick numbers (its reliable telemetry, every tick).

/// The checks every fault case shares: it ran, trocard latched `code` (on `joint`, "" for none),
/// the master reacted on the wire within `reaction_budget` SYNCs of the injection and commanded
/// every drive off within 2 more, every drive reported off within `off_budget` ticks of the
/// injection, no telemetry tick of the watch was lost, and trocard exited 0 on SIGTERM.
void expect_fault(const Injection& c, safety::FaultCode code, const char* joint,
                  int reaction_budget, std::uint64_t off_budget, std::uint64_t lost,
                  int exit_code) {
  ASSERT_TRUE(c.error.empty()) << c.error;
  ASSERT_TRUE(c.faulted()) << "no FAULT status from trocard";
  EXPECT_EQ(c.fault->code, code_of(code)) << c.fault_text();
  EXPECT_EQ(c.fault->joint, joint) << c.fault_text();
  EXPECT_GE(c.fault_tick, c.injected_tick);
  EXPECT_GE(c.reaction_syncs, 0) << "the master never commanded a drive off";
  EXPECT_LE(c.reaction_syncs, reaction_budget);
  EXPECT_GE(c.off_syncs, c.reaction_syncs);
  EXPECT_LE(c.off_syncs, c.reaction_syncs + 2);
  ASSERT_GT(c.drives_off_tick, 0U) << "the drives never reported off";
  EXPECT_LE(c.drives_off_tick - c.injected_tick, off_budget);
  EXPECT_EQ(lost, 0U) << "ticks missing in trocard's reliable telemetry";
  EXPECT_EQ(exit_code, 0) << TrocardSession::log();
}

/// A tolerated injection: no fault and no drive commanded off over the whole watch.
void expect_tolerated(const Injection& c) {
  ASSERT_TRUE(c.error.empty()) << c.error;
  EXPECT_FALSE(c.faulted()) << c.fault_text();
  EXPECT_EQ(c.reaction_syncs, -1) << "the master commanded a drive off";
  EXPECT_EQ(c.drives_off_tick, 0U);
}

TEST_F(HilDaemonTest, DriveHeartbeatLostFaultsTrocardWithTheHeartbeatCode) {
  TrocardSession d(config_);
  Injection c = d.inject(
      "drive heartbeat lost", [] { control("heartbeat 10 off"); }, 150);
  const int exit_code = d.stop();
  const std::vector<WireFrame> wire = finish();
  measure_on_wire(c, wire);
  print_injection(c);
  // heartbeat_timeout_ms after the last heartbeat, which came up to drive_heartbeat_ms before the
  // injection; + 10 cycles of scheduling slack.
  const auto cycles = [&](double ms) { return static_cast<int>(ms / period_ms(config_)); };
  const int budget = cycles(config_.canopen.heartbeat_timeout_ms) + 10;
  ASSERT_NO_FATAL_FAILURE(expect_fault(c, safety::FaultCode::kDriveFault, "joint_10", budget,
                                       static_cast<std::uint64_t>(budget) + 2U, d.telemetry_lost(),
                                       exit_code));
  EXPECT_NE(c.fault_text().find("error code 0x8130"), std::string::npos) << c.fault_text();
  EXPECT_GE(c.reaction_syncs,
            cycles(config_.canopen.heartbeat_timeout_ms - config_.canopen.drive_heartbeat_ms) - 2);
  // On the wire: the drive itself (still on the bus) is off within 5 SYNCs of the master's
  // first disable / quick-stop controlword.
  double last_hb = 0.0;
  double fault_wall = 0.0;
  for (const WireFrame& w : wire) {
    if (w.id == 0x700U + kNode10 && w.t < c.inject_wall + 0.05) last_hb = w.t;
    if (w.id == 0x200U + kNode10 && w.t > c.inject_wall && w.data.size() >= 2 &&
        (w.u16(0) == 0x00 || w.u16(0) == 0x02) && fault_wall == 0.0) {
      fault_wall = w.t;
    }
  }
  ASSERT_GT(fault_wall, 0.0) << "no disable/quick-stop controlword to node 10 after the fault";
  const int syncs = syncs_until_drive_off(wire, fault_wall, kNode10);
  std::printf(
      "HIL drive heartbeat lost: last heartbeat -> first disable controlword %.1f ms; "
      "drive's statusword off after %d SYNCs\n",
      (fault_wall - last_hb) * 1e3, syncs);
  EXPECT_GE(syncs, 0);
  EXPECT_LE(syncs, 5);
}

TEST_F(HilDaemonTest, EmcyDriveFaultFaultsTrocardWithTheDrivesCode) {
  TrocardSession d(config_);
  Injection c = d.inject("EMCY 0x2310 on node 11", [] { control("fault 11 0x2310"); });
  const int exit_code = d.stop();
  const std::vector<WireFrame> wire = finish();
  measure_on_wire(c, wire);
  print_injection(c);
  ASSERT_NO_FATAL_FAILURE(expect_fault(c, safety::FaultCode::kDriveFault, "joint_11", 5, 6,
                                       d.telemetry_lost(), exit_code));
  EXPECT_NE(c.fault_text().find("error code 0x2310"), std::string::npos) << c.fault_text();
  double emcy = 0.0;
  for (const WireFrame& w : wire) {
    if (w.id == 0x080U + kNode11 && w.data.size() == 8 && w.u16(0) == 0x2310) {
      emcy = w.t;
      break;
    }
  }
  ASSERT_GT(emcy, 0.0) << "no EMCY 0x2310 from node 11 on the wire";
  const int n11 = syncs_until_drive_off(wire, emcy, kNode11);
  const int n10 = syncs_until_drive_off(wire, emcy, kNode10);
  std::printf(
      "HIL EMCY: node 11 in Fault after %d SYNCs, node 10 disabled by the master after %d "
      "SYNCs\n",
      n11, n10);
  EXPECT_GE(n11, 0);
  EXPECT_LE(n11, 1);
  EXPECT_GE(n10, 0);
  EXPECT_LE(n10, 6);
}

TEST_F(HilDaemonTest, BusOffErrorFrameFaultsTrocardWithTheBusOffCode) {
  // vcan has no controller, so nothing goes bus-off by itself: the emulator puts the error frame
  // a controller would report (CAN_ERR_BUSOFF) on vcan0, which delivers it to every socket whose
  // CAN_RAW_ERR_FILTER asks for it, as a real interface does.
  TrocardSession d(config_);
  Injection c = d.inject("bus-off error frame", [] { control("error-frame busoff"); });
  const int exit_code = d.stop();
  measure_on_wire(c, finish());
  print_injection(c);
  char code[16];
  std::snprintf(code, sizeof code, "0x%04X", static_cast<unsigned>(canopen::kEmcyBusOff));
  ASSERT_TRUE(c.error.empty()) << c.error;
  ASSERT_TRUE(c.faulted());
  EXPECT_NE(c.fault_text().find(std::string("error code ") + code), std::string::npos)
      << c.fault_text();
  ASSERT_NO_FATAL_FAILURE(expect_fault(c, safety::FaultCode::kDriveFault, c.fault->joint.c_str(), 5,
                                       6, d.telemetry_lost(), exit_code));
}

TEST_F(HilDaemonTest, EncoderJumpBeyondTheHardLimitFaultsTrocardWithTheHardLimitCode) {
  // The drive's reported position jumps by 2 rad (a slipped encoder, a corrupted PDO that still
  // decodes): beyond joint_10's hard limit of 1.5 rad, whatever the arm's pose near 0.
  TrocardSession d(config_);
  Injection c = d.inject("encoder jump +2 rad on node 10", [] { control("jump 10 2.0"); });
  const int exit_code = d.stop();
  measure_on_wire(c, finish());
  print_injection(c);
  // The next TPDO carries it: the FIFO write, the emulator's loop and the SYNC in flight (5);
  // every drive off within 3 cycles of the fault.
  ASSERT_NO_FATAL_FAILURE(expect_fault(c, safety::FaultCode::kHardLimit, "joint_10", 5, 8,
                                       d.telemetry_lost(), exit_code));
}

TEST_F(HilDaemonTest, OneDroppedTpdoIsToleratedButConsecutiveDropsFaultTrocard) {
  TrocardSession d(config_);
  Injection once = d.inject(
      "1 SYNC of TPDOs dropped", [] { control("drop-tpdos 10 1"); }, 200);
  const std::uint32_t max_age = config_.safety.max_feedback_age_cycles;
  Injection many = d.inject(
      "20 SYNCs of TPDOs dropped", [] { control("drop-tpdos 10 20"); }, 100);
  const int exit_code = d.stop();
  const std::vector<WireFrame> wire = finish();
  measure_on_wire(once, wire);
  measure_on_wire(many, wire);
  print_injection(once);
  print_injection(many);
  ASSERT_NO_FATAL_FAILURE(expect_tolerated(once));
  // Age max_age + 1 is the first that trips; + 3 cycles for the injection's latency (the FIFO
  // write, the emulator's next loop, the SYNC in flight). Torque is off at the fault; the drive's
  // own state cannot be confirmed while its TPDOs are missing, so the bus reports it faulted
  // (0x8250) once the age passes stale_fault_cycles: every drive reports off stale_fault_cycles -
  // max_age cycles after the fault, + 2 of slack.
  const std::uint32_t bus_stale = config_.canopen.stale_fault_cycles;
  ASSERT_GT(bus_stale, max_age);
  const int budget = static_cast<int>(max_age) + 1 + 3;
  ASSERT_NO_FATAL_FAILURE(
      expect_fault(many, safety::FaultCode::kStaleFeedback, "joint_10", budget,
                   static_cast<std::uint64_t>(budget) + bus_stale - max_age + 2U,
                   d.telemetry_lost(), exit_code));
}

TEST_F(HilDaemonTest, TpdosDelayedWithinTheFeedbackAgeAreToleratedButLongerDelaysFaultTrocard) {
  // Node 10 answers each SYNC 6 ms (1.5 periods) late: its feedback is read one cycle later
  // than usual, an age of 1-2 cycles, within max_feedback_age_cycles: tolerated.
  TrocardSession d(config_);
  Injection late = d.inject(
      "TPDOs 6 ms late", [] { control("delay-tpdos 10 6"); }, 200);
  control("delay-tpdos 10 0");
  // 40 ms late (10 periods): the first delayed TPDO comes 10 cycles after the injection, so the
  // age passes max_feedback_age_cycles first: stale feedback. Torque is off at the fault; the
  // drive's disabled statusword comes back 40 ms late, with the rest of its TPDOs: 10 periods + 2
  // of slack.
  const std::uint32_t max_age = config_.safety.max_feedback_age_cycles;
  Injection later = d.inject(
      "TPDOs 40 ms late", [] { control("delay-tpdos 10 40"); }, 100);
  const int exit_code = d.stop();
  const std::vector<WireFrame> wire = finish();
  measure_on_wire(late, wire);
  measure_on_wire(later, wire);
  print_injection(late);
  print_injection(later);
  ASSERT_NO_FATAL_FAILURE(expect_tolerated(late));
  const auto delay_cycles = static_cast<std::uint64_t>(std::ceil(40.0 / period_ms(config_)));
  const int budget = static_cast<int>(max_age) + 1 + 3;
  ASSERT_NO_FATAL_FAILURE(expect_fault(later, safety::FaultCode::kStaleFeedback, "joint_10", budget,
                                       static_cast<std::uint64_t>(budget) + delay_cycles + 2U,
                                       d.telemetry_lost(), exit_code));
}

TEST_F(HilDaemonTest, TrocardBinaryBootsTheDrivesAndTracksWhatTrocarctlSendsOverDds) {
  // The shipped executables end to end: build/bin/trocard on the canopen backend (the HIL config
  // with DDS on, the built-in loopback-only Cyclone config on the guest's lo), driven by
  // build/bin/trocarctl over DDS, the drives emulated on vcan0.
  const char* trocard = std::getenv("TROCAR_TROCARD");
  const char* trocarctl = std::getenv("TROCAR_TROCARCTL");
  const std::string config = write_dds_config();
  ASSERT_FALSE(config.empty()) << "the HIL config no longer says dds: enabled: false";
  const char* daemon_log = "/tmp/trocar-hil-trocard-e2e.log";
  pid_t daemon =
      spawn({trocard != nullptr ? trocard : "trocard", "--config", config}, daemon_log, daemon_log);
  ASSERT_GT(daemon, 0) << "cannot start trocard";
  const std::string ctl = trocarctl != nullptr ? trocarctl : "trocarctl";
  const auto run_ctl = [&](std::vector<std::string> args, const char* log) {
    std::vector<std::string> cmd = {ctl, "--arm", "hil0", "--domain", "7", "--timeout", "20"};
    cmd.insert(cmd.end(), args.begin(), args.end());
    return run_to_end(cmd, log, 60.0);
  };
  // Act only once the guest's timing has settled: consecutive SYNC periods on the wire.
  const WireSettle settled = wait_settled_on_wire(config_.period_s);
  std::printf("HIL trocard: %s\n", settled.text.c_str());
  ASSERT_TRUE(settled.settled) << settled.text << read_file(daemon_log);
  // Enable; refused (exit 4) while the drives' first feedback is not steady yet: retry.
  int enable = -1;
  for (int i = 0; i < 20 && enable != 0; ++i) {
    enable = run_ctl({"enable"}, "/tmp/trocar-hil-enable.log");
    if (enable != 0) std::this_thread::sleep_for(std::chrono::milliseconds(300));
  }
  ASSERT_EQ(enable, 0) << read_file("/tmp/trocar-hil-enable.log") << read_file(daemon_log);
  const int send = run_ctl({"send", "--reference", "sawtooth", "--smoothed", "--duration", "4",
                            "--joints", "joint_10,joint_11", "--wait"},
                           "/tmp/trocar-hil-send.log");
  const std::string send_out = read_file("/tmp/trocar-hil-send.log");
  EXPECT_EQ(send, 0) << send_out << read_file(daemon_log);
  EXPECT_NE(send_out.find("succeeded"), std::string::npos) << send_out;
  const int status = run_ctl({"status"}, "/tmp/trocar-hil-status.log");
  const std::string status_out = read_file("/tmp/trocar-hil-status.log");
  EXPECT_EQ(status, 0) << status_out;
  EXPECT_NE(status_out.find("enabled"), std::string::npos) << status_out;
  ASSERT_EQ(::kill(daemon, SIGTERM), 0);
  int wstatus = 0;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (::waitpid(daemon, &wstatus, WNOHANG) != daemon) {
    ASSERT_LT(std::chrono::steady_clock::now(), until) << "trocard ignored SIGTERM";
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_TRUE(WIFEXITED(wstatus) && WEXITSTATUS(wstatus) == 0) << read_file(daemon_log);
  std::printf(
      "HIL trocard: enable -> %d, send (4 s sawtooth) -> %d, status -> %d, SIGTERM -> exit "
      "%d\n%s",
      enable, send, status, WIFEXITED(wstatus) ? WEXITSTATUS(wstatus) : -1, send_out.c_str());
  const std::vector<WireFrame> wire = finish();
  // On the wire: the boot (NMT start to both nodes), the enable sequence and the controlled stop.
  bool nmt_start = false;
  std::vector<std::uint16_t> controlwords;
  for (const WireFrame& w : wire) {
    if (w.id == 0x000 && w.data.size() == 2 && w.data[0] == 0x01) nmt_start = true;
    if (w.id == 0x200U + kNode10 && w.data.size() == 4) {
      const std::uint16_t c = w.u16(0);
      if (controlwords.empty() || controlwords.back() != c) controlwords.push_back(c);
    }
  }
  EXPECT_TRUE(nmt_start);
  ASSERT_GE(controlwords.size(), 4U);
  EXPECT_EQ(std::vector<std::uint16_t>(controlwords.begin(), controlwords.begin() + 4),
            (std::vector<std::uint16_t>{0x00, 0x06, 0x07, 0x0F}));
  EXPECT_EQ(controlwords.back(), 0x00);
}

TEST_F(HilDaemonTest, SigkilledDaemonLeavesTheDrivesToQuickStopOnMasterHeartbeatLoss) {
  // The daemon in its own process, tracking the sawtooth; killed with SIGKILL while tracking.
  std::fflush(stdout);
  const pid_t daemon = ::fork();
  ASSERT_GE(daemon, 0);
  if (daemon == 0) {
    scenario::PaperRunSpec spec;
    spec.reference.shape = reference::Shape::kSawtooth;
    spec.reference.variant = reference::Variant::kSmoothed;
    spec.periods = 6;  // 12 s, 3001 points at 4 ms (trajectory.max_points 4096); killed after ~1 s
    scenario::PaperRunClient client({spec}, 60.0);
    DelayedStart delayed(client, 50, config_.period_s);
    runtime::Service svc(config_);
    svc.add_client(&delayed);
    runtime::ServiceOptions opt;
    svc.run(opt);
    // Never reached before the kill unless the run ended early: say why.
    std::fprintf(stderr, "HIL SIGKILL: the daemon's run ended before the kill: %s\n",
                 client.error().c_str());
    ::_exit(3);
  }
  // Wait (on the wire) until both drives are operation enabled and tracking for a second.
  socketcan::Channel wire("vcan0");
  int enabled = 0;
  const double until = wall_now() + 15.0;
  bool seen10 = false, seen11 = false;
  while (wall_now() < until && enabled < 250) {
    Frame f;
    if (!wire.wait_readable(std::chrono::milliseconds(100))) continue;
    while (wire.receive(f) == socketcan::IoStatus::kOk) {
      if ((f.id == 0x180U + kNode10 || f.id == 0x180U + kNode11) && f.length == 8) {
        const auto sw = static_cast<std::uint16_t>(f.data[0] | (f.data[1] << 8));
        const bool on = canopen::decode_statusword(sw) == State::kOperationEnabled;
        (f.id == 0x180U + kNode10 ? seen10 : seen11) = on;
        if (seen10 && seen11 && f.id == 0x180U + kNode11) ++enabled;
      }
    }
  }
  ASSERT_GE(enabled, 250) << "drives never tracked under the daemon";
  ASSERT_EQ(::kill(daemon, SIGKILL), 0);
  const double killed = wall_now();
  ::waitpid(daemon, nullptr, 0);
  // The drives, by SDO (no SYNC any more): quick stop, then switch on disabled.
  canopen::SocketcanTransport probe("vcan0", {});
  canopen::SdoClient sdo(probe, std::chrono::milliseconds(200));
  State s10 = State::kInvalid, s11 = State::kInvalid;
  double disabled = 0.0;
  for (int i = 0; i < 300; ++i) {
    s10 = canopen::decode_statusword(
        static_cast<std::uint16_t>(sdo.upload(kNode10, canopen::od::kStatusword, 0)));
    s11 = canopen::decode_statusword(
        static_cast<std::uint16_t>(sdo.upload(kNode11, canopen::od::kStatusword, 0)));
    if (s10 == State::kSwitchOnDisabled && s11 == State::kSwitchOnDisabled) {
      disabled = wall_now();
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_EQ(s10, State::kSwitchOnDisabled) << canopen::to_string(s10);
  EXPECT_EQ(s11, State::kSwitchOnDisabled) << canopen::to_string(s11);
  const std::vector<WireFrame> log = finish();
  const std::string summary = read_file(kEmulatorOut);
  EXPECT_NE(summary.find("node 10: state='switch on disabled'"), std::string::npos) << summary;
  EXPECT_NE(summary.find("node 11: state='switch on disabled'"), std::string::npos) << summary;
  EXPECT_NE(summary.find("quick_stops=1 master_heartbeat_losses=1"), std::string::npos) << summary;
  double last_master = 0.0, emcy = 0.0;
  for (const WireFrame& w : log) {
    if (w.id == 0x77F && w.t <= killed) last_master = w.t;
    if (w.id == 0x080U + kNode10 && w.data.size() == 8 && w.u16(0) == canopen::kEmcyHeartbeat &&
        emcy == 0.0 && w.t > killed - 1.0) {
      emcy = w.t;
    }
  }
  ASSERT_GT(last_master, 0.0);
  ASSERT_GT(emcy, 0.0) << "no heartbeat EMCY (0x8130) from node 10";
  const double reaction_ms = (emcy - last_master) * 1e3;
  const double budget_ms =
      config_.canopen.drive_consumer_timeout_ms + config_.canopen.master_heartbeat_ms + 20.0;
  std::printf(
      "HIL SIGKILL: last master heartbeat -> drive EMCY 0x8130 (quick stop) %.1f ms = %.0f "
      "cycles (budget %.0f ms); switch on disabled %.0f ms after the kill\n%s",
      reaction_ms, reaction_ms / period_ms(config_), budget_ms,
      disabled > 0 ? (disabled - killed) * 1e3 : -1.0, summary.c_str());
  EXPECT_GE(reaction_ms, config_.canopen.drive_consumer_timeout_ms - 1.0);
  EXPECT_LE(reaction_ms, budget_ms);
}

}  // namespace
}  // namespace trocar::hil
