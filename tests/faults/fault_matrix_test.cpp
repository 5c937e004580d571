// The fault matrix on the sim backend: one table, one parameterised test.
//
// Per row, the REAL daemon runs in-process: runtime::Service (control loop on its RT thread at
// 1 kHz, supervisor, PD + DRNN) on the sim backend, configured from the shipped
// daemon/app/config/trocard-sim.yaml (loaded with the daemon's loader) with the few overrides
// in base_config(), and its DDS front end (bridge::DdsBridge) on a domain of its own. The test is
// a separate DDS client on that domain (its own participant, the project's loopback config): it
// enables the arm and sends a 3 s smooth motion of joints 10–11 over DDS, and reads ArmStatus,
// CommandReply and TrajectoryStatus samples. An in-process ServiceClient (FaultProbe) injects the
// row's fault from the service thread once the trajectory has been tracked for 200 cycles, and
// measures, from the loop's telemetry (one record per tick), the cycles from the injection to the
// latched fault and to the safe state (torque 0 on every joint, every drive reported disabled or
// in fault).
//
// Everything is measured in control cycles (ticks), never in wall time: this machine's wake-up
// jitter is ≈ 1 ms at p99. The printed figures count from t0 = ticks() just before the injection.
// One handoff cycle of slack is in every budget: the injection is an atomic store on the service
// thread while the RT thread runs, so the tick in progress may just miss it. Budgets are checked
// from t1 = ticks() just after the store (t1 = t0 unless the service thread was preempted right
// there), minimum reaction times from t0: a preempted injection can neither fail a budget nor
// hide a reaction that came too early.
//
// The watchdog reaction to a stalled loop (systemd pings stop) is covered by
// tests/runtime/trocard_process_test.cpp
// (TrocardProcessTest.NotifiesReadyPingsWatchdogOnlyWhileLoopProgressesAndStopsOnSigterm); the
// stall row here checks the loop's own reaction (the overrun it counts, the plant running on under
// the held torque, the supervisor's ride-through).

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <limits>
#include <map>
#include <numbers>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "trocar/app/daemon_config.hpp"
#include "trocar/bridge/dds_bridge.hpp"
#include "trocar/control/controller.hpp"
#include "trocar/dds/convert.hpp"
#include "trocar/dds/endpoint.hpp"
#include "trocar/dds/loopback_config.hpp"
#include "trocar/dds/participant.hpp"
#include "trocar/dds/qos.hpp"
#include "trocar/plant/plant.hpp"
#include "trocar/runtime/service.hpp"
#include "trocar/sim_bus/sim_bus.hpp"
#include "trocar/testing/loop_faults.hpp"

namespace trocar::faults {
namespace {

using namespace std::chrono_literals;
using safety::FaultCode;
using Clock = std::chrono::steady_clock;

/// The fault is injected once the trajectory has been tracked for this many cycles.
constexpr std::uint64_t kInjectAfterTrackingCycles = 200;
/// Joints of the shipped sim config (the paper's end effector).
constexpr int kJoint10 = 0;
constexpr int kJoint11 = 1;

/// What the daemon must do about a row's fault.
enum class Reaction {
  kSafeState,   ///< latch the fault: torque 0, every drive disabled or in fault, enable refused.
  kPdFallback,  ///< no fault: the joint's network trips and that joint runs on PD; tracking goes
                ///< on.
  kRideThrough  ///< no fault: the disturbance is tolerated and the trajectory succeeds.
};

const char* to_string(Reaction r) {
  switch (r) {
    case Reaction::kSafeState:
      return "safe state (torque off, drives off, latched)";
    case Reaction::kPdFallback:
      return "PD fallback, no fault";
    case Reaction::kRideThrough:
      return "tolerated, no fault";
  }
  return "?";
}

/// What an injection can reach (all of it is safe to call from the service thread).
struct Target {
  sim_bus::SimBus& bus;
  runtime::ControlLoop& loop;
  testing::LoopFaults& faults;  ///< the loop's fault injector (network and loop-timing rows)
  const runtime::TelemetryRecord& last;  ///< the newest telemetry record before the injection
};

/// One row of the fault matrix.
struct FaultRow {
  const char* name;  ///< test name suffix and the printout's label
  const char* how;   ///< how it is injected (printout, docs/SAFETY.md)
  /// Small overrides of the shipped config for this row (nullptr: none).
  std::function<void(app::DaemonConfig&)> configure;
  /// The injection, once, on the service thread.
  std::function<void(Target&)> inject;
  /// Inject again on every service cycle until the fault latches (a fault that needs a cause to
  /// persist over many ticks, like consecutive overruns).
  bool repeat = false;
  FaultCode expected = FaultCode::kNone;
  Reaction reaction = Reaction::kSafeState;
  int joint = -1;  ///< the joint the fault must name (-1: none / not joint-specific)
  /// Earliest cycle (after the injection) the reaction may come: a fault that needs a timeout must
  /// not trip before it.
  std::uint64_t min_cycles = 1;
  /// Budget [cycles after the injection] for the fault (kSafeState) or the network's trip
  /// (kPdFallback).
  std::uint64_t budget = 0;
  /// Budget [cycles after the injection] for the safe state: torque 0 on every joint AND every
  /// drive reporting disabled or fault (kSafeState only).
  std::uint64_t safe_budget = 0;
  const char* why;  ///< why this reaction and code (the assertion's justification)
};

/// The shipped sim config (through the daemon's loader) with this suite's few overrides.
app::DaemonConfig base_config(int domain, const std::string& arm) {
  app::DaemonConfig c = app::load_daemon_config(TROCAR_FAULTS_SIM_CONFIG);
  c.arm_id = arm;
  c.dds.domain_id = domain;
  c.dds.config = TROCAR_FAULTS_LOOPBACK_CONFIG;  // loopback only (bound to lo, no multicast)
  c.rt.heap_prefault_bytes = 1 << 20;            // keep the test light (shipped: 16 MiB)
#ifdef TROCAR_SANITIZED
  // The instrumented loop misses many 1 ms periods (measured: 50 in a row within a second of
  // enabling on a loaded machine, up to every tick). Cycles are still cycles: the supervisor's
  // overrun limit is lifted and the physics advances one period per tick (simulated time), so
  // every row but the overrun one measures the same reactions as the plain build.
  c.safety.max_consecutive_overruns = 1'000'000;
  c.sim.real_time = false;
#endif
  return c;
}

// ---------------------------------------------------------------------------------------------
// The in-process probe: injects on the service thread and measures from the telemetry.

class FaultProbe : public runtime::ServiceClient {
 public:
  FaultProbe(const FaultRow& row, sim_bus::SimBus& bus, testing::LoopFaults& faults,
             std::uint64_t watch_cycles)
      : row_(row), bus_(bus), faults_(faults), watch_cycles_(watch_cycles) {}

