// Hardware-in-the-loop with the REAL daemon: runtime::Service (the control loop, RT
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
#include <iterator>
#include <memory>
#include <optional>
#include <span>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "timer_probe.hpp"
#include "trocar/app/backends.hpp"
#include "trocar/app/daemon_config.hpp"
#include "trocar/base/clock.hpp"
#include "trocar/canopen/bus_load.hpp"
#include "trocar/canopen/canopen_bus.hpp"
#include "trocar/canopen/sdo_client.hpp"
#include "trocar/plant/plant.hpp"
#include "trocar/runtime/service.hpp"
#include "trocar/scenario/paper_run.hpp"
#include "trocar/testing/stall_hold_client.hpp"

extern char** environ;

namespace trocar::hil {
namespace {

using canopen::Frame;
using canopen::State;

constexpr const char* kControl = "/tmp/trocar-hil-control";
constexpr const char* kControlAck = "/tmp/trocar-hil-control-ack";
constexpr const char* kEmulatorOut = "/tmp/trocar-hil-emulator.out";
constexpr const char* kEmulatorErr = "/tmp/trocar-hil-emulator.err";
constexpr const char* kCandumpLog = "/tmp/trocar-hil-candump.log";
constexpr std::uint8_t kNode10 = 10;
constexpr std::uint8_t kNode11 = 11;
// RK4 step bound of the emulator's plant [s]. Under TCG a plant step costs ~100x what it does
// natively; at the sim backend's 1e-4 s (40 steps per 4 ms SYNC) stepping alone took 5 ms per
// SYNC on a loaded host. 2.5e-4 s (16 substeps per 4 ms) stays inside RK4's stability bound for
// the stiffest term (joint 11's smoothed Coulomb seal friction, h < 2.8e-4 s): over 20 s of PD
// tracking, holding and rest its links stay within 7.2e-6 rad of 20 substeps, while 14 substeps
// (2.86e-4 s) already chatter at rest; the sim-backend reference uses the same.
constexpr double kMaxSubstep = 2.5e-4;
constexpr const char* kMaxSubstepArg = "2.5e-4";
// The emulated drives' link-side encoder (0x60E4 sub 1): a 20-bit absolute encoder on the link,
// 2^20 counts per link turn. Served on every node; only the link-encoder case maps it.
constexpr double kLinkCounts = 1048576.0 / 6.283185307179586;
constexpr const char* kLinkCountsArg = "166886.0537";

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

app::DaemonConfig hil_config() { return app::load_daemon_config(config_path()); }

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

/// The drive's own reaction on the wire: TPDO1s of `node` after `t0` up to and including the
/// first whose statusword shows the power stage off (1: its very next one), or -1 if none did.
/// Counted in the node's own frames, not in SYNCs: a drive emulator that a loaded guest runs a
/// SYNC late still answers every SYNC in order, and what is judged is what it answered.
int tpdos_until_drive_off(const std::vector<WireFrame>& wire, double t0, std::uint8_t node) {
  int tpdos = 0;
  for (const WireFrame& f : wire) {
    if (f.t <= t0 || f.id != 0x180U + node || f.data.size() < 2) continue;
    ++tpdos;
    if (power_stage_off(canopen::decode_statusword(f.u16(0)))) return tpdos;
  }
  return -1;
}

/// The first RPDO1 to `node` after `t0` whose controlword turns its power stage off (disable
/// voltage or quick stop): its wire time, or 0 if none.
double first_disable_rpdo(const std::vector<WireFrame>& wire, double t0, std::uint8_t node) {
  for (const WireFrame& f : wire) {
    if (f.t > t0 && f.id == 0x200U + node && f.data.size() >= 2 &&
        (f.u16(0) == 0x00 || f.u16(0) == 0x02)) {
      return f.t;
    }
  }
  return 0.0;
}

/// On the wire, after `t0`: SYNCs from the first heartbeat of `node` saying `state` to the first
/// RPDO to `other` whose controlword turns its power stage off (disable voltage or quick stop):
/// the master's reaction to the node's NMT state, in cycles. -1 if either is missing.
int syncs_from_heartbeat_state_to_disable(const std::vector<WireFrame>& wire, double t0,
                                          std::uint8_t node, std::uint8_t state,
                                          std::uint8_t other) {
  double seen = -1.0;
  int syncs = 0;
  for (const WireFrame& f : wire) {
    if (f.t < t0) continue;
    if (seen < 0.0) {
      if (f.id == 0x700U + node && f.data.size() == 1 && (f.data[0] & 0x7F) == state) seen = f.t;
      continue;
    }
    if (f.id == 0x080) ++syncs;
    if (f.id == 0x200U + other && f.data.size() >= 2 && (f.u16(0) == 0x00 || f.u16(0) == 0x02)) {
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

/// Sends one command to the drive emulator's control FIFO and waits (at most 5 s) until the
/// emulator has taken it. @return the emulator's CLOCK_MONOTONIC instant of taking it (just before
/// it applies it: nothing it causes can reach the master earlier), -1 if it never acknowledged
/// (printed). A loaded guest delivers a FIFO write periods late; a reaction budget in cycles is
/// judged from this instant, so it measures the master, not the host's scheduling.
std::int64_t control(const std::string& line) {
  const auto acks = [] {
    const std::string text = read_file(kControlAck);
    return static_cast<std::size_t>(std::count(text.begin(), text.end(), '\n'));
  };
  const std::size_t before = acks();
  {
    std::ofstream out(kControl);
    out << line << "\n";
  }
  const std::int64_t until = base::monotonic_ns() + 5'000'000'000;
  while (base::monotonic_ns() < until) {
    if (acks() > before) {
      std::istringstream in(read_file(kControlAck));
      std::string ack;
      for (std::size_t k = 0; k <= before; ++k) std::getline(in, ack);
      return std::stoll(ack);  // "<ns> <command>[: error]", written by trocar-sim-drive
    }
    ::usleep(200);
  }
  std::printf("HIL control '%s': the emulator did not acknowledge it within 5 s\n", line.c_str());
  return -1;
}

/// A fault injection: performs it and returns the CLOCK_MONOTONIC instant it took effect, 0 when
/// only its start is known (the watch then starts at the tick it was started in), -1 when it
/// failed.
using Injection = std::function<std::int64_t()>;

/// Enables the arm, holds (optionally tracking a sawtooth), injects once at `inject_after` cycles
/// of all drives enabled, then watches the loop's telemetry for the fault and the safe state.
/// `injected_tick` is the first tick that woke after the injection took effect (the emulator's
/// acknowledgement), `written_tick` the tick it was started in.
class FaultClient : public runtime::ServiceClient {
 public:
  FaultClient(Injection inject, std::uint64_t inject_after, std::uint64_t watch)
      : inject_(std::move(inject)), inject_after_(inject_after), watch_(watch) {}

  void on_start(runtime::ControlLoop& /*loop*/) override {
    deadline_ = base::monotonic_ns() + 20'000'000'000;
  }
  bool poll(runtime::ControlLoop& loop) override {
    if (base::monotonic_ns() > deadline_) {
      error = "timed out in state " + std::string(safety::to_string(loop.status().state)) +
              " (steady " + std::to_string(steady_ticks_) + ", enabled " +
              std::to_string(enabled_ticks_) + " ticks, injected " + std::to_string(injected_tick) +
              ")";
      return false;
    }
    // Enable once the feedback has been steady and the guest's timing calm (kCalmTicks wake-ups
    // in a row within kCalmLatencyNs) for a while, so that a start-up stall of the guest happens
    // while torque is off; again every 100 ms until the arm is enabled (an enable refused for
    // stale feedback). A fault before the injection is the guest's, not the case's: it is
    // reported, reset and the arm enabled again, at most kMaxRetries times.
    const auto now = base::monotonic_ns();
    if (written_tick == 0 && loop.status().state == safety::State::kFault &&
        now - last_enable_ > 100'000'000) {
      if (retries >= kMaxRetries) {
        error = "faulted before the injection " + std::to_string(retries + 1) +
                " times, last: " + loop.describe(loop.status().fault);
        return false;
      }
      ++retries;
      std::printf("HIL fault before the injection (retry %d; worst wake-up latency %.1f ms): %s\n",
                  retries, worst_latency_ns_ * 1e-6, loop.describe(loop.status().fault).c_str());
      loop.send_command(safety::Command::kReset);
      last_enable_ = now;
      calm_ticks_ = 0;
    }
    // Disabled with a drive fault latched by the master with torque off (stale TPDOs in a
    // stall): reset it every 500 ms; the deadline bounds a fault that never clears.
    if (written_tick == 0 && loop.status().state == safety::State::kDisabled && drive_fault_ &&
        now - last_reset_ > 500'000'000) {
      std::printf("HIL drive fault with torque off before the injection: reset\n");
      loop.send_command(safety::Command::kReset);
      last_reset_ = now;
    }
    // Calm, or steady for 3 s (a host that never calms down: enable anyway, the stall is
    // reported with the figures).
    if (written_tick == 0 && steady_ticks_ >= 50 &&
        (calm_ticks_ >= kCalmTicks || steady_ticks_ >= 750) &&
        loop.status().state == safety::State::kDisabled && now - last_enable_ > 100'000'000) {
      loop.send_command(safety::Command::kEnable);
      last_enable_ = now;
    }
    if (written_tick == 0 && enabled_ticks_ >= inject_after_) {
      std::printf(
          "HIL guest timing before the injection: %llu calm ticks, worst wake-up latency "
          "%.1f ms, %d retries\n",
          static_cast<unsigned long long>(calm_ticks_), worst_latency_ns_ * 1e-6, retries);
      inject_wall = wall_now();
      written_tick = loop.ticks();
      applied_ns_ = inject_();
      if (applied_ns_ < 0) {
        error = "the injection did not take effect";
        return false;
      }
      if (applied_ns_ == 0) injected_tick = written_tick;
    }
    if (written_tick != 0) {
      const runtime::StatusSnapshot& s = loop.status();
      if (s.state == safety::State::kFault && fault.code == safety::FaultCode::kNone) {
        fault = s.fault;
        fault_text = loop.describe(s.fault);
      }
      if (injected_tick != 0 && last_tick_ > injected_tick + watch_) return false;
    }
    return true;
  }
  void on_telemetry(const runtime::TelemetryRecord& r) override {
    last_tick_ = r.tick;
    bool all_enabled = r.joint_count > 0;
    bool all_off = r.joint_count > 0;
    for (std::uint32_t j = 0; j < r.joint_count; ++j) {
      const auto s = r.joints[j].drive_state;
      all_enabled = all_enabled && s == hal::DriveState::kEnabled;
      all_off = all_off && (s == hal::DriveState::kDisabled || s == hal::DriveState::kFault) &&
                r.joints[j].torque == 0.0;
    }
    if (written_tick == 0) {
      bool known = r.joint_count > 0;
      for (std::uint32_t j = 0; j < r.joint_count; ++j) {
        known = known && r.joints[j].drive_state != hal::DriveState::kUnknown &&
                r.joints[j].drive_state != hal::DriveState::kFault;
      }
      steady_ticks_ = known ? steady_ticks_ + 1 : 0;
      drive_fault_ = false;
      for (std::uint32_t j = 0; j < r.joint_count; ++j) {
        drive_fault_ = drive_fault_ || r.joints[j].drive_state == hal::DriveState::kFault;
      }
      enabled_ticks_ = all_enabled && r.state == safety::State::kEnabled ? enabled_ticks_ + 1 : 0;
      calm_ticks_ = r.wake_latency_ns < kCalmLatencyNs ? calm_ticks_ + 1 : 0;
      worst_latency_ns_ = std::max(worst_latency_ns_, static_cast<double>(r.wake_latency_ns));
      return;
    }
    if (r.tick < written_tick) return;
    // The first tick that woke after the injection took effect (time_ns is its deadline).
    if (injected_tick == 0 && r.time_ns + r.wake_latency_ns >= applied_ns_) injected_tick = r.tick;
    if (injected_tick == 0) return;
    if (fault_tick == 0 && r.state == safety::State::kFault) fault_tick = r.tick;
    if (fault_tick != 0 && safe_tick == 0 && all_off) safe_tick = r.tick;
  }

  std::string error;
  std::uint64_t written_tick = 0;   ///< the tick the injection was started in
  std::uint64_t injected_tick = 0;  ///< the first tick that woke after it took effect
  double inject_wall = 0.0;
  std::uint64_t fault_tick = 0;
  std::uint64_t safe_tick = 0;
  safety::FaultInfo fault;
  std::string fault_text;
  int retries = 0;  ///< faults before the injection (guest stalls), reset and retried

 private:
  Injection inject_;
  std::uint64_t inject_after_;
  std::uint64_t watch_;
  /// Half the HIL's 4 ms period: a later wake-up is a stall of the guest, not jitter.
  static constexpr std::int64_t kCalmLatencyNs = 2'000'000;
  static constexpr std::uint64_t kCalmTicks = 50;
  static constexpr int kMaxRetries = 3;
  std::uint64_t enabled_ticks_ = 0;
  std::uint64_t steady_ticks_ = 0;
  std::uint64_t calm_ticks_ = 0;
  bool drive_fault_ = false;  ///< a drive reported a fault in the last record (pre-injection)
  std::int64_t last_reset_ = 0;
  double worst_latency_ns_ = 0.0;
  std::int64_t last_enable_ = 0;
  std::uint64_t last_tick_ = 0;
  std::int64_t deadline_ = 0;
  std::int64_t applied_ns_ = 0;  ///< when the injection took effect (CLOCK_MONOTONIC), 0: unknown
};

/// A FaultClient's injection, then recovery without a restart: `remove` (the cause goes away)
/// once the safe state has held for 25 cycles, then `reset` and `enable` every 100 ms until the
/// arm is enabled with every drive enabled, then a hold of 125 cycles (0.5 s) that must stay
/// enabled and within 0.05 rad of where it was enabled.
class RecoveryClient : public runtime::ServiceClient {
 public:
  RecoveryClient(Injection inject, std::function<void()> remove)
      : fault_(std::move(inject), 100, 1'000'000), remove_(std::move(remove)) {}

  void on_start(runtime::ControlLoop& loop) override {
    fault_.on_start(loop);
    deadline_ = base::monotonic_ns() + 30'000'000'000;
  }
  bool poll(runtime::ControlLoop& loop) override {
    if (base::monotonic_ns() > deadline_) {
      error = "timed out in state " + std::string(safety::to_string(loop.status().state)) +
              " (fault at " + std::to_string(fault_.fault_tick) + ", removed at " +
              std::to_string(removed_tick) + ", recovered at " + std::to_string(recovered_tick) +
              "; last fault: " + loop.describe(loop.status().fault) + ")";
      return false;
    }
    if (removed_tick == 0) {
      if (!fault_.poll(loop)) {
        error = fault_.error.empty() ? "the fault client stopped" : fault_.error;
        return false;
      }
      if (fault_.safe_tick != 0 && last_tick_ > fault_.safe_tick + 25) {
        remove_();
        removed_tick = last_tick_;
      }
      return true;
    }
    const runtime::StatusSnapshot& st = loop.status();
    const auto now = base::monotonic_ns();
    if (recovered_tick == 0 && now - last_try_ > 100'000'000) {
      last_try_ = now;
      if (st.state == safety::State::kFault || st.state == safety::State::kDisabled) {
        loop.send_command(safety::Command::kReset);
        ++resets;
      }
      if (st.state == safety::State::kDisabled) {
        loop.send_command(safety::Command::kEnable);
        ++enables;
      }
    }
    if (recovered_tick != 0 && st.state != safety::State::kEnabled) {
      error = "left enabled during the hold after recovery: " + loop.describe(st.fault);
      return false;
    }
    return !(recovered_tick != 0 && last_tick_ > recovered_tick + kHoldTicks);
  }
  void on_telemetry(const runtime::TelemetryRecord& r) override {
    last_tick_ = r.tick;
    fault_.on_telemetry(r);
    if (removed_tick == 0) return;
    bool all_enabled = r.joint_count > 0 && r.state == safety::State::kEnabled;
    for (std::uint32_t j = 0; j < r.joint_count; ++j) {
      all_enabled = all_enabled && r.joints[j].drive_state == hal::DriveState::kEnabled;
    }
    if (recovered_tick == 0 && all_enabled) {
      recovered_tick = r.tick;
      for (std::uint32_t j = 0; j < r.joint_count && j < enabled_at_.size(); ++j) {
        enabled_at_[j] = r.joints[j].position;
      }
    }
    if (recovered_tick != 0) {
      for (std::uint32_t j = 0; j < r.joint_count && j < enabled_at_.size(); ++j) {
        max_drift = std::max(max_drift, std::abs(r.joints[j].position - enabled_at_[j]));
      }
    }
  }

  /// The injection's figures (fault, safe state).
  [[nodiscard]] const FaultClient& fault() const noexcept { return fault_; }
  std::string error;
  std::uint64_t removed_tick = 0;
  std::uint64_t recovered_tick = 0;
  double max_drift = 0.0;  ///< largest |position − position at re-enable| over the hold [rad]
  int resets = 0;
  int enables = 0;

 private:
  static constexpr std::uint64_t kHoldTicks = 125;  ///< 0.5 s at the HIL's 4 ms
  FaultClient fault_;
  std::function<void()> remove_;
  std::array<double, 2> enabled_at_{};
  std::uint64_t last_tick_ = 0;
  std::int64_t last_try_ = 0;
  std::int64_t deadline_ = 0;
};

/// Starts `inner` (the paper-run client, which enables at on_start) only once the loop has read
/// steady, fresh feedback from every drive for `steady` ticks: TCG start-up transients (first
/// SYNCs, page faults) would otherwise have the enable refused as stale.
class DelayedStart : public runtime::ServiceClient {
 public:
  DelayedStart(runtime::ServiceClient& inner, std::uint64_t steady)
      : inner_(inner), steady_(steady) {}
  bool poll(runtime::ControlLoop& loop) override {
    if (!started_) {
      if (wait_until_ == 0) wait_until_ = base::monotonic_ns() + 10'000'000'000;
      // After 10 s start anyway: the inner client then reports why it cannot enable.
      if (ticks_ < steady_ && base::monotonic_ns() < wait_until_) return true;
      started_ = true;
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
        // -r: a 4 MiB socket buffer, so that a guest that deschedules candump for a while does not
        // cost the log frames (a foreign frame was once missing from it); -d: candump says when
        // it lost some anyway (a DROPCOUNT line, counted by finish()).
        spawn({candump != nullptr ? candump : "candump", "-L", "-d", "-r", "4194304", "vcan0"},
              kCandumpLog, nullptr);
    ASSERT_GT(candump_, 0) << "cannot start candump (Debian can-utils)";
    const char* emulator = std::getenv("TROCAR_DRIVE_EMULATOR");
    char counts[32];
    std::snprintf(counts, sizeof counts, "%.9g", config_.canopen.drives[0].counts_per_unit);
    char rated[32];
    std::snprintf(rated, sizeof rated, "%.9g", config_.canopen.drives[0].rated_torque);
    ::unlink(kControl);
    ::unlink(kControlAck);
    // SCHED_FIFO 70, below the daemon's control thread (80): the drives answer each SYNC as
    // independent hardware would, whatever the daemon's non-RT threads and candump are doing.
    emulator_ = spawn({emulator != nullptr ? emulator : "trocar-sim-drive",
                       "--interface",
                       "vcan0",
                       "--plant",
                       "default",
                       "--node",
                       std::to_string(kNode10),
                       "--node",
                       std::to_string(kNode11),
                       "--counts-per-rad",
                       counts,
                       "--rated-torque",
                       rated,
                       "--control",
                       kControl,
                       "--control-ack",
                       kControlAck,
                       "--max-substep",
                       kMaxSubstepArg,
                       "--link-counts-per-rad",
                       kLinkCountsArg,
                       "--priority",
                       "70"},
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
    // candump stops reading at SIGTERM: frames still in its socket buffer (the master's last
    // RPDOs when the guest ran candump late) would be missing from the log. The master is done
    // here; the emulator stops first (so that it does not count the master's silence as a
    // heartbeat loss), then candump gets time to read what is queued.
    stop_process(emulator_);
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    TearDown();
    const std::string log = read_file(kCandumpLog);
    std::vector<WireFrame> wire = parse_candump(log);
    print_gaps(wire);
    // candump -d: "DROPCOUNT: dropped N CAN frame(s) on 'vcan0' socket (total drops T)".
    const auto drops = log.rfind("total drops ");
    if (drops != std::string::npos) {
      std::printf("HIL wire: candump lost %s frames: a wire check may miss what was sent\n",
                  log.substr(drops + 12, log.find(')', drops) - drops - 12).c_str());
    }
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
  /// Runs the daemon in-process with `client` until it asks to stop.
  int run_daemon(runtime::ServiceClient& client, const app::DaemonConfig& c) {
    const auto svc_owner = app::make_service(c);
    runtime::Service& svc = *svc_owner;
    svc.add_client(&client);
    runtime::ServiceOptions opt;
    opt.hold_timeout_s = 1.0;
    return svc.run(opt);
  }
  /// Runs a fault scenario and prints/returns its figures.
  FaultClient run_fault(const char* name, Injection inject, std::uint64_t watch = 150,
                        std::uint64_t inject_after = 100) {
    FaultClient client(std::move(inject), inject_after, watch);
    run_daemon(client, config_);
    std::printf(
        "HIL %s: written at tick %llu, in effect at tick %llu; fault at +%lld cycles; safe "
        "state at +%lld cycles; %s\n",
        name, static_cast<unsigned long long>(client.written_tick),
        static_cast<unsigned long long>(client.injected_tick),
        client.fault_tick ? static_cast<long long>(client.fault_tick - client.injected_tick) : -1LL,
        client.safe_tick ? static_cast<long long>(client.safe_tick - client.injected_tick) : -1LL,
        client.fault_text.c_str());
    return client;
  }

  /// Runs a tolerated injection on node 10 (its TPDOs dropped or late, within the feedback age)
  /// up to 3 times. A fault judges the master only if the drive really answered as told: a run
  /// that faulted while node 10's TPDOs had stopped on the wire (candump's kernel timestamps) for
  /// longer than the feedback age allows, because the emulator itself stalled in the guest (seen:
  /// 32-129 ms), says nothing of the master; it is printed and repeated. The verdict is the first
  /// run without such a fault; after 3 runs without one, the last, with the reason in its error.
  FaultClient run_tolerated(const char* name, const Injection& inject, std::uint64_t watch) {
    const double age_ms = config_.safety.max_feedback_age_cycles * config_.period_s * 1e3;
    for (int attempt = 1;; ++attempt) {
      FaultClient client = run_fault(name, inject, watch);
      const double end =
          client.inject_wall + static_cast<double>(watch) * config_.period_s * 1e3 * 1e-3;
      double last = 0.0;
      double gap = 0.0;
      double gap_at = 0.0;
      const std::vector<WireFrame> wire = parse_candump(read_file(kCandumpLog));
      for (const WireFrame& w : wire) {
        if (w.t < client.inject_wall || w.t > end || w.id != 0x180U + kNode10) continue;
        if (last > 0.0 && w.t - last > gap) {
          gap = w.t - last;
          gap_at = last;
        }
        last = w.t;
      }
      // What the bus carried meanwhile: SYNCs without answers are the emulator's stall; no
      // SYNCs either, the whole guest's.
      int syncs_in_gap = 0;
      int node11_in_gap = 0;
      for (const WireFrame& w : wire) {
        if (w.t <= gap_at || w.t >= gap_at + gap) continue;
        if (w.id == 0x080 && w.data.empty()) ++syncs_in_gap;
        if (w.id == 0x180U + kNode11) ++node11_in_gap;
      }
      // Tolerated is a verdict whatever the wire did; a fault is one only if the drive answered.
      if (client.fault_tick == 0 || gap * 1e3 < age_ms) return client;
      std::printf(
          "HIL %s: node 10's TPDOs stopped %.1f ms on the wire, %.1f ms after the injection "
          "(the feedback age allows %.1f; meanwhile %d SYNCs, %d TPDO1s of node 11): the "
          "emulator stalled, run %d says nothing of the master%s\n",
          name, gap * 1e3, (gap_at - client.inject_wall) * 1e3, age_ms, syncs_in_gap, node11_in_gap,
          attempt, attempt < 3 ? "; again" : "");
      if (attempt == 3) {
        client.error = "the emulator never answered as told in 3 runs: too slow to judge";
        return client;
      }
    }
  }

  /// Runs a recovery scenario (RecoveryClient) and prints its figures.
  std::unique_ptr<RecoveryClient> run_recovery(const char* name, Injection inject,
                                               std::function<void()> remove) {
    auto client = std::make_unique<RecoveryClient>(std::move(inject), std::move(remove));
    run_daemon(*client, config_);
    const FaultClient& f = client->fault();
    const auto rel = [](std::uint64_t tick, std::uint64_t from) {
      return tick != 0 && from != 0 ? static_cast<long long>(tick - from) : -1LL;
    };
    std::printf(
        "HIL recovery %s: written at tick %llu, in effect at tick %llu; fault at +%lld cycles; "
        "safe state at +%lld "
        "cycles; %s; cause removed at +%lld; enabled again %lld cycles after the removal "
        "(%d resets, %d enables sent); drift over the 0.5 s hold %.4f rad\n",
        name, static_cast<unsigned long long>(f.written_tick),
        static_cast<unsigned long long>(f.injected_tick), rel(f.fault_tick, f.injected_tick),
        rel(f.safe_tick, f.injected_tick), f.fault_text.c_str(),
        rel(client->removed_tick, f.injected_tick),
        rel(client->recovered_tick, client->removed_tick), client->resets, client->enables,
        client->max_drift);
    return client;
  }
  /// The recovery verdict: a fault with `value` (drive_fault), the safe state, enabled again
  /// within `recover_budget` cycles of the removal, held without a jump.
  static void expect_recovered(const RecoveryClient& c, std::uint16_t value,
                               std::uint64_t fault_budget, std::uint64_t recover_budget) {
    const FaultClient& f = c.fault();
    ASSERT_TRUE(c.error.empty()) << c.error;
    EXPECT_EQ(f.fault.code, safety::FaultCode::kDriveFault) << f.fault_text;
    EXPECT_EQ(static_cast<std::uint16_t>(f.fault.value), value) << f.fault_text;
    ASSERT_GT(f.fault_tick, 0U);
    EXPECT_LE(f.fault_tick - f.injected_tick, fault_budget);
    ASSERT_GT(f.safe_tick, 0U);
    ASSERT_GT(c.recovered_tick, 0U);
    EXPECT_LE(c.recovered_tick - c.removed_tick, recover_budget);
    EXPECT_LT(c.max_drift, 0.05);
  }

  app::DaemonConfig config_;
  pid_t emulator_ = 0;
  pid_t candump_ = 0;
};

double period_ms(const app::DaemonConfig& c) { return c.period_s * 1e3; }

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
  std::string tail;     ///< the last ticks before the end (TickTail::format), for a failure
  std::string weights;  ///< the networks' weights at the end (the weights file), for a failure
};

/// Keeps the last ticks' telemetry (a flight recorder), so a failed run says what the loop saw
/// and did just before it: the guest's timing, the feedback, the PD and network torques.
class TickTail : public runtime::ServiceClient {
 public:
  static constexpr std::size_t kTicks = 160;  // 0.64 s at 4 ms
  bool poll(runtime::ControlLoop& /*loop*/) override { return true; }
  void on_telemetry(const runtime::TelemetryRecord& r) override {
    ring_[count_ % kTicks] = r;
    ++count_;
  }
  /// One line per tick and joint, oldest first.
  [[nodiscard]] std::string format() const {
    std::string out =
        "tick t[s] wake[us] state | joint: desired position velocity error pd nn torque effort "
        "flags\n";
    const std::size_t n = std::min(count_, kTicks);
    for (std::size_t k = count_ - n; k < count_; ++k) {
      const runtime::TelemetryRecord& r = ring_[k % kTicks];
      char line[160];
      std::snprintf(line, sizeof line, "%llu %.4f %lld %s", static_cast<unsigned long long>(r.tick),
                    static_cast<double>(r.time_ns - ring_[(count_ - n) % kTicks].time_ns) * 1e-9,
                    static_cast<long long>(r.wake_latency_ns / 1000), safety::to_string(r.state));
      out += line;
      for (std::uint32_t j = 0; j < r.joint_count; ++j) {
        const tick::JointTick& t = r.joints[j];
        std::snprintf(line, sizeof line, " | %u: %.4f %.4f %.3f %.4f %.3f %.3f %.3f %.3f 0x%x", j,
                      t.desired_position, t.position, t.velocity, t.error, t.pd_torque, t.nn_torque,
                      t.torque, t.effort, t.flags);
        out += line;
      }
      out += "\n";
    }
    return out;
  }

 private:
  std::array<runtime::TelemetryRecord, kTicks> ring_{};
  std::size_t count_ = 0;
};

/// Wraps the bus the backend registry built for the daemon (a test decorator), or returns it.
using BusWrap = std::function<std::unique_ptr<hal::JointBus>(std::unique_ptr<hal::JointBus>)>;

/// The daemon's service as app::make_service builds it, with the backend's bus handed to `wrap`
/// first (null: app::make_service itself).
std::unique_ptr<runtime::Service> make_service(const app::DaemonConfig& config,
                                               const BusWrap& wrap) {
  if (!wrap) return app::make_service(config);
  app::validate(config);
  runtime::ServiceConfig s;
  s.arm_id = config.arm_id;
  s.backend = config.backend;
  s.weights_path = app::weights_path(config);
  runtime::LoopConfig loop = config;
  loop.stats_window_s = config.dds.status_period_s;
  return std::make_unique<runtime::Service>(
      loop, s, [&config, &wrap] { return wrap(app::make_bus(config)); });
}

TrackingFigures track_sawtooth(const app::DaemonConfig& config, int periods,
                               const BusWrap& wrap = nullptr) {
  scenario::PaperRunSpec spec;
  spec.reference.shape = reference::Shape::kSawtooth;
  spec.reference.variant = reference::Variant::kSmoothed;
  spec.periods = periods;
  scenario::PaperRunClient client({spec}, 60.0);
  DelayedStart delayed(client, 50);
  auto tail = std::make_unique<TickTail>();
  const auto svc_owner = make_service(config, wrap);
  runtime::Service& svc = *svc_owner;
  svc.add_client(tail.get());
  svc.add_client(&delayed);
  runtime::ServiceOptions opt;
  opt.hold_timeout_s = 1.0;
  svc.run(opt);
  std::string weights;
  if (!client.error().empty()) {
    const std::string path = "/tmp/trocar-hil-weights-" + std::to_string(getpid());
    svc.loop().save_weights(path);
    std::ifstream in(path);
    weights.assign(std::istreambuf_iterator<char>(in), {});
    unlink(path.c_str());
  }
  return {client.results(), client.error(), tail->format(), weights};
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
  app::DaemonConfig c = hil_config();
  c.backend = "sim";
  c.sim.plant.integration.control_period = c.period_s;
  c.sim.plant.integration.substeps = static_cast<int>(std::ceil(c.period_s / kMaxSubstep - 1e-9));
  const TrackingFigures f = track_sawtooth(c, kPeriods);
  ASSERT_TRUE(f.error.empty()) << f.error;
  ASSERT_EQ(f.results.size(), 1U);
  print_results("sim backend (reference)", f);
  EXPECT_TRUE(f.results[0].succeeded) << f.results[0].outcome;
}

// The SYNC-period verdict of hil_canopen_test (timer_probe.hpp), checked on the host.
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

TEST(HilReferenceTest, ExampleConfigsLoadAndFitTheBus) {
  for (const char* path : {TROCAR_HIL_CONFIG_DEFAULT, TROCAR_CART_CONFIG_EXAMPLE}) {
    SCOPED_TRACE(path);
    const app::DaemonConfig c = app::load_daemon_config(path);
    EXPECT_EQ(c.backend, "canopen");
    ASSERT_EQ(c.canopen.drives.size(), 2U);
    EXPECT_EQ(c.canopen.drives[0].name, "joint_10");
    const canopen::BusBudget b = canopen::bus_budget(c.canopen);
    std::printf("%s: %s at %u bit/s, %.1f ms: %zu frames/cycle, load %.1f %%\n", path,
                c.canopen.interface.c_str(), c.canopen.bit_rate, c.period_s * 1e3,
                b.frames_per_cycle, b.load * 100.0);
    EXPECT_LT(b.load, c.canopen.max_bus_load);
  }
  // A third drive on the cart's bus at 1 kHz does not fit: refused at load, with the reason.
  app::DaemonConfig cart = app::load_daemon_config(TROCAR_CART_CONFIG_EXAMPLE);
  cart.canopen.drives.push_back(cart.canopen.drives.back());
  cart.canopen.drives.back().node_id = 12;
  cart.canopen.drives.back().name = "joint_12";
  EXPECT_THROW(canopen::validate(cart.canopen), std::invalid_argument);
}

TEST_F(HilDaemonTest, TracksSmoothedSawtoothOnJoints10And11InAdaptiveModeOverCan) {
  ASSERT_EQ(config_.controller.mode, control::ControlMode::kAdaptive);
  const TrackingFigures f = track_sawtooth(config_, kPeriods);
  const std::vector<WireFrame> wire = finish();
  ASSERT_TRUE(f.error.empty()) << f.error << "\nthe last ticks:\n"
                               << f.tail << "the weights at the end:\n"
                               << f.weights;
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
  EXPECT_NEAR(mean, period_ms(config_), 0.1 * period_ms(config_)) << "SYNC period";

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

// ------------------------------------------------------------------ (l) link-side encoder

/// What the daemon's loop read from and wrote to its bus, per tick and joint: the feedback's motor
/// and link side and the desired position it commanded (hal::JointCommand::position), in storage
/// allocated before the loop starts (the RT thread writes it). Outlives the service.
struct BusRecord {
  struct Sample {
    double desired = 0.0;
    double position = 0.0;
    double link = 0.0;
    bool has_link = false;
    std::uint32_t age = 0;  ///< hal::JointFeedback::age_cycles
    hal::DriveState state = hal::DriveState::kUnknown;
  };
  BusRecord(std::size_t joints, std::size_t max_ticks) : n(joints), samples(joints * max_ticks) {}
  [[nodiscard]] const Sample& at(std::size_t tick, std::size_t joint) const {
    return samples[tick * n + joint];
  }
  std::size_t n;
  std::vector<Sample> samples;
  std::size_t ticks = 0;  ///< complete read() + write() pairs recorded
};

/// A decorator of the daemon's bus (the one the backend registry built) that fills a BusRecord.
class RecordingBus final : public hal::JointBus {
 public:
  RecordingBus(std::unique_ptr<hal::JointBus> inner, BusRecord& record)
      : inner_(std::move(inner)), record_(record) {}
  void configure() override { inner_->configure(); }
  void activate() override { inner_->activate(); }
  void deactivate() override { inner_->deactivate(); }
  void shutdown() override { inner_->shutdown(); }
  void begin_cycle(std::int64_t cycle_ns) noexcept override { inner_->begin_cycle(cycle_ns); }
  [[nodiscard]] const std::vector<std::string>& joint_names() const noexcept override {
    return inner_->joint_names();
  }
  bool poll_event(hal::BusEvent& out) noexcept override { return inner_->poll_event(out); }
  hal::HalStatus read(std::span<hal::JointFeedback> feedback) noexcept override {
    const hal::HalStatus status = inner_->read(feedback);
    if (full() || feedback.size() != record_.n) return status;
    for (std::size_t j = 0; j < record_.n; ++j) {
      BusRecord::Sample& s = record_.samples[record_.ticks * record_.n + j];
      s.position = feedback[j].position;
      s.link = feedback[j].link_position;
      s.has_link = feedback[j].has_link_position;
      s.age = feedback[j].age_cycles;
      s.state = feedback[j].state;
    }
    return status;
  }
  hal::HalStatus write(std::span<const hal::JointCommand> command) noexcept override {
    if (!full() && command.size() == record_.n) {
      for (std::size_t j = 0; j < record_.n; ++j) {
        record_.samples[record_.ticks * record_.n + j].desired = command[j].position;
      }
      ++record_.ticks;
    }
    return inner_->write(command);
  }

 private:
  [[nodiscard]] bool full() const noexcept {
    return (record_.ticks + 1) * record_.n > record_.samples.size();
  }
  std::unique_ptr<hal::JointBus> inner_;
  BusRecord& record_;
};

/// The HIL config with the plant's flexible transmissions on both joints (stiffness and damping of
/// the emulator's plant), deflection shaping with the compliance learned from the link encoder,
/// and a link encoder on both drives: 0x60E4 sub 1 in TPDO2, the emulator's kLinkCounts.
app::DaemonConfig with_link_encoders(app::DaemonConfig c) {
  const plant::Plant p(plant::laparoscopic_arm_defaults());
  for (const plant::FreeJoint& f : p.free_joints()) {
    if (f.tracked < 0 || f.flexible < 0) continue;
    control::TransmissionConfig& t =
        c.controller.joints[static_cast<std::size_t>(f.tracked)].transmission;
    t.flexible = true;
    t.stiffness = f.stiffness;
    t.damping = f.damping;
    t.compliance_rate = 1e-3;  // the bench's adaptive_link_encoder rate
  }
  c.controller.deflection_compensation = true;
  // Shaping needs the arm's model, which a canopen config has only from model.file: the
  // emulator's own plant (the built-in arm, what that file holds).
  c.model.file = "sim/plant/config/laparoscopic_arm.yaml";
  c.model.plant = plant::laparoscopic_arm_defaults();
  for (canopen::DriveConfig& d : c.canopen.drives) {
    d.link_encoder.enabled = true;
    d.link_encoder.counts_per_unit = kLinkCounts;
  }
  return c;
}

TEST(HilReferenceTest, LinkEncoderConfigLoadsAndOneOnARigidJointIsRefusedNamingKeyAndJoint) {
  const app::DaemonConfig c = with_link_encoders(hil_config());
  ASSERT_TRUE(c.controller.joints[0].transmission.flexible);
  ASSERT_TRUE(c.controller.joints[1].transmission.flexible);
  EXPECT_NO_THROW(app::validate(c));
  // Two 8-byte TPDO2s at 4 ms: well inside the budget.
  EXPECT_LT(canopen::bus_budget(c.canopen).load, 0.25);
  app::DaemonConfig rigid = c;
  rigid.controller.joints[1].transmission = control::TransmissionConfig{};
  try {
    app::validate(rigid);
    FAIL() << "a link encoder on a joint without a transmission was accepted";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("hal.canopen.drives[1].link_encoder: set on joint "
                                         "'joint_11', which has no transmission"),
              std::string::npos)
        << e.what();
  }
  app::DaemonConfig full = c;
  full.canopen.drives[0].link_encoder.tpdo = 1;
  try {
    app::validate(full);
    FAIL() << "a link encoder in the full TPDO1 was accepted";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("hal.canopen.drives[0].link_encoder.tpdo: 1 cannot carry "
                                         "0x60E4 sub 1 (4 bytes)"),
              std::string::npos)
        << e.what();
  }
}

TEST_F(HilDaemonTest, LinkEncoderServedAs0x60E4ReachesTheDaemonsLoopBesideTheMotorSide) {
  const app::DaemonConfig c = with_link_encoders(config_);
  BusRecord record(c.canopen.drives.size(), 40000);  // 160 s at 4 ms
  const BusWrap wrap = [&record](std::unique_ptr<hal::JointBus> bus) {
    return std::make_unique<RecordingBus>(std::move(bus), record);
  };
  const TrackingFigures f = track_sawtooth(c, kPeriods, wrap);
  const std::vector<WireFrame> wire = finish();
  // Tracking is judged, but a run the guest stalled into a fault still says whether the link side
  // reached the loop: the link checks below do not depend on it.
  EXPECT_TRUE(f.error.empty()) << f.error << "\nthe last ticks:\n" << f.tail;
  EXPECT_EQ(f.results.size(), 1U);
  if (f.results.size() == 1U) {
    print_results("CAN with link encoders (0x60E4)", f);
    EXPECT_TRUE(f.results[0].succeeded) << f.results[0].outcome;
    for (const auto& j : f.results[0].joints) EXPECT_LT(j.rmse, kCanRmseBound) << j.joint;
  }

  // The loop's view: every fresh sample (age 0: this cycle's TPDO1 and TPDO2) carries the link
  // side, and while enabled it trails the motor by the transmission's deflection (bounded, not
  // zero). A drive's first TPDO1 may come a read before its first TPDO2: that sample is stale.
  ASSERT_GT(record.ticks, 1500U);
  for (std::size_t j = 0; j < record.n; ++j) {
    std::size_t fresh = 0, without_link = 0, enabled = 0;
    double defl2 = 0.0, max_defl = 0.0, link2 = 0.0, motor2 = 0.0;
    double lo = 1e9, hi = -1e9;
    for (std::size_t k = 0; k < record.ticks; ++k) {
      const BusRecord::Sample& s = record.at(k, j);
      if (s.state == hal::DriveState::kUnknown || s.age != 0) continue;
      ++fresh;
      if (!s.has_link) ++without_link;
      if (s.state != hal::DriveState::kEnabled) continue;
      ++enabled;
      const double d = s.position - s.link;
      defl2 += d * d;
      max_defl = std::max(max_defl, std::abs(d));
      link2 += (s.desired - s.link) * (s.desired - s.link);
      motor2 += (s.desired - s.position) * (s.desired - s.position);
      lo = std::min(lo, s.desired);
      hi = std::max(hi, s.desired);
    }
    const double en = static_cast<double>(std::max<std::size_t>(enabled, 1));
    std::printf(
        "HIL link encoder, %s: %zu fresh samples (%zu without the link side), %zu "
        "enabled: deflection (motor - link) RMS %.5f rad, max %.5f; RMS error motor side %.5f, "
        "link side %.5f rad; desired range %.3f rad\n",
        c.canopen.drives[j].name.c_str(), fresh, without_link, enabled, std::sqrt(defl2 / en),
        max_defl, std::sqrt(motor2 / en), std::sqrt(link2 / en), hi - lo);
    EXPECT_GT(fresh, 1500U);
    EXPECT_EQ(without_link, 0U) << "the link side missing from the loop's feedback";
    EXPECT_GT(enabled, 1000U);
    EXPECT_GT(std::sqrt(defl2 / en), 1e-4) << "the link side is the motor side";
    EXPECT_LT(max_defl, 0.1);
    EXPECT_LT(std::sqrt(link2 / en), 2.0 * kCanRmseBound);

    // The wire: every TPDO2 of the node is 8 bytes, velocity then the 0x60E4 counts, and the
    // counts follow the link over the sawtooth's range.
    const std::uint32_t cob = 0x280U + c.canopen.drives[j].node_id;
    std::size_t tpdo2 = 0, short_tpdo2 = 0;
    double wire_lo = 1e9, wire_hi = -1e9;
    for (const WireFrame& w : wire) {
      if (w.id != cob) continue;
      ++tpdo2;
      if (w.data.size() != 8) {
        ++short_tpdo2;
        continue;
      }
      const auto counts = static_cast<std::int32_t>(static_cast<std::uint32_t>(w.u16(4)) |
                                                    (static_cast<std::uint32_t>(w.u16(6)) << 16));
      wire_lo = std::min(wire_lo, counts / kLinkCounts);
      wire_hi = std::max(wire_hi, counts / kLinkCounts);
    }
    std::printf("HIL wire: TPDO2 0x%03X: %zu frames (%zu not 8 bytes), link %.4f .. %.4f rad\n",
                cob, tpdo2, short_tpdo2, wire_lo, wire_hi);
    EXPECT_GT(tpdo2, 1000U);
    EXPECT_EQ(short_tpdo2, 0U);
    EXPECT_GT(wire_hi - wire_lo, 0.8 * (hi - lo));
  }
}

// ------------------------------------------------------------------------------- (b) .. (f)

TEST_F(HilDaemonTest, DriveHeartbeatLostFaultsTheDaemonWithTheHeartbeatCode) {
  const FaultClient c = run_fault(
      "drive heartbeat lost", [] { return control("heartbeat 10 off"); }, 150);
  const std::vector<WireFrame> wire = finish();
  ASSERT_TRUE(c.error.empty()) << c.error;
  EXPECT_EQ(c.fault.code, safety::FaultCode::kDriveFault) << c.fault_text;
  EXPECT_EQ(static_cast<std::uint16_t>(c.fault.value), canopen::kEmcyHeartbeat) << c.fault_text;
  EXPECT_EQ(c.fault.joint, 0) << c.fault_text;
  // heartbeat_timeout_ms after the last heartbeat, which came up to drive_heartbeat_ms before the
  // emulator stopped it; + 10 cycles of scheduling slack.
  const auto cycles = [&](double ms) {
    return static_cast<std::uint64_t>(ms / period_ms(config_));
  };
  const std::uint64_t budget = cycles(config_.canopen.heartbeat_timeout_ms) + 10;
  ASSERT_GT(c.fault_tick, 0U);
  EXPECT_GE(c.fault_tick - c.injected_tick,
            cycles(config_.canopen.heartbeat_timeout_ms - config_.canopen.drive_heartbeat_ms) - 2);
  EXPECT_LE(c.fault_tick - c.injected_tick, budget);
  ASSERT_GT(c.safe_tick, 0U);
  EXPECT_LE(c.safe_tick - c.fault_tick, 2U);
  // On the wire: the drive itself (still on the bus) is disabled by the master within 5 SYNCs.
  double last_hb = 0.0;
  for (const WireFrame& w : wire) {
    if (w.id == 0x700U + kNode10 && w.t < c.inject_wall + 0.05) last_hb = w.t;
  }
  const double fault_wall = first_disable_rpdo(wire, c.inject_wall, kNode10);
  ASSERT_GT(fault_wall, 0.0) << "no disable/quick-stop controlword to node 10 after the fault";
  // The drive applies the controlword at the next SYNC and reports it in that SYNC's TPDO; one
  // more for an RPDO that came in just after a SYNC.
  const int tpdos = tpdos_until_drive_off(wire, fault_wall, kNode10);
  std::printf(
      "HIL drive heartbeat lost: last heartbeat -> first disable controlword %.1f ms; "
      "drive's statusword off in its TPDO %d after it\n",
      (fault_wall - last_hb) * 1e3, tpdos);
  EXPECT_GE(tpdos, 1);
  EXPECT_LE(tpdos, 2);
}

// Recovery without a restart. Budgets: the fault within 8 cycles of the emulator taking the
// command (the node's frame, the next read, the guest's slack; the master's own reaction
// is judged on the wire or in the unit tests); enabled again within 150 cycles of the
// removal: the master's re-configuration (~32 cycles), resets and enables every 100 ms (25
// cycles), the enable sequence, with slack for the guest.
// The NMT cases are judged on the wire too: from the node's heartbeat with the new state to the
// master's disable of the other drive, at most 2 SYNCs (the next read latches the fault, that
// cycle's write disables).
TEST_F(HilDaemonTest, NmtStoppedDriveFaultsAtOnceAndRecoversWithoutRestart) {
  const auto c = run_recovery(
      "NMT stop of node 10", [] { return control("nmt 10 stop"); }, [] {});
  const std::vector<WireFrame> wire = finish();
  expect_recovered(*c, canopen::kEmcyNmtState | 0x04, 8, 150);
  const int syncs =
      syncs_from_heartbeat_state_to_disable(wire, c->fault().inject_wall, kNode10, 0x04, kNode11);
  std::printf("HIL NMT stop: heartbeat 'stopped' -> node 11 disabled by the master: %d SYNCs\n",
              syncs);
  EXPECT_GE(syncs, 0);
  EXPECT_LE(syncs, 2);
  // The drive's own reaction to NMT stop (0x6007 = 3: quick stop), which a stopped node sends no
  // PDO about: the emulator's counters. Its master was never lost.
  const std::string summary = read_file(kEmulatorOut);
  const auto line = summary.find("node 10: ");
  ASSERT_NE(line, std::string::npos) << summary;
  const std::string node10 = summary.substr(line, summary.find('\n', line) - line);
  EXPECT_NE(node10.find("quick_stops=1 master_heartbeat_losses=0"), std::string::npos) << node10;
}

TEST_F(HilDaemonTest, RebootedDriveFaultsAtOnceAndIsReconfiguredWithoutRestart) {
  const auto c = run_recovery(
      "reset node 11 (boot-up)", [] { return control("nmt 11 reset"); }, [] {});
  const std::vector<WireFrame> wire = finish();
  expect_recovered(*c, canopen::kEmcyNmtState | 0x00, 8, 150);
  const int syncs =
      syncs_from_heartbeat_state_to_disable(wire, c->fault().inject_wall, kNode11, 0x00, kNode10);
  std::printf("HIL reset node: boot-up -> node 10 disabled by the master: %d SYNCs\n", syncs);
  EXPECT_GE(syncs, 0);
  EXPECT_LE(syncs, 2);
}

TEST_F(HilDaemonTest, DriveHeartbeatLossRecoversWithoutRestartOnceTheHeartbeatIsBack) {
  const auto c = run_recovery(
      "drive heartbeat lost", [] { return control("heartbeat 10 off"); },
      [] { return control("heartbeat 10 on"); });
  finish();
  const std::uint64_t fault_budget =
      static_cast<std::uint64_t>(config_.canopen.heartbeat_timeout_ms / period_ms(config_)) + 10;
  // + one heartbeat period for the master to see it back.
  expect_recovered(*c, canopen::kEmcyHeartbeat, fault_budget, 150 + 5);
}

TEST_F(HilDaemonTest, BusOffAndEmcyFaultsRecoverWithoutRestart) {
  const auto busoff = run_recovery(
      "bus-off error frame", [] { return control("error-frame busoff"); }, [] {});
  expect_recovered(*busoff, canopen::kEmcyBusOff, 8, 150);
  const auto emcy = run_recovery(
      "EMCY 0x2310 on node 11", [] { return control("fault 11 0x2310"); }, [] {});
  finish();
  expect_recovered(*emcy, 0x2310, 8, 150);
}

/// Puts one frame on vcan0 from another process (can-utils cansend: another sender on the bus)
/// and waits until it has exited, so that the frame is on the bus when the watch for the fault
/// starts (starting a process in the TCG guest takes up to hundreds of ms).
std::int64_t cansend(const std::string& frame) {
  const char* tool = std::getenv("TROCAR_CANSEND");
  const int rc = run_to_end({tool != nullptr ? tool : "cansend", "vcan0", frame},
                            "/tmp/trocar-hil-cansend.log", 10.0);
  if (rc != 0) std::printf("HIL cansend %s: exit %d\n", frame.c_str(), rc);
  return 0;  // when the frame went out is only known on the wire: the cases judge it there
}

/// On the wire, after `t0`: master SYNCs (no data) from the first frame `id` with `length` bytes
/// to the first RPDO to `node` whose controlword turns its power stage off. -1 if missing.
int syncs_from_frame_to_disable(const std::vector<WireFrame>& wire, double t0, std::uint32_t id,
                                std::size_t length, std::uint8_t node) {
  bool seen = false;
  int syncs = 0;
  for (const WireFrame& f : wire) {
    if (f.t < t0) continue;
    if (!seen) {
      seen = f.id == id && f.data.size() == length;
      continue;
    }
    if (f.id == 0x080 && f.data.empty()) ++syncs;
    if (f.id == 0x200U + node && f.data.size() >= 2 && (f.u16(0) == 0x00 || f.u16(0) == 0x02)) {
      return syncs;
    }
  }
  return -1;
}

// Another sender on the bus (a second master, a second SYNC producer): a SYNC (with a counter
// byte, so that candump tells it from the master's) and an RPDO to node 11 with the master's
// COB-ID (5 bytes, one more than the master's, for the same reason; controlword 0: the drive
// applies it, harmlessly). Each faults at once, naming the COB-ID; then reset and enable recover.
TEST_F(HilDaemonTest, ForeignSyncAndForeignRpdoFaultAtOnceNamingTheCobIdAndRecover) {
  // From the injection, the budget covers starting cansend in the guest (hundreds of ms under
  // TCG): the master's reaction is judged on the wire, from the foreign frame.
  constexpr std::uint64_t kSpawnBudget = 500;
  const auto sync = run_recovery(
      "foreign SYNC", [] { return cansend("080#01"); }, [] {});
  const std::vector<WireFrame> sync_wire = parse_candump(read_file(kCandumpLog));
  expect_recovered(*sync, canopen::kEmcyForeignFrame | 0x080, kSpawnBudget, 150);
  const int sync_syncs =
      syncs_from_frame_to_disable(sync_wire, sync->fault().inject_wall, 0x080, 1, kNode11);
  std::printf("HIL foreign SYNC: frame -> node 11 disabled by the master: %d SYNCs\n", sync_syncs);
  EXPECT_GE(sync_syncs, 0);
  EXPECT_LE(sync_syncs, 2);
  const auto rpdo = run_recovery(
      "foreign RPDO to node 11", [] { return cansend("20B#0000000000"); }, [] {});
  const std::vector<WireFrame> wire = finish();
  expect_recovered(*rpdo, canopen::kEmcyForeignFrame | 0x20B, kSpawnBudget, 150);
  EXPECT_EQ(rpdo->fault().fault.joint, 1) << rpdo->fault().fault_text;
  const int syncs = syncs_from_frame_to_disable(wire, rpdo->fault().inject_wall, 0x20B, 5, kNode10);
  std::printf("HIL foreign RPDO: frame -> node 10 disabled by the master: %d SYNCs\n", syncs);
  EXPECT_GE(syncs, 0);
  EXPECT_LE(syncs, 2);
}

TEST_F(HilDaemonTest, EmcyDriveFaultFaultsTheDaemonWithTheDrivesCode) {
  const FaultClient c =
      run_fault("EMCY 0x2310 on node 11", [] { return control("fault 11 0x2310"); });
  const std::vector<WireFrame> wire = finish();
  ASSERT_TRUE(c.error.empty()) << c.error;
  EXPECT_EQ(c.fault.code, safety::FaultCode::kDriveFault) << c.fault_text;
  EXPECT_EQ(static_cast<std::uint16_t>(c.fault.value), 0x2310) << c.fault_text;
  EXPECT_EQ(c.fault.joint, 1) << c.fault_text;
  ASSERT_GT(c.fault_tick, 0U);
  EXPECT_LE(c.fault_tick - c.injected_tick, 5U);
  ASSERT_GT(c.safe_tick, 0U);
  EXPECT_LE(c.safe_tick - c.injected_tick, 6U);
  double emcy = 0.0;
  for (const WireFrame& w : wire) {
    if (w.id == 0x080U + kNode11 && w.data.size() == 8 && w.u16(0) == 0x2310) {
      emcy = w.t;
      break;
    }
  }
  ASSERT_GT(emcy, 0.0) << "no EMCY 0x2310 from node 11 on the wire";
  // The drive: its next TPDO after the EMCY says Fault. The master: the next read latches the
  // EMCY and that cycle's write disables node 10 (at most 2 SYNCs from the EMCY); node 10 then
  // reports its power stage off in its next TPDO or the one after.
  const int n11 = tpdos_until_drive_off(wire, emcy, kNode11);
  const int master = syncs_from_frame_to_disable(wire, emcy - 1e-6, 0x080U + kNode11, 8, kNode10);
  const double disable = first_disable_rpdo(wire, emcy, kNode10);
  const int n10 = disable > 0.0 ? tpdos_until_drive_off(wire, disable, kNode10) : -1;
  std::printf(
      "HIL EMCY: node 11 in Fault in its TPDO %d after the EMCY; node 10 disabled by the master "
      "%d SYNCs after it, off in its TPDO %d after that\n",
      n11, master, n10);
  EXPECT_EQ(n11, 1);
  EXPECT_GE(master, 0);
  EXPECT_LE(master, 2);
  EXPECT_GE(n10, 1);
  EXPECT_LE(n10, 2);
}

TEST_F(HilDaemonTest, BusOffErrorFrameFaultsTheDaemonWithTheBusOffCode) {
  // vcan has no controller, so nothing goes bus-off by itself: the emulator puts the error frame
  // a controller would report (CAN_ERR_BUSOFF) on vcan0, which delivers it to every socket whose
  // CAN_RAW_ERR_FILTER asks for it, as a real interface does.
  const FaultClient c =
      run_fault("bus-off error frame", [] { return control("error-frame busoff"); });
  finish();
  ASSERT_TRUE(c.error.empty()) << c.error;
  EXPECT_EQ(c.fault.code, safety::FaultCode::kDriveFault) << c.fault_text;
  EXPECT_EQ(static_cast<std::uint16_t>(c.fault.value), canopen::kEmcyBusOff) << c.fault_text;
  ASSERT_GT(c.fault_tick, 0U);
  EXPECT_LE(c.fault_tick - c.injected_tick, 5U);
  ASSERT_GT(c.safe_tick, 0U);
  EXPECT_LE(c.safe_tick - c.injected_tick, 6U);
}

TEST_F(HilDaemonTest, EncoderJumpBeyondTheHardLimitFaultsTheDaemonWithTheHardLimitCode) {
  // The drive's reported position jumps by 2 rad (a slipped encoder, a corrupted PDO that still
  // decodes): beyond joint_10's hard limit of 1.5 rad, whatever the arm's pose near 0.
  const FaultClient c =
      run_fault("encoder jump +2 rad on node 10", [] { return control("jump 10 2.0"); });
  finish();
  ASSERT_TRUE(c.error.empty()) << c.error;
  EXPECT_EQ(c.fault.code, safety::FaultCode::kHardLimit) << c.fault_text;
  EXPECT_EQ(c.fault.joint, 0) << c.fault_text;
  ASSERT_GT(c.fault_tick, 0U);
  // From the emulator taking the command: the next SYNC's TPDO carries it, the next read sees it
  // (2 cycles), with slack for the guest.
  EXPECT_LE(c.fault_tick - c.injected_tick, 5U);
  ASSERT_GT(c.safe_tick, 0U);
  EXPECT_LE(c.safe_tick - c.fault_tick, 3U);
}

/// A tolerated injection: no fault latched over the whole watch window.
void expect_tolerated(const FaultClient& c) {
  ASSERT_TRUE(c.error.empty()) << c.error;
  EXPECT_EQ(c.fault.code, safety::FaultCode::kNone) << c.fault_text;
  EXPECT_EQ(c.fault_tick, 0U);
}

/// A stale-feedback fault on joint_10 within `budget` cycles of the injection; the safe state
/// follows within `safe_after_fault` cycles of the fault.
void expect_stale_fault(const FaultClient& c, std::uint64_t budget,
                        std::uint64_t safe_after_fault) {
  ASSERT_TRUE(c.error.empty()) << c.error;
  EXPECT_EQ(c.fault.code, safety::FaultCode::kStaleFeedback) << c.fault_text;
  EXPECT_EQ(c.fault.joint, 0) << c.fault_text;
  ASSERT_GT(c.fault_tick, 0U);
  EXPECT_LE(c.fault_tick - c.injected_tick, budget);
  ASSERT_GT(c.safe_tick, 0U);
  EXPECT_LE(c.safe_tick - c.fault_tick, safe_after_fault);
}

TEST_F(HilDaemonTest, OneDroppedTpdoIsToleratedButConsecutiveDropsFault) {
  const FaultClient once = run_tolerated(
      "1 SYNC of TPDOs dropped", [] { return control("drop-tpdos 10 1"); }, 200);
  expect_tolerated(once);
  const std::uint32_t max_age = config_.safety.max_feedback_age_cycles;
  const FaultClient many = run_fault(
      "20 SYNCs of TPDOs dropped", [] { return control("drop-tpdos 10 20"); }, 100);
  finish();
  // Age max_age + 1 is the first that trips; + 3 cycles for the injection's latency (the FIFO
  // write, the emulator's next loop, the SYNC in flight). Torque is off at the fault; the drive's
  // own state cannot be confirmed while its TPDOs are missing, so the bus reports it faulted
  // (0x8250) once the age passes stale_fault_cycles: the safe state is seen stale_fault_cycles -
  // max_age cycles after the fault, + 2 of slack.
  const std::uint32_t bus_stale = config_.canopen.stale_fault_cycles;
  ASSERT_GT(bus_stale, max_age);
  expect_stale_fault(many, max_age + 1 + 3U, bus_stale - max_age + 2U);
}

TEST_F(HilDaemonTest, TpdosDelayedWithinTheFeedbackAgeAreToleratedButLongerDelaysFault) {
  // Node 10 answers each SYNC 6 ms (1.5 periods) late: its feedback is read one cycle later
  // than usual, an age of 1-2 cycles, within max_feedback_age_cycles: tolerated.
  const FaultClient late = run_tolerated(
      "TPDOs 6 ms late", [] { return control("delay-tpdos 10 6"); }, 200);
  control("delay-tpdos 10 0");
  expect_tolerated(late);
  // 40 ms late (10 periods): the first delayed TPDO comes 10 cycles after the injection, so the
  // age passes max_feedback_age_cycles first: stale feedback. Torque is off at the fault; the
  // drive's disabled statusword comes back 40 ms late, with the rest of its TPDOs: 10 periods + 2
  // of slack.
  const std::uint32_t max_age = config_.safety.max_feedback_age_cycles;
  const FaultClient later = run_fault(
      "TPDOs 40 ms late", [] { return control("delay-tpdos 10 40"); }, 100);
  finish();
  const auto delay_cycles = static_cast<std::uint64_t>(std::ceil(40.0 / period_ms(config_)));
  expect_stale_fault(later, max_age + 1 + 3U, delay_cycles + 2U);
}

/// The shipped executables: build/bin/trocard on the canopen backend (the HIL config with DDS on,
/// the built-in loopback-only Cyclone config on the guest's lo), driven by build/bin/trocarctl
/// over DDS. Non-copyable; a trocard still running when it goes (a failed assertion) is killed,
/// never left into the next case: a second master on the bus would configure the next
/// emulator's drives.
class ShippedTrocard {
 public:
  static constexpr const char* kLog = "/tmp/trocar-hil-trocard.log";

  /// Writes the DDS-on config and starts trocard; error() says why it could not.
  ShippedTrocard() {
    std::string yaml = read_file(config_path());
    const std::string off = "dds:\n  enabled: false";
    if (yaml.find(off) == std::string::npos) {
      error_ = "the HIL config no longer says " + off;
      return;
    }
    yaml.replace(yaml.find(off), off.size(), "dds:\n  enabled: true\n  domain_id: 7");
    const char* config = "/tmp/trocard-hil-dds.yaml";
    {
      std::ofstream out(config);
      out << yaml;
    }
    const char* trocard = std::getenv("TROCAR_TROCARD");
    pid_ = spawn({trocard != nullptr ? trocard : "trocard", "--config", config}, kLog, kLog);
    if (pid_ <= 0) error_ = "cannot start trocard";
  }
  ~ShippedTrocard() {
    if (pid_ > 0 && ::waitpid(pid_, nullptr, WNOHANG) == 0) stop_process(pid_, SIGKILL);
  }
  ShippedTrocard(const ShippedTrocard&) = delete;
  ShippedTrocard& operator=(const ShippedTrocard&) = delete;

  [[nodiscard]] const std::string& error() const noexcept { return error_; }
  [[nodiscard]] static std::string log() { return read_file(kLog); }

  /// trocarctl `args` for arm hil0 on domain 7, its output in `out`: its exit code.
  int ctl(const std::vector<std::string>& args, const char* out) const {
    const char* trocarctl = std::getenv("TROCAR_TROCARCTL");
    std::vector<std::string> cmd = {trocarctl != nullptr ? trocarctl : "trocarctl",
                                    "--arm",
                                    "hil0",
                                    "--domain",
                                    "7",
                                    "--timeout",
                                    "20"};
    cmd.insert(cmd.end(), args.begin(), args.end());
    return run_to_end(cmd, out, 60.0);
  }

  /// `trocarctl enable`, retried: refused (exit 4) while the drives' first feedback is not steady
  /// yet; a guest stall before it can latch a communication fault with torque off: reset it.
  /// @return the last exit code (0: enabled), its output in kEnableLog.
  int enable() const {
    int code = -1;
    for (int i = 0; i < 20 && code != 0; ++i) {
      code = ctl({"enable"}, kEnableLog);
      const std::string refusal = code != 0 ? read_file(kEnableLog) : "";
      if (refusal.find("drive_fault") != std::string::npos ||
          refusal.find("reset first") != std::string::npos) {
        std::printf("HIL trocard: enable refused for a fault latched before any torque: reset\n");
        static_cast<void>(ctl({"reset"}, "/tmp/trocar-hil-reset.log"));
      }
      if (code != 0) std::this_thread::sleep_for(std::chrono::milliseconds(300));
    }
    return code;
  }

  /// SIGTERM, then waits up to 10 s. @return trocard's exit code, -1 if it did not exit in time
  /// or was killed by a signal.
  int terminate() {
    if (pid_ <= 0 || ::kill(pid_, SIGTERM) != 0) return -1;
    int wstatus = 0;
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (::waitpid(pid_, &wstatus, WNOHANG) != pid_) {
      if (std::chrono::steady_clock::now() > until) return -1;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    pid_ = 0;
    return WIFEXITED(wstatus) ? WEXITSTATUS(wstatus) : -1;
  }

  static constexpr const char* kEnableLog = "/tmp/trocar-hil-enable.log";

 private:
  pid_t pid_ = 0;
  std::string error_;
};

TEST_F(HilDaemonTest, TrocardBinaryBootsTheDrivesAndTracksWhatTrocarctlSendsOverDds) {
  // The shipped executables end to end, the drives emulated on vcan0.
  ShippedTrocard trocard;
  ASSERT_EQ(trocard.error(), "");
  const int enable = trocard.enable();
  ASSERT_EQ(enable, 0) << read_file(ShippedTrocard::kEnableLog) << ShippedTrocard::log();
  // The shipped path's plumbing (DDS in, CAN out, the outcome back), not its tracking figures
  // (the in-process cases above take those on the sawtooth): a gentle sine, at most 0.63 rad/s,
  // so a stall of the TCG guest (tens of ms on a busy host: the daemon then sends no SYNC) stays
  // far inside the 0.2 rad path tolerance. On the sawtooth's ramps one such stall cost 0.208 rad
  // and aborted the trajectory (CI, once).
  const int send =
      trocard.ctl({"send", "--reference", "sine", "--amplitude", "0.2", "--period", "2",
                   "--smoothed", "--duration", "4", "--joints", "joint_10,joint_11", "--wait"},
                  "/tmp/trocar-hil-send.log");
  const std::string send_out = read_file("/tmp/trocar-hil-send.log");
  EXPECT_EQ(send, 0) << send_out << ShippedTrocard::log();
  EXPECT_NE(send_out.find("succeeded"), std::string::npos) << send_out;
  const int status = trocard.ctl({"status"}, "/tmp/trocar-hil-status.log");
  const std::string status_out = read_file("/tmp/trocar-hil-status.log");
  EXPECT_EQ(status, 0) << status_out;
  EXPECT_NE(status_out.find("enabled"), std::string::npos) << status_out;
  const int exit_code = trocard.terminate();
  EXPECT_EQ(exit_code, 0) << ShippedTrocard::log();
  std::printf(
      "HIL trocard: enable -> %d, send (4 s sine) -> %d, status -> %d, SIGTERM -> exit "
      "%d\n%s",
      enable, send, status, exit_code, send_out.c_str());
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

/// A fault of the HIL matrix on the shipped trocard: what the emulator is told, what
/// `trocarctl status` must then name, and the master's reaction on the wire: the other drive
/// disabled within `budget` SYNCs of the emulator taking the command (at least `at_least`).
struct TrocardFaultRow {
  const char* name;
  const char* inject;
  const char* code;   ///< in `trocarctl status`: the fault's name or its drive error code
  const char* joint;  ///< the joint the fault names
  std::uint8_t other_node;
  int at_least;
  int budget;
  /// A fault the emulator shows in its next TPDO1 (fault bit, a jumped position): the faulted
  /// node, whose first TPDO1 after the command is the evidence the master acts on; 0 for a fault
  /// whose evidence is the command itself (an error frame) or an absence (heartbeat, TPDOs).
  std::uint8_t evidence_node = 0;
  /// The statusword bits that evidence TPDO1 must show (0: any TPDO1 of `evidence_node`).
  std::uint16_t evidence_status = 0;
};

// Budgets in SYNCs (4 ms). EMCY and encoder jump: from the wire evidence the master acts on, the
// faulted drive's first TPDO1 after the command (its fault bit, its jumped position): the next
// read latches it and that cycle's write disables, ahead of the next SYNC (0), + 1 for a TPDO1
// that lands just after a read, + 1 of slack. Counted from the command instead, the figure adds
// the emulator's own lag, which a loaded guest makes several SYNCs (CI measured 7 of which 5
// were the emulator's); it is printed beside. Bus-off: from the command (its error frame goes
// out at once): 2 as above + 3 for a loaded guest, as the in-process rows' 5. Drive heartbeat: the
// consumer timeout (100 ms = 25 SYNCs) after the last heartbeat, which came up to 5 SYNCs (20 ms)
// before the command, + 10 of slack as in the in-process case; at least 10 (a master that faulted
// on the first missing heartbeat would be at 5 at most). Stale TPDOs: the 7th cycle without one
// trips (max_feedback_age_cycles 6), + 3; no lower bound: TPDOs an emulator answered late before
// the command count towards the age (measured: 4 beside a CPU hog); the exact count is the unit
// tests' (canopen_bus_test).
const TrocardFaultRow kTrocardFaultRows[] = {
    {"emcy", "fault 11 0x2310", "0x2310", "joint_11", kNode10, 0, 2, kNode11, 0x0008},
    {"drive_heartbeat_lost", "heartbeat 10 off", "0x8130", "joint_10", kNode11, 10, 25 + 10},
    {"bus_off", "error-frame busoff", "0x8140", "joint_10", kNode11, 0, 5},
    {"stale_tpdos", "drop-tpdos 10 20", "stale_feedback", "joint_10", kNode11, 0, 7 + 3},
    {"encoder_jump", "jump 10 2.0", "hard_limit", "joint_10", kNode11, 0, 2, kNode10},
};

/// The instant (CLOCK_REALTIME s) of the first TPDO1 of `node` after `t0` whose statusword has
/// every bit of `status`; -1 if none.
double first_tpdo1_after(const std::vector<WireFrame>& wire, double t0, std::uint8_t node,
                         std::uint16_t status) {
  for (const WireFrame& f : wire) {
    if (f.t <= t0 || f.id != 0x180U + node || f.data.size() < 2) continue;
    if ((f.u16(0) & status) == status) return f.t;
  }
  return -1.0;
}

/// SYNCs on the wire after `t0` (CLOCK_REALTIME s) up to the first RPDO1 to `node` whose
/// controlword turns its power stage off; -1 if none.
int syncs_until_disable(const std::vector<WireFrame>& wire, double t0, std::uint8_t node) {
  int syncs = 0;
  for (const WireFrame& f : wire) {
    if (f.t <= t0) continue;
    if (f.id == 0x080 && f.data.empty()) ++syncs;
    if (f.id == 0x200U + node && f.data.size() >= 2 && (f.u16(0) == 0x00 || f.u16(0) == 0x02)) {
      return syncs;
    }
  }
  return -1;
}

class HilTrocardFaultTest : public HilDaemonTest,
                            public ::testing::WithParamInterface<TrocardFaultRow> {};

// Each fault of the in-process matrix on what ships: trocard enabled by trocarctl over DDS,
// holding; the fault through the emulator's FIFO; `trocarctl status` polled until it names the
// fault; SIGTERM → exit 0. Judged on the wire in SYNCs, never in wall-clock time.
TEST_P(HilTrocardFaultTest, ReportsTheFaultOverDdsAndDisablesTheOtherDriveWithinBudget) {
  const TrocardFaultRow& row = GetParam();
  ShippedTrocard trocard;
  ASSERT_EQ(trocard.error(), "");
  ASSERT_EQ(trocard.enable(), 0) << read_file(ShippedTrocard::kEnableLog) << ShippedTrocard::log();
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // enabled, holding
  const std::int64_t taken_ns = control(row.inject);
  ASSERT_GT(taken_ns, 0) << "the emulator did not take '" << row.inject << "'";
  // The emulator's CLOCK_MONOTONIC instant on candump's CLOCK_REALTIME axis (one guest, one
  // kernel: the offset is the same for both processes).
  const double taken_wall =
      wall_now() - static_cast<double>(base::monotonic_ns() - taken_ns) * 1e-9;
  std::string status_out;
  bool reported = false;
  for (int i = 0; i < 50 && !reported; ++i) {
    static_cast<void>(trocard.ctl({"status"}, "/tmp/trocar-hil-status.log"));
    status_out = read_file("/tmp/trocar-hil-status.log");
    reported = status_out.find(row.code) != std::string::npos;
    if (!reported) std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  EXPECT_TRUE(reported) << status_out << ShippedTrocard::log();
  EXPECT_NE(status_out.find("fault"), std::string::npos) << status_out;
  EXPECT_NE(status_out.find(row.joint), std::string::npos) << status_out;
  EXPECT_EQ(trocard.terminate(), 0) << ShippedTrocard::log();
  const std::vector<WireFrame> wire = finish();
  const int after_command = syncs_until_disable(wire, taken_wall, row.other_node);
  int syncs = after_command;
  std::string from = "the command";
  if (row.evidence_node != 0) {
    const double evidence =
        first_tpdo1_after(wire, taken_wall, row.evidence_node, row.evidence_status);
    ASSERT_GT(evidence, 0.0) << "no TPDO1 of node " << unsigned{row.evidence_node}
                             << " showed the fault after '" << row.inject << "'";
    syncs = syncs_until_disable(wire, evidence, row.other_node);
    char buf[128];
    std::snprintf(buf, sizeof buf,
                  "node %u's first TPDO1 showing it (%.1f ms after the command; %d SYNCs from "
                  "the command)",
                  unsigned{row.evidence_node}, (evidence - taken_wall) * 1e3, after_command);
    from = buf;
  }
  std::printf(
      "HIL trocard %s: '%s' taken; node %u disabled by trocard %d SYNCs after %s (budget %d..%d); "
      "status:\n%s",
      row.name, row.inject, row.other_node, syncs, from.c_str(), row.at_least, row.budget,
      status_out.c_str());
  EXPECT_GE(syncs, row.at_least);
  EXPECT_LE(syncs, row.budget);
}

INSTANTIATE_TEST_SUITE_P(Shipped, HilTrocardFaultTest, ::testing::ValuesIn(kTrocardFaultRows),
                         [](const ::testing::TestParamInfo<TrocardFaultRow>& row_info) {
                           return std::string(row_info.param.name);
                         });

// A holding arm across a 1 s stall of the master's control loop (the RT thread sleeps once,
// runtime::FaultInjector): no SYNC, no RPDO and no master heartbeat for 1 s. The drives protect
// themselves (master heartbeat lost: quick stop by 0x6007, EMCY 0x8130, then the holding brake),
// the arm stays within its goal tolerance, and the master, once it runs again, finds its drives
// stopped and latches the fault.
TEST_F(HilDaemonTest, AHoldingArmStaysWithinItsToleranceAcrossAOneSecondStallOfTheMaster) {
  const auto svc = app::make_service(config_);
  // 4 ms ticks: hold 100 (0.4 s) enabled, then watch 250 after the stall.
  testing::StallHoldClient client(1000, 100, 250);
  client.install(*svc);
  runtime::ServiceOptions opt;
  opt.hold_timeout_s = 1.0;
  static_cast<void>(svc->run(opt));
  const std::vector<WireFrame> wire = finish();
  ASSERT_EQ(client.error, "");
  const double tolerance = config_.trajectory.joints[0].goal_tolerance;
  // The drives' own reaction on the wire: EMCY 0x8130 (master heartbeat lost) from each node.
  int emcy_nodes = 0;
  for (const std::uint8_t node : {kNode10, kNode11}) {
    for (const WireFrame& w : wire) {
      if (w.id == 0x080U + node && w.data.size() == 8 && w.u16(0) == 0x8130) {
        ++emcy_nodes;
        break;
      }
    }
  }
  std::printf("HIL stall hold: %s; EMCY 0x8130 from %d of 2 nodes\n",
              client.summary(tolerance).c_str(), emcy_nodes);
  EXPECT_GE(client.max_gap_ns, 1'000'000'000) << "the master did not stall for 1 s";
  EXPECT_GE(client.overruns_after, client.overruns_before + 1);
  EXPECT_LT(client.max_drift, tolerance);
  EXPECT_EQ(emcy_nodes, 2);
  EXPECT_EQ(client.state_after, safety::State::kFault);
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
    DelayedStart delayed(client, 50);
    const auto svc_owner = app::make_service(config_);
    runtime::Service& svc = *svc_owner;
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