  bool poll(runtime::ControlLoop& loop) override {
    if (stop.load()) return false;
    if (injected_tick == 0 && tracking_cycles_ >= kInjectAfterTrackingCycles) {
      injected_tick = loop.ticks();
      overruns_before = loop.status().overruns;
      Target t{bus_, loop, faults_, last_};
      row_.inject(t);
      injected_tick_after = loop.ticks();
      injected.store(true);
    } else if (injected_tick != 0 && row_.repeat && fault_tick == 0) {
      Target t{bus_, loop, faults_, last_};
      row_.inject(t);
      ++reinjections;
    }
    if (injected_tick != 0) {
      const runtime::StatusSnapshot& s = loop.status();
      if (s.fault.code != FaultCode::kNone && fault.code == FaultCode::kNone) {
        fault = s.fault;
        fault_text = loop.describe(s.fault);
      }
      nn_fallback_mask |= s.nn_fallback_mask;
      if (last_.tick >= injected_tick + watch_cycles_) watched.store(true);
    }
    return true;
  }

  void on_telemetry(const runtime::TelemetryRecord& r) override {
    const runtime::TelemetryRecord previous = last_;
    last_ = r;
    if (injected_tick == 0) {
      tracking_cycles_ = r.state == safety::State::kTracking ? tracking_cycles_ + 1 : 0;
      if (frozen(previous, r)) ++frozen_before;
      return;
    }
    if (r.tick <= injected_tick) return;
    ++records_after;
    const std::uint64_t k = r.tick - injected_tick;
    if (r.state == safety::State::kFault && fault_tick == 0) fault_tick = r.tick;
    bool off = r.state != safety::State::kEnabled && r.state != safety::State::kTracking;
    for (std::uint32_t j = 0; j < r.joint_count; ++j) {
      const tick::JointTick& jt = r.joints[j];
      off = off && jt.torque == 0.0 &&
            (jt.drive_state == hal::DriveState::kDisabled ||
             jt.drive_state == hal::DriveState::kFault);
      max_abs_nn = std::max(max_abs_nn, std::abs(jt.nn_torque));
      max_abs_torque = std::max(max_abs_torque, std::abs(jt.torque));
      if ((jt.flags & control::kFlagNnFallback) != 0) {
        if (fallback_tick == 0) fallback_tick = r.tick;
        if (jt.nn_torque != 0.0) ++fallback_with_nn_torque;
        fallback_joints |= 1u << j;
      }
    }
    if (fault_tick != 0 && safe_tick == 0 && off) safe_tick = r.tick;
    // Once safe, it must stay safe (latched): no torque on any joint in any later tick.
    if (safe_tick != 0 && !off) ++unsafe_after_safe;
    if (k <= 50 && frozen(previous, r)) ++frozen_after;
    if (previous.tick + 1 == r.tick) {
      const std::int64_t gap = r.time_ns - previous.time_ns;
      max_gap_ns = std::max(max_gap_ns, gap);
      // The first tick followed by a gap of 100 ms: the one that stalled (its sleep comes after
      // its work).
      if (gap >= 100'000'000 && gap_tick == 0) gap_tick = previous.tick;
    }
  }

  void on_outcome(runtime::ControlLoop& loop, const trajectory::Outcome& o) override {
    ++outcomes;
    outcome = o;
    outcome_text = loop.describe(o);
  }
  void on_reply(const safety::CommandReply& reply) override {
    reply_sequences.push_back(reply.sequence);
  }
  void on_stop(runtime::ControlLoop& loop) override { final_state = loop.status().state; }

  // Set by the test thread / read by it (atomics); everything else is read after run() returned.
  std::atomic<bool> stop{false};
  std::atomic<bool> injected{false};
  std::atomic<bool> watched{false};

  std::uint64_t injected_tick = 0;        // ticks() just before the injection (t0)
  std::uint64_t injected_tick_after = 0;  // ticks() just after it (t1; > t0 if preempted there)
  std::uint64_t fault_tick = 0;
  std::uint64_t safe_tick = 0;
  std::uint64_t fallback_tick = 0;
  std::uint32_t fallback_joints = 0;
  std::uint64_t fallback_with_nn_torque = 0;
  std::uint64_t unsafe_after_safe = 0;
  std::uint64_t records_after = 0;
  std::uint64_t frozen_before = 0;
  std::uint64_t frozen_after = 0;
  std::uint64_t reinjections = 0;
  std::uint64_t overruns_before = 0;
  std::int64_t max_gap_ns = 0;
  std::uint64_t gap_tick = 0;
  double max_abs_nn = 0.0;
  double max_abs_torque = 0.0;
  std::uint32_t nn_fallback_mask = 0;
  safety::FaultInfo fault;
  std::string fault_text;
  int outcomes = 0;
  trajectory::Outcome outcome;
  std::string outcome_text;
  std::vector<std::uint64_t> reply_sequences;
  safety::State final_state = safety::State::kDisabled;

 private:
  // Joint 10's sample repeated exactly (position, a non-zero velocity and the drive's torque)
  // while tracking: a frozen (stale) sample. A fresh one cannot repeat them: its velocity is the
  // backward difference of the encoder's last step, so a non-zero velocity means a new position.
  static bool frozen(const runtime::TelemetryRecord& a, const runtime::TelemetryRecord& b) {
    const tick::JointTick& x = a.joints[kJoint10];
    const tick::JointTick& y = b.joints[kJoint10];
    return a.tick + 1 == b.tick && b.state == safety::State::kTracking && x.velocity != 0.0 &&
           x.position == y.position && x.velocity == y.velocity && x.effort == y.effort;
  }

  const FaultRow& row_;
  sim_bus::SimBus& bus_;
  testing::LoopFaults& faults_;
  std::uint64_t watch_cycles_;
  std::uint64_t tracking_cycles_ = 0;
  runtime::TelemetryRecord last_{};
};

// ---------------------------------------------------------------------------------------------
// The separate DDS client of the test (its own participant on the row's domain).

class DdsClient {
 public:
  DdsClient(const app::DaemonConfig& c)
      : arm_(c.arm_id),
        participant_(dds::ParticipantOptions{static_cast<dds_domainid_t>(c.dds.domain_id),
                                             TROCAR_FAULTS_LOOPBACK_CONFIG}),
        trajectory_topic_(participant_),
        command_topic_(participant_),
        reply_topic_(participant_),
        status_topic_(participant_),
        arm_topic_(participant_),
        trajectory_writer_(participant_, trajectory_topic_, dds::trajectory_qos(arm_, lease(c))),
        command_writer_(participant_, command_topic_, dds::command_qos(arm_, lease(c))),
        reply_reader_(participant_, reply_topic_, dds::reply_qos(arm_)),
        status_reader_(participant_, status_topic_, dds::reply_qos(arm_)),
        arm_reader_(participant_, arm_topic_, dds::arm_status_qos(arm_)) {}

  [[nodiscard]] bool matched() const {
    return trajectory_writer_.publication_matched().current_count >= 1 &&
           command_writer_.publication_matched().current_count >= 1 &&
           reply_reader_.subscription_matched().current_count >= 1 &&
           status_reader_.subscription_matched().current_count >= 1 &&
           arm_reader_.subscription_matched().current_count >= 1;
  }

  bool command(const std::string& id, dds::CommandKind kind) {
    dds::CommandRequest r;
    r.request_id = id;
    r.kind = kind;
    dds::Sample<dds::CommandSample> s;
    dds::to_sample(arm_, r, *s);
    sent_commands.push_back(id);
    return command_writer_.write(*s) == DDS_RETCODE_OK;
  }

  bool trajectory(const std::string& id, const trajectory::JointTrajectory& t) {
    dds::TrajectoryRequest r{id, t};
    dds::Sample<dds::JointTrajectorySample> s;
    dds::to_sample(arm_, r, *s);
    return trajectory_writer_.write(*s) == DDS_RETCODE_OK;
  }

  /// Takes everything that arrived.
  void poll() {
    (void)reply_reader_.take([&](const dds::CommandReplySample& s, const dds_sample_info_t&) {
      auto r = dds::from_sample(s);
      if (r) replies[r.value().id].push_back(r.value());
    });
    (void)status_reader_.take([&](const dds::TrajectoryStatusSample& s, const dds_sample_info_t&) {
      auto r = dds::from_sample(s);
      if (r) statuses[r.value().id].push_back(r.value());
    });
    (void)arm_reader_.take([&](const dds::ArmStatusSample& s, const dds_sample_info_t&) {
      auto r = dds::from_sample(s);
      if (r) arm.push_back(r.value());
    });
  }

  /// Final outcomes (anything but ACCEPTED) the daemon published for trajectory `id`.
  [[nodiscard]] std::vector<dds::Reply> finals(const std::string& id) const {
    std::vector<dds::Reply> out;
    const auto it = statuses.find(id);
    if (it == statuses.end()) return out;
    for (const dds::Reply& r : it->second) {
      if (r.outcome != dds::Outcome::kAccepted) out.push_back(r);
    }
    return out;
  }
  [[nodiscard]] bool has_reply(const std::string& id) const {
    const auto it = replies.find(id);
    return it != replies.end() && !it->second.empty();
  }
  /// The first ArmStatus that carries a fault (nullopt: none did).
  [[nodiscard]] std::optional<dds::ArmState> first_fault_status() const {
    for (const dds::ArmState& a : arm) {
      if (!a.faults.empty()) return a;
    }
    return std::nullopt;
  }

  std::vector<std::string> sent_commands;
  std::map<std::string, std::vector<dds::Reply>> replies;
  std::map<std::string, std::vector<dds::Reply>> statuses;
  std::vector<dds::ArmState> arm;

 private:
  static std::chrono::nanoseconds lease(const app::DaemonConfig& c) {
    // The bridge's readers request client_lease_s; a writer must offer at most that.
    return std::chrono::nanoseconds(std::llround(c.dds.client_lease_s * 1e9));
  }

  std::string arm_;
  dds::Participant participant_;
  dds::Topic<dds::JointTrajectorySample> trajectory_topic_;
  dds::Topic<dds::CommandSample> command_topic_;
  dds::Topic<dds::CommandReplySample> reply_topic_;
  dds::Topic<dds::TrajectoryStatusSample> status_topic_;
  dds::Topic<dds::ArmStatusSample> arm_topic_;
  dds::Writer<dds::JointTrajectorySample> trajectory_writer_;
  dds::Writer<dds::CommandSample> command_writer_;
  dds::Reader<dds::CommandReplySample> reply_reader_;
  dds::Reader<dds::TrajectoryStatusSample> status_reader_;
  dds::Reader<dds::ArmStatusSample> arm_reader_;
};

/// A 3 s smooth motion of joints 10–11 well inside the soft limits (±1.2 rad): a raised cosine
/// from where the arm is by −0.4 and +0.3 rad, sampled every 0.1 s
/// with its velocities (cubic Hermite between samples). At the injection (≈ 0.2 s in) it is
/// moving, so a fault always interrupts a trajectory in flight.
trajectory::JointTrajectory smooth_motion(const std::vector<double>& start) {
  constexpr double kDuration = 3.0;
  const std::array<double, 2> travel{-0.4, 0.3};
  trajectory::JointTrajectory t;
  t.joint_names = {"joint_10", "joint_11"};
  for (int k = 1; k <= 30; ++k) {
    const double time = kDuration * k / 30.0;
    const double s = 0.5 * (1.0 - std::cos(std::numbers::pi * time / kDuration));
    const double ds =
        0.5 * std::numbers::pi / kDuration * std::sin(std::numbers::pi * time / kDuration);
    trajectory::TrajectoryPoint p;
    for (std::size_t j = 0; j < 2; ++j) {
      p.positions.push_back(start[j] + travel[j] * s);
      p.velocities.push_back(travel[j] * ds);
    }
    p.time_from_start = time;
    t.points.push_back(p);
  }
  return t;
}

// ---------------------------------------------------------------------------------------------
// The table.

constexpr std::uint32_t kStaleCycles = 10;  // > max_feedback_age_cycles (3) of the shipped config

const std::vector<FaultRow>& rows() {
  static const std::vector<FaultRow> table = {
      {"drive_fault", "SimBus::inject_drive_fault(joint_11, 0x2310) (as an EMCY would report)",
       nullptr, [](Target& t) { t.bus.inject_drive_fault(kJoint11, 0x2310); }, false,
       FaultCode::kDriveFault, Reaction::kSafeState, kJoint11, 1, 1 + 1, 2 + 1,
       "the supervisor checks every drive's state first in begin_cycle() of the tick that reads "
       "it; the other joint's drive reports disabled one tick after the disable request"},
      {"stale_feedback_1_cycle", "SimBus::inject_stale_feedback(joint_10, 1)", nullptr,
       [](Target& t) { t.bus.inject_stale_feedback(kJoint10, 1); }, false, FaultCode::kNone,
       Reaction::kRideThrough, -1, 1, 0, 0,
       "one repeated sample has age 1 ≤ max_feedback_age_cycles (3): tolerated by design"},
      {"stale_feedback_10_cycles", "SimBus::inject_stale_feedback(joint_10, 10)", nullptr,
       [](Target& t) { t.bus.inject_stale_feedback(kJoint10, kStaleCycles); }, false,
       FaultCode::kStaleFeedback, Reaction::kSafeState, kJoint10, 3 + 1, 3 + 1 + 1,
       // Torque is 0 from the fault tick on, but the frozen joint's drive state is the stale
       // sample's ("enabled") until fresh feedback returns, on the 11th tick.
       kStaleCycles + 1 + 1,
       "the sample's age grows by one per tick and the first age above max_feedback_age_cycles "
       "(3) trips: the 4th frozen tick; the drives' disabled state can only be confirmed once "
       "fresh feedback returns"},
      {"encoder_jump_one_turn",
       "SimBus::inject_encoder_offset(joint_11, +2π) (a lost motor revolution)", nullptr,
       [](Target& t) { t.bus.inject_encoder_offset(kJoint11, 2.0 * std::numbers::pi); }, false,
       FaultCode::kHardLimit, Reaction::kSafeState, kJoint11, 1, 1 + 1, 2 + 1,
       "the jumped reading (≈ 6.6 rad) is outside the hard limits [-1.5, 1.5]; begin_cycle() "
       "checks "
       "them on the tick that reads it, before end_cycle()'s following-error check (which would "
       "need 100 cycles); the first fault latches"},
      {"following_error",
       "SimBus::inject_encoder_offset(joint_10, -1.2); sim physics stepped once per tick",
       [](app::DaemonConfig& c) {
         // The loop servos the offset reading back toward the desired position at the torque
         // limit; the timeout is in cycles, so the physics must advance one period per cycle
         // (real_time would let a late tick move the joint further and shrink the error).
         c.sim.real_time = false;
       },
       [](Target& t) { t.bus.inject_encoder_offset(kJoint10, -1.2); }, false,
       FaultCode::kFollowingError, Reaction::kSafeState, kJoint10, 100 + 1, 100 + 1 + 1,
       100 + 2 + 1,
       "the reading stays inside the hard limits but |desired − measured| > window (0.3) for more "
       "than following_error_timeout_cycles (100)"},
      {"position_beyond_hard_limit",
       "SimBus::inject_encoder_offset(joint_10, hard_min − 0.05 − position): the reading just past "
       "the hard limit",
       nullptr,
       [](Target& t) {
         t.bus.inject_encoder_offset(kJoint10, -1.5 - 0.05 - t.last.joints[kJoint10].position);
       },
       false, FaultCode::kHardLimit, Reaction::kSafeState, kJoint10, 1, 1 + 1, 2 + 1,
       "a reading below hard_min_position (-1.5) trips in begin_cycle() of the tick that reads it"},
      {"nn_output_nan", "LoopFaults::nn_output_nan(joint_10): ω(3)_0 := NaN", nullptr,
       [](Target& t) { t.faults.nn_output_nan(kJoint10); }, false, FaultCode::kNone,
       Reaction::kPdFallback, kJoint10, 1, 1 + 1, 0,
       "the network's output check (eq 25) sees NaN, resets the network and freezes it; the joint "
       "runs on PD; nn_guard_is_fault is false in the shipped config: a warning, not a fault"},
      {"nn_output_nan_guard_is_fault",
       "LoopFaults::nn_output_nan(joint_10) with safety.nn_guard_is_fault: true",
       [](app::DaemonConfig& c) { c.safety.nn_guard_is_fault = true; },
       [](Target& t) { t.faults.nn_output_nan(kJoint10); }, false, FaultCode::kNnGuard,
       Reaction::kSafeState, kJoint10, 1, 1 + 1, 2 + 1,
       "with nn_guard_is_fault the same trip is a fault (end_cycle() of the same tick)"},
      {"poisoned_learning",
       "LoopFaults::poison_training(joint_10, 1e300, 50): ε·1e300 as training "
       "signal for 50 ticks",
       [](app::DaemonConfig& c) {
         // The guard's path needs the paper's law: with the shipped instrument-side law the
         // poisoned ε is cut to what the drive can deliver (anti-windup) and ω(3) is held in its
         // box (output_weight_limit), so every update stays finite and the network never trips.
         c.controller.deflection_compensation = false;
         c.controller.anti_windup = false;
         for (auto& j : c.controller.joints) j.drnn.output_weight_limit = 0.0;
       },
       [](Target& t) { t.faults.poison_training(kJoint10, 1e300, 50); }, false, FaultCode::kNone,
       Reaction::kPdFallback, kJoint10, 2, 2 + 1, 0,
       "the first poisoned step's forward pass ran on sane weights and its update is still "
       "finite (ω(3) ≈ 1e299); the second step's gradient overflows to a non-finite weight: the "
       "guard resets the network in that step (its output never reaches the torque), the joint "
       "runs on PD and learns no more; nn_guard_is_fault is false: no fault"},
      {"loop_stall_100ms", "LoopFaults::stall_once(100): one tick sleeps 100 ms", nullptr,
       [](Target& t) { t.faults.stall_once(100); }, false, FaultCode::kNone, Reaction::kRideThrough,
       -1, 1, 0, 0,
       "one stall is one overrun (missed periods are skipped, not replayed); the supervisor faults "
       "only on max_consecutive_overruns (50) in a row; a loop that stops ticking is the "
       "watchdog's (tests/runtime/trocard_process_test.cpp)"},
      {"consecutive_overruns",
       "LoopFaults::stall_once(10) re-armed every service cycle: every tick overruns",
       [](app::DaemonConfig& c) {
         // The shipped value (the sanitizer build raises it for the other rows only).
         c.safety.max_consecutive_overruns = 50;
       },
       [](Target& t) { t.faults.stall_once(10); }, true, FaultCode::kOverruns,
       // The first stalled tick's overrun is flagged to the next tick, so the 50th injected one
       // lands at +51; but a natural overrun of the tick just before the injection counts too
       // (measured once: +50), so no lower bound beyond +1; the count itself is checked below.
       Reaction::kSafeState, -1, 1,
       // One late re-arm (the service thread late by > 10 ms, a whole stalled cycle) restarts the
       // count:
       // room for one restart, then 50 more.
       2 * 50 + 1 + 1, 2 * 50 + 2 + 1,
       "every tick sleeps 10 ms after its work, so it ends after the next deadline: an overrun "
       "flagged to the next tick's begin_cycle(); the 50th in a row trips"},
  };
  return table;
}

// ---------------------------------------------------------------------------------------------

int domain_base() {
  // Away from the other suites: dds_test 10–189, integration/security 90–99, the demo 0.
  const char* forced = std::getenv("TROCAR_FAULTS_DOMAIN_BASE");
  return forced != nullptr ? std::atoi(forced) : 200;
}

class FaultMatrixTest : public ::testing::TestWithParam<std::size_t> {};

TEST_P(FaultMatrixTest, ReactsWithinBudgetReportsTheCodeOverDdsAndAnswersEverything) {
  const std::size_t index = GetParam();
  const FaultRow& row = rows()[index];
#ifdef TROCAR_SANITIZED
  if (row.expected == FaultCode::kOverruns) {
    GTEST_SKIP() << "the instrumented loop misses enough 1 ms periods by itself that the "
                    "shipped 50-in-a-row limit trips before any injection (measured); the plain "
                    "build runs this row";
  }
#endif
  const int domain = domain_base() + static_cast<int>(index);
  const std::string arm = "fm" + std::to_string(getpid()) + "-" + std::to_string(index);
  app::DaemonConfig config = base_config(domain, arm);
  if (row.configure) row.configure(config);
  ASSERT_TRUE(dds::is_loopback_only(dds::loopback_config_xml()));

  const auto service_owner = app::make_service(config);

  runtime::Service& service = *service_owner;
  auto* bus = dynamic_cast<sim_bus::SimBus*>(&service.bus());
  ASSERT_NE(bus, nullptr) << "the shipped sim config must give the sim backend";
  bridge::DdsBridge bridge(app::bridge_config(config));
  // Tolerated rows watch until the trajectory ends; fault rows a while past the budget.
  const std::uint64_t watch = std::max<std::uint64_t>(row.budget + 100, 300);
  testing::LoopFaults faults;
  service.loop().set_fault_injector(&faults);
  FaultProbe probe(row, *bus, faults, watch);
  service.add_client(&bridge);
  service.add_client(&probe);
  DdsClient client(config);
  // Where the arm starts (read before the RT thread exists, so without racing it).
  const std::vector<double> start{bus->plant().motor_position(kJoint10),
                                  bus->plant().motor_position(kJoint11)};

  int rc = -1;
  std::thread service_thread([&] {
    runtime::ServiceOptions options;
    options.duration_s = 20.0;  // a safety net: the assertions below fail first
    options.hold_timeout_s = 1.0;
    rc = service.run(options);
  });

  const std::string trajectory_id = "motion-" + std::to_string(index);
  std::string failure;
  const auto wait = [&](auto done, std::chrono::milliseconds timeout, const char* what) {
    const auto until = Clock::now() + timeout;
    while (!done()) {
      client.poll();
      if (Clock::now() > until) {
        failure = std::string("timed out waiting for ") + what;
        return false;
      }
      std::this_thread::sleep_for(2ms);
    }
    return true;
  };
  const bool ran = [&] {
    if (!wait([&] { return client.matched() && !client.arm.empty(); }, 10s, "DDS matching")) {
      return false;
    }
    client.command("enable-1", dds::CommandKind::kEnable);
    if (!wait([&] { return client.has_reply("enable-1"); }, 5s, "the enable reply")) return false;
    client.trajectory(trajectory_id, smooth_motion(start));
    if (!wait([&] { return probe.injected.load(); }, 5s, "the injection")) return false;
    const bool safe_row = row.reaction == Reaction::kSafeState;
    if (!wait([&] { return !client.finals(trajectory_id).empty() && probe.watched.load(); }, 8s,
              "the trajectory's final status and the watch window")) {
      return false;
    }
    if (safe_row) {
      // The fault is latched: a client's enable is refused (and answered) until a reset.
      if (!wait([&] { return client.first_fault_status().has_value(); }, 5s,
                "an ArmStatus with the fault")) {
        return false;
      }
      client.command("enable-2", dds::CommandKind::kEnable);
      if (!wait([&] { return client.has_reply("enable-2"); }, 5s, "the second enable's reply")) {
        return false;
      }
    }
    return true;
  }();
  probe.stop.store(true);
  service_thread.join();
  client.poll();
  ASSERT_TRUE(ran) << failure << " (row " << row.name << ")";
  EXPECT_EQ(rc, 0);

  // ---- (1) the reaction, in cycles
  const auto after = [&](std::uint64_t tick) -> long long {
    return tick != 0 ? static_cast<long long>(tick - probe.injected_tick) : -1LL;
  };
  const long long to_fault = after(probe.fault_tick);
  const long long to_safe = after(probe.safe_tick);
  const long long to_fallback = after(probe.fallback_tick);
  // For the budgets: counted from t1 (see the file comment).
  const long long handoff = static_cast<long long>(probe.injected_tick_after - probe.injected_tick);
  const auto within = [&](long long cycles, std::uint64_t budget) {
    return cycles - handoff <= static_cast<long long>(budget);
  };
  std::printf(
      "FAULT %s: expected %s, %s; injected at tick %llu; fault at %+lld cycles, safe at "
      "%+lld cycles, PD fallback at %+lld cycles (budgets %llu / %llu, handoff %lld); code "
      "%s; %s\n",
      row.name, safety::to_string(row.expected), to_string(row.reaction),
      static_cast<unsigned long long>(probe.injected_tick), to_fault, to_safe, to_fallback,
      static_cast<unsigned long long>(row.budget), static_cast<unsigned long long>(row.safe_budget),
      handoff, safety::to_string(probe.fault.code), probe.fault_text.c_str());
  RecordProperty("cycles_to_fault", std::to_string(to_fault));
  RecordProperty("cycles_to_safe_state", std::to_string(to_safe));
  RecordProperty("cycles_to_pd_fallback", std::to_string(to_fallback));
  SCOPED_TRACE(std::string(row.name) + ": " + row.why);

  EXPECT_EQ(probe.frozen_before, 0u) << "frozen samples before any injection";
  EXPECT_GT(probe.records_after, 0u);
  switch (row.reaction) {
    case Reaction::kSafeState:
      EXPECT_EQ(probe.fault.code, row.expected) << probe.fault_text;
      EXPECT_EQ(probe.fault.joint, row.joint) << probe.fault_text;
      ASSERT_GT(probe.fault_tick, 0u) << "no fault in the telemetry";
      EXPECT_GE(to_fault, static_cast<long long>(row.min_cycles));
      EXPECT_TRUE(within(to_fault, row.budget)) << to_fault << " cycles to the fault";
      ASSERT_GT(probe.safe_tick, 0u) << "never reached torque off with every drive off";
      EXPECT_GE(to_safe, to_fault);
      EXPECT_TRUE(within(to_safe, row.safe_budget)) << to_safe << " cycles to the safe state";
      EXPECT_EQ(probe.unsafe_after_safe, 0u) << "torque came back after the safe state";
      EXPECT_EQ(probe.final_state, safety::State::kFault) << "the fault must stay latched";
      break;
    case Reaction::kPdFallback:
      EXPECT_EQ(probe.fault.code, FaultCode::kNone) << probe.fault_text;
      EXPECT_EQ(probe.fault_tick, 0u);
      ASSERT_GT(probe.fallback_tick, 0u) << "the network never tripped";
      EXPECT_GE(to_fallback, static_cast<long long>(row.min_cycles));
      EXPECT_TRUE(within(to_fallback, row.budget)) << to_fallback << " cycles to the fallback";
      EXPECT_EQ(probe.fallback_joints, 1u << row.joint) << "only the poisoned joint falls back";
      EXPECT_EQ(probe.nn_fallback_mask, 1u << row.joint) << "status nn_fallback_mask";
      EXPECT_EQ(probe.fallback_with_nn_torque, 0u) << "a tripped network must output 0";
      // Bounded output: never beyond output_limit, whatever the weights did.
      EXPECT_LE(probe.max_abs_nn,
                config.controller.joints[static_cast<std::size_t>(row.joint)].drnn.output_limit);
      EXPECT_LE(probe.max_abs_torque, config.safety.joints[0].max_torque);
      break;
    case Reaction::kRideThrough:
      EXPECT_EQ(probe.fault.code, FaultCode::kNone) << probe.fault_text;
      EXPECT_EQ(probe.fault_tick, 0u);
      EXPECT_EQ(probe.fallback_tick, 0u);
      break;
  }

  // Row-specific evidence that the injection really happened (a tolerated row must not pass
  // because nothing was injected).
  const std::string name = row.name;
  if (name == "stale_feedback_1_cycle") {
    EXPECT_EQ(probe.frozen_after, 1u) << "exactly one frozen sample";
  }
  if (name == "stale_feedback_10_cycles") {
    // Ages 1, 2, 3 tracked on; age 4 is the tick that trips (counted as a fault tick).
    EXPECT_EQ(probe.frozen_after, config.safety.max_feedback_age_cycles) << "frozen samples";
  }
  if (name == "loop_stall_100ms") {
    // A lower bound only (a sleep lasts at least as long as asked), never a speed claim.
    EXPECT_GE(probe.max_gap_ns, 100'000'000) << "no 100 ms gap between consecutive ticks";
    ASSERT_GT(probe.gap_tick, 0u) << "no 100 ms gap; longest " << probe.max_gap_ns << " ns";
    EXPECT_TRUE(within(after(probe.gap_tick), 1 + 1))
        << "the stall came late: tick +" << after(probe.gap_tick);
    EXPECT_GE(service.loop().status().overruns, probe.overruns_before + 1);
    // The physics ran on under the held torque while the loop slept: the 20-period cap of a
    // write (SimBusConfig::real_time), i.e. 19 catch-up steps at that one write at least.
    if (config.sim.real_time) {
      EXPECT_GE(bus->catch_up_steps(), 19u);
    }
    std::printf(
        "FAULT %s: tick +%lld stalled %.1f ms; overruns %llu -> %llu; plant catch-up "
        "steps %llu\n",
        row.name, after(probe.gap_tick), static_cast<double>(probe.max_gap_ns) * 1e-6,
        static_cast<unsigned long long>(probe.overruns_before),
        static_cast<unsigned long long>(service.loop().status().overruns),
        static_cast<unsigned long long>(bus->catch_up_steps()));
  }
  if (name == "consecutive_overruns") {
    EXPECT_GE(service.loop().status().overruns, probe.overruns_before + 50);
    EXPECT_EQ(probe.fault.value, 50.0) << "overruns in a row at the trip";
    EXPECT_EQ(probe.fault.limit, 50.0) << "max_consecutive_overruns";
  }

  // ---- (2) the fault code as the separate DDS reader received it
  const std::optional<dds::ArmState> faulted = client.first_fault_status();
  if (row.reaction == Reaction::kSafeState) {
    ASSERT_TRUE(faulted.has_value()) << "no ArmStatus with a fault arrived over DDS";
    EXPECT_EQ(faulted->state, dds::SupervisorState::kFault);
    ASSERT_EQ(faulted->faults.size(), 1u);
    EXPECT_EQ(faulted->faults[0].code, static_cast<std::uint32_t>(row.expected))
        << faulted->faults[0].text;
    EXPECT_EQ(faulted->faults[0].text, probe.fault_text);
    if (row.joint >= 0) {
      EXPECT_EQ(faulted->faults[0].joint,
                config.joint_names()[static_cast<std::size_t>(row.joint)]);
    }
    std::printf("FAULT %s: over DDS: state %s, fault code %u (%s)\n", row.name,
                dds::to_string(faulted->state), faulted->faults[0].code,
                faulted->faults[0].text.c_str());
  } else {
    EXPECT_FALSE(faulted.has_value()) << faulted->faults[0].text;
    ASSERT_FALSE(client.arm.empty());
  }
  if (name == "loop_stall_100ms" || name == "consecutive_overruns") {
    ASSERT_FALSE(client.arm.empty());
    const std::uint64_t least = name == "consecutive_overruns" ? 50 : 1;
    EXPECT_GE(client.arm.back().overruns, probe.overruns_before + least) << "overruns over DDS";
  }

  // ---- (3) exactly one outcome for the trajectory in flight; every command answered
  EXPECT_EQ(probe.outcomes, 1) << "in-process outcomes";
  const std::vector<dds::Reply> finals = client.finals(trajectory_id);
  ASSERT_EQ(finals.size(), 1u) << "final TrajectoryStatus samples over DDS";
  if (row.reaction == Reaction::kSafeState) {
    EXPECT_EQ(finals[0].outcome, dds::Outcome::kAborted) << finals[0].reason_text;
  } else {
    EXPECT_EQ(finals[0].outcome, dds::Outcome::kSucceeded) << finals[0].reason_text;
  }
  std::printf("FAULT %s: trajectory outcome over DDS: %s (%s)\n", row.name,
              dds::to_string(finals[0].outcome), finals[0].reason_text.c_str());
  for (const std::string& id : client.sent_commands) {
    const auto it = client.replies.find(id);
    ASSERT_NE(it, client.replies.end()) << "no CommandReply for " << id;
    EXPECT_EQ(it->second.size(), 1u) << "CommandReplies for " << id;
  }
  ASSERT_TRUE(client.has_reply("enable-1"));
  EXPECT_EQ(client.replies["enable-1"][0].outcome, dds::Outcome::kSucceeded);
  if (row.reaction == Reaction::kSafeState) {
    ASSERT_TRUE(client.has_reply("enable-2"));
    EXPECT_EQ(client.replies["enable-2"][0].outcome, dds::Outcome::kRejected);
    EXPECT_EQ(client.replies["enable-2"][0].reason_code,
              bridge::reason_code(safety::Refusal::kFaultLatched))
        << client.replies["enable-2"][0].reason_text;
  }
  // In-process: the loop answered every command it was given (the client's and the controlled
  // stop's), sequences 1..n without a gap.
  std::vector<std::uint64_t> seqs = probe.reply_sequences;
  std::sort(seqs.begin(), seqs.end());
  ASSERT_FALSE(seqs.empty());
  for (std::size_t i = 0; i < seqs.size(); ++i) EXPECT_EQ(seqs[i], i + 1) << "reply sequences";
}

INSTANTIATE_TEST_SUITE_P(SimBackend, FaultMatrixTest,
                         ::testing::Range<std::size_t>(0, rows().size()),
                         [](const ::testing::TestParamInfo<std::size_t>& p) {
                           return std::string(rows()[p.param].name);
                         });

}  // namespace
}  // namespace trocar::faults
