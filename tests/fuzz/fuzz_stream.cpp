// Fuzz target: a console's stream (servo_jp / interpolate_jp) and move_jp — the non-RT gate
// (trocar::stream::StreamGate), the RT follower (StreamFollower) and the move planner, fed as the
// bridge feeds them (daemon/bridge/src/stream_port.cpp): samples through the gate and, accepted,
// into the follower's ring (unaccept() when it is full); the follower's events drained between
// ticks, releasing the owner with ended() on a refusal at the tick or an end.
//
// Input: one of two limit sets (the shipped arm's two joints, or three asymmetric ones) and the
// ring size, then a sequence of operations: samples of three consoles (servo or interpolate;
// sequence numbers, stamps, receipt times, names valid / unknown / duplicate / missing / extra,
// sizes, values near the console's hand, at the set point or anywhere incl. NaN / inf / huge,
// velocities and efforts present or not); raw JointServo and JointMove samples built field by
// field (unterminated strings, lengths beyond the bounds) through dds::from_sample() and then the
// gate, or plan_move() + trajectory::validate(); ticks with a fuzzed torque_on and jitter; end()
// (preempted, held); the set point a trajectory would move while no stream drives the arm.
//
// Invariants (abort on violation):
// 1. Every verdict of the gate and every wire refusal is ok or has a nonzero code and a text
//    starting with the code's stable name; the gate's counters add up (received = accepted +
//    refused); a sample of another console while one owns the stream is refused (not_owner).
// 2. An accepted sample: the console owns the stream, its kind is the input's, its sequence
//    number is above the console's last accepted one, every value is finite, positions within
//    the soft limits, given velocities within max_velocity, and its step from the previous
//    accepted sample of the stream is within max_velocity over the stamps' interval (> 0).
// 3. Every tick: the follower allocates nothing; without a stream (kIdle, kEnded) `desired` and
//    `feedforward` are untouched; with one, `desired` and `feedforward` are finite, positions
//    within the soft limits widened by one tick's step (max_velocity · period), and θd moves by
//    at most one tick's step from the set point the arm had the tick before (at a stream's start:
//    from this tick's set point) — neither servo's extrapolation nor interpolate's filter may
//    jump; a stream whose last sample was taken more than deadline_s ago is no longer active.
// 4. Every event has a known reason for its kind (started: none; refused: capture, not_enabled,
//    stream_ended; ended: preempted, held, deadline, replaced) and a stream number the gate gave.
// 5. A JointMove accepted by from_sample(): plan_move() gives one point at rest no sooner than
//    kMinMoveDuration, finite; a goal of distinct known joints within the soft limits from a set
//    point at rest passes trajectory::validate() (the planner keeps its own limits).

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include "fuzz_common.hpp"
#include "trocar/dds/convert.hpp"
#include "trocar/stream/follower.hpp"
#include "trocar/stream/gate.hpp"
#include "trocar/stream/move.hpp"
#include "trocar/testing/allocation_counter.hpp"
#include "trocar/trajectory/plan.hpp"

namespace trocar::fuzz {
namespace {

using stream::StreamEvent;
using stream::StreamInput;
using stream::StreamKind;
using stream::StreamReason;
using stream::StreamSample;
using stream::StreamTick;
using trajectory::JointLimits;
using trajectory::JointState;
using trajectory::TrajectoryLimits;

constexpr double kPeriod = 0.001;
constexpr std::int64_t kPeriodNs = 1'000'000;
constexpr std::int64_t kRealtimeMinusMonotonic = 1'764'000'000'000'000'000;
const char* const kConsoles[] = {"c0", "c1", "c2"};
constexpr std::size_t kConsoleCount = 3;

TrajectoryLimits limits_variant(std::uint8_t which) {
  TrajectoryLimits l;
  if (which % 2 == 0) {
    // daemon/app/config/trocard-sim.yaml: joints 10 and 11, ±1.2 rad, 10 rad/s, 500 rad/s².
    for (const char* name : {"joint_10", "joint_11"}) {
      JointLimits j;
      j.name = name;
      j.min_position = -1.2;
      j.max_position = 1.2;
      j.max_velocity = 10.0;
      j.max_acceleration = 500.0;
      l.joints.push_back(j);
    }
  } else {
    // Asymmetric and slow: a shoulder, an insertion axis in metres, a wrist.
    JointLimits a;
    a.name = "shoulder";
    a.min_position = -0.5;
    a.max_position = 2.0;
    a.max_velocity = 1.5;
    a.max_acceleration = 5.0;
    JointLimits b;
    b.name = "insertion";
    b.min_position = 0.0;
    b.max_position = 0.25;
    b.max_velocity = 0.1;
    b.max_acceleration = 1.0;
    JointLimits c;
    c.name = "wrist";
    c.min_position = -3.0;
    c.max_position = 3.0;
    c.max_velocity = 6.0;
    c.max_acceleration = 60.0;
    l.joints = {a, b, c};
  }
  l.max_points = 16;
  return l;
}

// ---------------------------------------------------------------------------------------------
// Wire samples, filled as fuzz_dds_sample.cpp fills them: buffers valid for what the converter may
// legitimately read (a sequence longer than its bound has bound + 1 elements), strings maybe
// unterminated.

struct Arena {
  std::vector<std::vector<double>> values;
  std::vector<std::vector<trocar_v1_JointName>> names;
};

template <std::size_t N>
void fill_string(FuzzedDataProvider& in, char (&dst)[N], const char* typical) {
  std::memset(dst, 0, N);
  switch (in.ConsumeIntegralInRange<int>(0, 7)) {
    case 0: {  // raw bytes over the whole array: maybe unterminated, maybe control characters
      const std::string raw = in.ConsumeBytesAsString(N);
      std::memcpy(dst, raw.data(), raw.size());
      break;
    }
    case 1: {
      const std::string text = in.ConsumeRandomLengthString(N - 1);
      std::memcpy(dst, text.data(), text.size());
      break;
    }
    case 2:
      break;
    default:
      std::memcpy(dst, typical, std::strlen(typical));
      break;
  }
}

std::uint32_t fuzz_length(FuzzedDataProvider& in, std::uint32_t typical, std::uint32_t bound) {
  switch (in.ConsumeIntegralInRange<int>(0, 15)) {
    case 0:
      return bound;
    case 1:
      return bound + 1;
    case 2:
      return in.ConsumeIntegral<std::uint32_t>();
    case 3:
      return in.ConsumeIntegralInRange<std::uint32_t>(0, typical + 1);
    default:
      return typical;
  }
}

template <class Seq, class T>
void fill_sequence(FuzzedDataProvider& in, Seq& seq, std::vector<std::vector<T>>& store,
                   std::uint32_t length, std::uint32_t bound) {
  seq._length = length;
  seq._maximum = in.ConsumeBool() ? length : in.ConsumeIntegral<std::uint32_t>();
  seq._release = false;
  if (length > 0 && in.ConsumeIntegralInRange<int>(0, 31) == 0) {
    seq._buffer = nullptr;
    return;
  }
  const std::size_t elements = length <= bound ? length : bound + 1;
  store.emplace_back(elements);
  seq._buffer = elements == 0 ? nullptr : store.back().data();
}

void fill_names(FuzzedDataProvider& in, trocar_v1_JointNames& seq, Arena& a,
                const TrajectoryLimits& l) {
  const auto n = static_cast<std::uint32_t>(l.joints.size());
  fill_sequence(in, seq, a.names, fuzz_length(in, n, dds::kMaxJoints), dds::kMaxJoints);
  if (seq._buffer == nullptr) return;
  const std::size_t elements = std::min<std::size_t>(seq._length, dds::kMaxJoints + 1);
  for (std::size_t j = 0; j < elements; ++j) {
    fill_string(in, seq._buffer[j], l.joints[j % l.joints.size()].name.c_str());
  }
}

/// Values near `near` (one per joint of the loop, by position in the sequence), or anything.
void fill_values(FuzzedDataProvider& in, trocar_v1_JointValues& seq, Arena& a, std::uint32_t length,
                 const std::vector<double>& near, double scale) {
  fill_sequence(in, seq, a.values, length, dds::kMaxJoints);
  if (seq._buffer == nullptr) return;
  const std::size_t elements = std::min<std::size_t>(length, dds::kMaxJoints + 1);
  for (std::size_t i = 0; i < elements; ++i) {
    const double base = i < near.size() ? near[i] : 0.0;
    seq._buffer[i] =
        in.ConsumeBool() ? base + 1e-3 * fuzz_in_range(in, -2.0, 2.0) : fuzz_double(in, scale);
  }
}

bool printable(const std::string& s, std::size_t bound) {
  if (s.empty() || s.size() > bound) return false;
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (c < 0x20 || c == 0x7f) return false;
  }
  return true;
}

void check_wire_refusal(const dds::Rejection& r) {
  TROCAR_FUZZ_CHECK(r.code != 0 && !r.text.empty(), "wire refusal without code or text");
  const std::string name = r.code >= 100
                               ? dds::to_string(static_cast<dds::WireReason>(r.code))
                               : trajectory::to_string(static_cast<trajectory::Reason>(r.code));
  TROCAR_FUZZ_CHECK(r.text.rfind(name + ": ", 0) == 0,
                    "wire refusal text '" + r.text + "' does not start with '" + name + "'");
}

// ---------------------------------------------------------------------------------------------
// The harness: one gate and one follower wired as the bridge and the control loop wire them.

/// TROCAR_FUZZ_VERBOSE=1: every sample, verdict, tick and event (to turn a crash into a test).
bool verbose() {
  static const bool on = [] {
    const char* v = std::getenv("TROCAR_FUZZ_VERBOSE");
    return v != nullptr && v[0] == '1';
  }();
  return on;
}

void print(const StreamInput& s, const stream::Verdict& v) {
  std::fprintf(stderr, "sample %s %s seq %llu stamp %lld received %lld names [",
               s.console_id.c_str(), stream::to_string(s.kind),
               static_cast<unsigned long long>(s.sequence), static_cast<long long>(s.stamp_ns),
               static_cast<long long>(s.received_ns));
  for (const auto& n : s.names) std::fprintf(stderr, " '%s'", n.c_str());
  std::fprintf(stderr, " ] p [");
  for (double x : s.position) std::fprintf(stderr, " %a", x);
  std::fprintf(stderr, " ] v [");
  for (double x : s.velocity) std::fprintf(stderr, " %a", x);
  std::fprintf(stderr, " ] e [");
  for (double x : s.effort) std::fprintf(stderr, " %a", x);
  std::fprintf(stderr, " ] -> %u %s\n", v.code, v.text.c_str());
}

bool known_reason(const StreamEvent& e) {
  switch (e.kind) {
    case StreamEvent::Kind::kStarted:
      return e.reason == StreamReason::kNone;
    case StreamEvent::Kind::kRefused:
      return e.reason == StreamReason::kCapture || e.reason == StreamReason::kVelocityCapture ||
             e.reason == StreamReason::kNotEnabled || e.reason == StreamReason::kStreamEnded;
    case StreamEvent::Kind::kEnded:
      return e.reason == StreamReason::kPreempted || e.reason == StreamReason::kHeld ||
             e.reason == StreamReason::kDeadline || e.reason == StreamReason::kReplaced;
  }
  return false;
}

class Harness {
 public:
  Harness(const TrajectoryLimits& limits, const stream::StreamConfig& config)
      : limits_(limits),
        config_(config),
        n_(limits.joints.size()),
        gate_(config, limits, kPeriod),
        follower_(config, limits, kPeriod),
        setpoint_(n_),
        theta_(n_),
        target_velocity_(n_, 0.0),
        desired_(n_),
        feedforward_(n_, 0.0) {
    for (auto& hand : hands_) hand.assign(n_, 0.0);
    for (std::size_t j = 0; j < n_; ++j) {
      const JointLimits& l = limits_.joints[j];
      setpoint_[j].position = std::clamp(0.0, l.min_position, l.max_position);
      theta_[j] = setpoint_[j];
    }
  }

  // One sample decoded from the input straight into a StreamInput.
  void sample(FuzzedDataProvider& in) {
    const std::size_t c = in.ConsumeIntegralInRange<std::size_t>(0, kConsoleCount - 1);
    StreamInput s;
    s.console_id = kConsoles[c];
    s.kind =
        in.ConsumeIntegralInRange<int>(0, 3) == 0 ? StreamKind::kInterpolate : StreamKind::kServo;
    switch (in.ConsumeIntegralInRange<int>(0, 7)) {
      case 0:
        s.sequence = in.ConsumeIntegral<std::uint64_t>();
        break;
      case 1:
        s.sequence = next_sequence_[c] - in.ConsumeIntegralInRange<std::uint64_t>(0, 2);
        break;
      default:
        s.sequence = next_sequence_[c] + in.ConsumeIntegralInRange<std::uint64_t>(0, 2);
        break;
    }
    // Stamps: mostly a little before now (a few ms of transport), sometimes stale, ahead of the
    // clock, equal to the previous one, or anything.
    switch (in.ConsumeIntegralInRange<int>(0, 15)) {
      case 0:
        s.stamp_ns = in.ConsumeIntegral<std::int64_t>();
        break;
      case 1:
        s.stamp_ns = now_ns_ - 1000 * in.ConsumeIntegralInRange<std::int64_t>(-8000, 80000);
        break;
      case 2:
        s.stamp_ns = last_stamp_[c];
        break;
      default:
        s.stamp_ns = now_ns_ - 10'000 * in.ConsumeIntegralInRange<std::int64_t>(0, 300);
        break;
    }
    s.received_ns = in.ConsumeIntegralInRange<int>(0, 15) == 0
                        ? now_ns_ + 1000 * in.ConsumeIntegralInRange<std::int64_t>(-2000, 2000)
                        : now_ns_;
    // Names: the arm's in some order, or one unknown, duplicated, missing or extra.
    std::vector<std::size_t> order(n_);
    for (std::size_t j = 0; j < n_; ++j) order[j] = j;
    for (std::size_t j = n_; j > 1; --j) {
      std::swap(order[j - 1], order[in.ConsumeIntegralInRange<std::size_t>(0, j - 1)]);
    }
    for (std::size_t k : order) s.names.push_back(limits_.joints[k].name);
    switch (in.ConsumeIntegralInRange<int>(0, 15)) {
      case 0:
        s.names[in.ConsumeIntegralInRange<std::size_t>(0, n_ - 1)] = in.ConsumeBool() ? "nope" : "";
        break;
      case 1:
        s.names[0] = s.names[n_ - 1];
        break;
      case 2:
        s.names.pop_back();
        break;
      case 3:
        s.names.push_back(limits_.joints[0].name);
        break;
      default:
        break;
    }
    // Values: near the console's hand (a step it can make, or a bit more), at the set point
    // (a stream's start), or anything.
    const std::uint8_t shape = in.ConsumeIntegral<std::uint8_t>();
    const double dt = std::max(
        1e-4, (static_cast<double>(s.stamp_ns) - static_cast<double>(last_stamp_[c])) * 1e-9);
    const std::size_t m = s.names.size();
    for (std::size_t k = 0; k < m; ++k) {
      const std::size_t j = k < n_ ? order[k] : 0;
      const JointLimits& l = limits_.joints[j];
      double p = 0.0;
      switch (shape & 0x03) {
        case 0:
          p = fuzz_double(in, std::max(std::abs(l.min_position), std::abs(l.max_position)));
          break;
        case 1:
          p = setpoint_[j].position + l.max_velocity * kPeriod * fuzz_in_range(in, -1.5, 1.5);
          break;
        default:
          p = hands_[c][j] + l.max_velocity * std::min(dt, 0.05) * fuzz_in_range(in, -1.1, 1.1);
          break;
      }
      s.position.push_back(p);
    }
    if ((shape & 0x04) && in.ConsumeIntegralInRange<int>(0, 15) == 0) s.position.pop_back();
    if (shape & 0x08) {  // velocities: of the step, or anything
      for (std::size_t k = 0; k < m; ++k) {
        const std::size_t j = k < n_ ? order[k] : 0;
        const JointLimits& l = limits_.joints[j];
        const double step = (s.position[std::min(k, s.position.size() - 1)] - hands_[c][j]) / dt;
        s.velocity.push_back((shape & 0x10) ? std::clamp(step, -l.max_velocity, l.max_velocity)
                                            : fuzz_double(in, l.max_velocity));
      }
      if ((shape & 0x20) && in.ConsumeIntegralInRange<int>(0, 7) == 0) s.velocity.pop_back();
    }
    if (shape & 0x40) {
      for (std::size_t k = 0; k < m; ++k) s.effort.push_back(fuzz_double(in, 2.0));
      if ((shape & 0x80) && in.ConsumeIntegralInRange<int>(0, 7) == 0) s.effort.pop_back();
    }
    judge(s, c);
  }

  // A JointServo sample from the wire, through from_sample() and then the gate.
  void wire_servo(FuzzedDataProvider& in) {
    Arena arena;
    dds::JointServoSample w;
    std::memset(&w, 0, sizeof w);
    const std::size_t c = in.ConsumeIntegralInRange<std::size_t>(0, kConsoleCount - 1);
    fill_string(in, w.arm_id, "arm0");
    fill_string(in, w.console_id, kConsoles[c]);
    w.sequence_number = in.ConsumeBool() ? next_sequence_[c] : in.ConsumeIntegral<std::uint64_t>();
    const std::int64_t stamp =
        in.ConsumeIntegralInRange<int>(0, 7) == 0
            ? in.ConsumeIntegral<std::int64_t>()
            : now_ns_ + kRealtimeMinusMonotonic - 10'000 * in.ConsumeIntegralInRange<int>(0, 300);
    w.stamp.sec = static_cast<std::int32_t>(stamp / 1'000'000'000);
    w.stamp.nanosec =
        in.ConsumeIntegralInRange<int>(0, 15) == 0
            ? in.ConsumeIntegral<std::uint32_t>()
            : static_cast<std::uint32_t>(((stamp % 1'000'000'000) + 1'000'000'000) % 1'000'000'000);
    fill_names(in, w.name, arena, limits_);
    std::vector<double> near(n_);
    for (std::size_t j = 0; j < n_; ++j) near[j] = setpoint_[j].position;
    const auto n = static_cast<std::uint32_t>(n_);
    fill_values(in, w.position, arena, fuzz_length(in, n, dds::kMaxJoints), near, 1.5);
    const std::vector<double> zero(n_, 0.0);
    fill_values(in, w.velocity, arena, in.ConsumeBool() ? 0 : fuzz_length(in, n, dds::kMaxJoints),
                zero, 2.0);
    fill_values(in, w.effort, arena, in.ConsumeBool() ? 0 : fuzz_length(in, n, dds::kMaxJoints),
                zero, 2.0);
    const StreamKind kind = in.ConsumeBool() ? StreamKind::kServo : StreamKind::kInterpolate;
    dds::IncomingOptions o;
    o.arm_id = "arm0";
    o.realtime_minus_monotonic_ns = kRealtimeMinusMonotonic;
    o.now_monotonic_ns = now_ns_;
    auto r = dds::from_sample(w, kind, o);
    if (!r.ok()) {
      check_wire_refusal(r.rejection());
      return;
    }
    const StreamInput& s = r.value();
    TROCAR_FUZZ_CHECK(printable(s.console_id, dds::kMaxIdLength), "bad console_id accepted");
    TROCAR_FUZZ_CHECK(s.kind == kind && s.sequence == w.sequence_number &&
                          s.received_ns == now_ns_ &&
                          s.stamp_ns == dds::to_ns(w.stamp) - kRealtimeMinusMonotonic,
                      "from_sample() changed the sample's identity or times");
    TROCAR_FUZZ_CHECK(s.names.size() == w.name._length && s.position.size() == w.position._length &&
                          s.velocity.size() == w.velocity._length &&
                          s.effort.size() == w.effort._length && s.names.size() <= dds::kMaxJoints,
                      "from_sample() changed the sizes");
    for (const auto& name : s.names) {
      TROCAR_FUZZ_CHECK(printable(name, dds::kMaxNameLength), "bad joint name accepted");
    }
    std::size_t console = kConsoleCount;
    for (std::size_t k = 0; k < kConsoleCount; ++k) {
      if (s.console_id == kConsoles[k]) console = k;
    }
    judge(s, console);
  }

  // A JointMove from the wire: from_sample(), plan_move() from the set point, validate().
  void wire_move(FuzzedDataProvider& in) {
    Arena arena;
    dds::JointMoveSample w;
    std::memset(&w, 0, sizeof w);
    fill_string(in, w.arm_id, "arm0");
    fill_string(in, w.move_id, "m-1");
    fill_names(in, w.name, arena, limits_);
    std::vector<double> near(n_);
    for (std::size_t j = 0; j < n_; ++j) {
      const JointLimits& l = limits_.joints[j];
      near[j] = l.min_position + (l.max_position - l.min_position) * fuzz_in_range(in, 0.0, 1.0);
    }
    fill_values(in, w.position, arena, fuzz_length(in, w.name._length, dds::kMaxJoints), near, 2.0);
    dds::IncomingOptions o;
    o.arm_id = "arm0";
    auto r = dds::from_sample(w, o);
    if (!r.ok()) {
      check_wire_refusal(r.rejection());
      return;
    }
    const stream::MoveGoal& goal = r.value().goal;
    TROCAR_FUZZ_CHECK(printable(r.value().move_id, dds::kMaxIdLength), "bad move_id accepted");
    TROCAR_FUZZ_CHECK(!goal.joint_names.empty() &&
                          goal.joint_names.size() == goal.positions.size() &&
                          goal.joint_names.size() <= dds::kMaxJoints,
                      "move with inconsistent sizes accepted");
    for (double p : goal.positions) TROCAR_FUZZ_CHECK(std::isfinite(p), "non-finite goal");
    const trajectory::JointTrajectory t = stream::plan_move(goal, setpoint_, limits_);
    TROCAR_FUZZ_CHECK(t.points.size() == 1 && t.joint_names == goal.joint_names,
                      "plan_move() did not give one point for the named joints");
    const trajectory::TrajectoryPoint& p = t.points[0];
    // A goal far outside the limits may give an infinite duration (refused by validate()).
    TROCAR_FUZZ_CHECK(p.time_from_start >= stream::kMinMoveDuration,
                      "move duration " + num(p.time_from_start));
    TROCAR_FUZZ_CHECK(p.velocities == std::vector<double>(goal.positions.size(), 0.0) &&
                          p.accelerations == std::vector<double>(goal.positions.size(), 0.0),
                      "a move does not end at rest");
    const trajectory::ValidationResult v = trajectory::validate(t, limits_, setpoint_);
    if (verbose()) {
      std::fprintf(stderr, "move of %zu joints in %a s -> %s\n", goal.joint_names.size(),
                   p.time_from_start, v.ok() ? "ok" : v.text.c_str());
    }
    TROCAR_FUZZ_CHECK(v.ok() || !v.text.empty(), "move refused without a text");
    // From rest, a goal of distinct known joints within the soft limits is always reachable.
    bool reachable = !follower_.active();
    for (std::size_t j = 0; j < n_; ++j) {
      reachable = reachable && setpoint_[j].velocity == 0.0 && setpoint_[j].acceleration == 0.0;
    }
    std::vector<bool> seen(n_, false);
    for (std::size_t c = 0; c < goal.joint_names.size() && reachable; ++c) {
      std::size_t j = 0;
      while (j < n_ && limits_.joints[j].name != goal.joint_names[c]) ++j;
      reachable = j < n_ && !seen[j] && goal.positions[c] >= limits_.joints[j].min_position &&
                  goal.positions[c] <= limits_.joints[j].max_position;
      if (j < n_) seen[j] = true;
    }
    TROCAR_FUZZ_CHECK(std::isfinite(p.time_from_start) || !v.ok(),
                      "a move of duration " + num(p.time_from_start) + " accepted");
    TROCAR_FUZZ_CHECK(!reachable || v.ok(),
                      "a move from rest to a goal within the soft limits was refused: " + v.text);
  }

  // A set-point velocity for a trajectory that drives the arm while no stream does.
  void drive(FuzzedDataProvider& in) {
    for (std::size_t j = 0; j < n_; ++j) {
      const double vmax = limits_.joints[j].max_velocity;
      target_velocity_[j] = in.ConsumeBool() ? 0.0 : vmax * fuzz_in_range(in, -1.0, 1.0);
    }
  }

  // The loop ends the stream (a trajectory took over, a hold, a stop).
  void end(FuzzedDataProvider& in) {
    follower_.end(in.ConsumeBool() ? StreamReason::kPreempted : StreamReason::kHeld, now_ns_);
    if (!follower_.active()) release();
  }

  // One control tick, `now` advanced by a period or by a jittered, late or stalled one.
  void tick(FuzzedDataProvider& in) {
    const std::uint8_t k = in.ConsumeIntegral<std::uint8_t>();
    std::int64_t step = kPeriodNs;
    if ((k & 0x07) == 0) step = 1000 * in.ConsumeIntegralInRange<std::int64_t>(0, 3000);
    if ((k & 0x3F) == 0x08) step = 1'000'000 * in.ConsumeIntegralInRange<std::int64_t>(2, 100);
    const bool torque_on = (k & 0xC0) != 0xC0;
    now_ns_ += step;
    const double periods = static_cast<double>(step) / static_cast<double>(kPeriodNs);
    if (!follower_.active()) advance_setpoint(static_cast<double>(step) * 1e-9);

    desired_ = theta_;  // what the loop has in desired_ before the stream writes it
    std::fill(feedforward_.begin(), feedforward_.end(), 0.0);
    const bool was_active = follower_.active();
    StreamTick t;
    std::uint64_t allocations = 0;
    {
      testing::ScopedAllocationCounter counter;
      t = follower_.update(now_ns_, setpoint_, torque_on, desired_, feedforward_);
      allocations = counter.count();
    }
    if (verbose()) {
      std::fprintf(stderr, "tick %lld torque %d -> %d θd0 %a (%.17g) v %a a %a\n",
                   static_cast<long long>(now_ns_), torque_on ? 1 : 0, static_cast<int>(t),
                   desired_[0].position, desired_[0].position, desired_[0].velocity,
                   desired_[0].acceleration);
    }
    TROCAR_FUZZ_CHECK(allocations == 0,
                      "StreamFollower::update() allocated " + std::to_string(allocations));
    const bool writes = t == StreamTick::kStarted || t == StreamTick::kFollowing;
    TROCAR_FUZZ_CHECK(writes == follower_.active(), "tick result and active() disagree");
    TROCAR_FUZZ_CHECK(t != StreamTick::kEnded || was_active, "a stream ended that was not active");
    if (!writes) {
      for (std::size_t j = 0; j < n_; ++j) {
        TROCAR_FUZZ_CHECK(same_bits(desired_[j].position, theta_[j].position) &&
                              same_bits(desired_[j].velocity, theta_[j].velocity) &&
                              same_bits(desired_[j].acceleration, theta_[j].acceleration) &&
                              feedforward_[j] == 0.0,
                          "the follower wrote desired without a stream");
      }
      if (t == StreamTick::kEnded) release();
      theta_ = setpoint_;
    } else {
      TROCAR_FUZZ_CHECK(torque_on, "a stream drives the arm with the torque off");
      // Every pushed sample was taken this tick (the ring holds at most what one tick takes).
      const auto last = pushed_received_.find(follower_.stream());
      TROCAR_FUZZ_CHECK(last != pushed_received_.end(), "an active stream that was never pushed");
      TROCAR_FUZZ_CHECK(now_ns_ - last->second <= deadline_ns(),
                        "a stream is active " + std::to_string(now_ns_ - last->second) +
                            " ns after its last sample (deadline " + std::to_string(deadline_ns()) +
                            " ns)");
      // At a start the stream takes over from this tick's set point, else from its own last θd.
      const std::vector<JointState>& from = t == StreamTick::kStarted ? setpoint_ : theta_;
      const double ticks = t == StreamTick::kStarted ? 1.0 : std::max(1.0, periods);
      for (std::size_t j = 0; j < n_; ++j) check_desired(j, from[j], ticks, t);
      theta_ = desired_;
      setpoint_ = desired_;  // the trajectory follower follows the stream (follow())
    }
    pushed_this_tick_.clear();
    drain();
  }

  [[nodiscard]] std::size_t joints() const noexcept { return n_; }

 private:
  [[nodiscard]] std::int64_t deadline_ns() const noexcept {
    return std::llround(config_.deadline_s * 1e9);
  }

  // The verdict on one input, as StreamPort::take() does it.
  void judge(const StreamInput& s, std::size_t console) {
    const std::string owner_before = gate_.owner();
    const std::uint32_t stream_before = gate_.stream();
    const bool torque_on = torque_on_for_gate_;
    StreamSample out;
    const stream::Verdict v = gate_.check(s, torque_on, out);
    if (verbose()) print(s, v);
    const stream::GateCounters& g = gate_.counters();
    TROCAR_FUZZ_CHECK(g.received == g.accepted + g.refused,
                      "gate counters: received " + std::to_string(g.received) + " != accepted " +
                          std::to_string(g.accepted) + " + refused " + std::to_string(g.refused));
    if (!v.ok()) {
      TROCAR_FUZZ_CHECK(v.code != 0 && !v.text.empty(), "gate refusal without code or text");
      const std::string name = v.code >= 120
                                   ? stream::to_string(static_cast<StreamReason>(v.code))
                                   : trajectory::to_string(static_cast<trajectory::Reason>(v.code));
      TROCAR_FUZZ_CHECK(name != "invalid" && v.text.rfind(name + ": ", 0) == 0,
                        "gate refusal " + std::to_string(v.code) + " text '" + v.text +
                            "' does not start with '" + name + "'");
      TROCAR_FUZZ_CHECK(gate_.owner() == owner_before && gate_.stream() == stream_before,
                        "a refused sample changed the owner");
      return;
    }
    TROCAR_FUZZ_CHECK(v.text.empty(), "accepted with a text: " + v.text);
    TROCAR_FUZZ_CHECK(
        owner_before.empty() || owner_before == s.console_id,
        "console '" + s.console_id + "' accepted while '" + owner_before + "' owns the stream");
    TROCAR_FUZZ_CHECK(gate_.owner() == s.console_id && out.stream == gate_.stream() &&
                          out.stream != 0 && out.kind == s.kind && out.sequence == s.sequence &&
                          out.stamp_ns == s.stamp_ns && out.received_ns == s.received_ns,
                      "accepted sample's identity");
    TROCAR_FUZZ_CHECK(torque_on, "sample accepted with the torque off");
    const auto seq = accepted_sequence_.find(s.console_id);
    TROCAR_FUZZ_CHECK(seq == accepted_sequence_.end() || s.sequence > seq->second,
                      "sequence_number " + std::to_string(s.sequence) + " accepted after " +
                          std::to_string(seq == accepted_sequence_.end() ? 0 : seq->second));
    accepted_sequence_[s.console_id] = s.sequence;
    TROCAR_FUZZ_CHECK(out.stream >= stream_before, "stream numbers went back");
    const double age =
        (static_cast<double>(s.received_ns) - static_cast<double>(s.stamp_ns)) * 1e-9;
    TROCAR_FUZZ_CHECK(age <= config_.max_age_s && -age <= config_.max_lead_s,
                      "a sample " + num(age) + " s old accepted");
    const bool same_stream = have_last_ && last_.stream == out.stream;
    for (std::size_t j = 0; j < n_; ++j) {
      const JointLimits& l = limits_.joints[j];
      const std::string at = "joint " + l.name + ": ";
      TROCAR_FUZZ_CHECK(std::isfinite(out.position[j]) && std::isfinite(out.velocity[j]) &&
                            std::isfinite(out.effort[j]) && std::isfinite(out.acceleration[j]),
                        at + "accepted sample not finite");
      TROCAR_FUZZ_CHECK(out.position[j] >= l.min_position && out.position[j] <= l.max_position,
                        at + "accepted position " + num(out.position[j]) + " outside the limits");
      if (!s.velocity.empty()) {
        TROCAR_FUZZ_CHECK(std::abs(out.velocity[j]) <= l.max_velocity,
                          at + "accepted velocity " + num(out.velocity[j]));
      }
      if (same_stream) {
        const double dt = static_cast<double>(out.stamp_ns - last_.stamp_ns) * 1e-9;
        TROCAR_FUZZ_CHECK(dt > 0.0, at + "accepted with a stamp " + num(dt) + " s after the last");
        const double step = std::abs(out.position[j] - last_.position[j]) / dt;
        TROCAR_FUZZ_CHECK(
            step <= l.max_velocity * (1.0 + 1e-6),
            at + "accepted step needs " + num(step) + " > max_velocity " + num(l.max_velocity));
      }
    }
    before_last_ = last_;
    have_before_last_ = have_last_;
    last_ = out;
    have_last_ = true;
    if (console < kConsoleCount) {
      next_sequence_[console] = s.sequence + 1;
      last_stamp_[console] = s.stamp_ns;
      for (std::size_t j = 0; j < n_; ++j) hands_[console][j] = out.position[j];
    }
    if (!follower_.push(out)) {  // StreamPort: the ring is full, the sample is dropped
      gate_.unaccept();
      last_ = before_last_;
      have_last_ = have_before_last_;
      have_before_last_ = false;
      return;
    }
    pushed_received_[out.stream] = out.received_ns;
    ++pushed_this_tick_[out.stream];
    max_pushed_stream_ = std::max(max_pushed_stream_, out.stream);
    if (pushed_received_.size() > 64) pushed_received_.erase(pushed_received_.begin());
  }

  // The follower's events, as StreamPort::drain() handles them.
  void drain() {
    StreamEvent e;
    while (follower_.poll_event(e)) {
      if (verbose()) {
        std::fprintf(stderr, "event %d stream %u seq %llu %s joint %d value %g limit %g\n",
                     static_cast<int>(e.kind), e.stream,
                     static_cast<unsigned long long>(e.sequence), stream::to_string(e.reason),
                     e.joint, e.value, e.limit);
      }
      TROCAR_FUZZ_CHECK(known_reason(e), std::string("event with reason ") +
                                             stream::to_string(e.reason) + " (" +
                                             std::to_string(static_cast<int>(e.kind)) + ")");
      TROCAR_FUZZ_CHECK(pushed_received_.count(e.stream) != 0 || e.stream <= max_pushed_stream_,
                        "event of stream " + std::to_string(e.stream) + ", never pushed");
      TROCAR_FUZZ_CHECK(e.time_ns <= now_ns_, "event from the future");
      if (e.kind == StreamEvent::Kind::kRefused && e.reason != StreamReason::kStreamEnded) {
        gate_.ended(e.stream);
      }
      if (e.kind == StreamEvent::Kind::kEnded) gate_.ended(e.stream);
    }
  }

  // θd of joint j this tick, written by the stream, against where the arm was (`from`).
  void check_desired(std::size_t j, const JointState& from, double ticks, StreamTick t) {
    const JointLimits& l = limits_.joints[j];
    const JointState& d = desired_[j];
    const std::string at = std::string(t == StreamTick::kStarted ? "start" : "follow") + " (" +
                           stream::to_string(follower_.kind()) + "), joint " + l.name + ": ";
    TROCAR_FUZZ_CHECK(std::isfinite(d.position) && std::isfinite(d.velocity) &&
                          std::isfinite(d.acceleration) && std::isfinite(feedforward_[j]),
                      at + "non-finite desired state");
    const double one_step = l.max_velocity * kPeriod;
    const double slack = 1e-9 * (1.0 + std::abs(d.position));
    const bool servo = follower_.kind() == StreamKind::kServo;
    TROCAR_FUZZ_FINDING(d.position >= l.min_position - one_step - slack &&
                            d.position <= l.max_position + one_step + slack,
                        servo ? "F13" : "F14",
                        at + "desired position " + num(d.position) + " outside the soft limits [" +
                            num(l.min_position) + ", " + num(l.max_position) + "] ± " +
                            num(one_step));
    const double jump = std::abs(d.position - from.position);
    TROCAR_FUZZ_FINDING(
        jump <= one_step * ticks * (1.0 + 1e-6) + slack,
        !servo ? "F12"
        // A start from one sample is F10's (fixed); with more samples of the
        // stream taken in the same tick, θd is the newest one's (F11).
        : t == StreamTick::kStarted && pushed_this_tick_[follower_.stream()] == 1 ? "F10"
                                                                                  : "F11",
        at + "θd moved " + num(jump) + " in " + num(ticks) + " tick(s) from " + num(from.position) +
            " to " + num(d.position) + "; one tick's step is " + num(one_step));
  }

  // The stream ended: the loop holds from its last desired state (the trajectory follower's
  // bounded deceleration).
  void release() {
    setpoint_ = theta_;
    std::fill(target_velocity_.begin(), target_velocity_.end(), 0.0);
  }

  // The set point without a stream: towards the target velocity within max_acceleration, inside
  // the soft limits (what a trajectory or the hold does; never checked here).
  void advance_setpoint(double h) {
    for (std::size_t j = 0; j < n_; ++j) {
      const JointLimits& l = limits_.joints[j];
      JointState& s = setpoint_[j];
      if (!std::isfinite(s.position) || !std::isfinite(s.velocity)) s = JointState{};
      const double dv = std::clamp(target_velocity_[j] - s.velocity, -l.max_acceleration * h,
                                   l.max_acceleration * h);
      s.velocity += dv;
      s.acceleration = h > 0.0 ? dv / h : 0.0;
      s.position += s.velocity * h;
      if (s.position < l.min_position || s.position > l.max_position) {
        s.position = std::clamp(s.position, l.min_position, l.max_position);
        s.velocity = 0.0;
        s.acceleration = 0.0;
        target_velocity_[j] = 0.0;
      }
    }
  }

 public:
  bool torque_on_for_gate_ = true;  // the arm's state as the service thread sees it

 private:
  TrajectoryLimits limits_;
  stream::StreamConfig config_;
  std::size_t n_;
  stream::StreamGate gate_;
  stream::StreamFollower follower_;
  std::vector<JointState> setpoint_;  // the trajectory follower's desired state this tick
  std::vector<JointState> theta_;     // θd the arm had at the last tick
  std::vector<double> target_velocity_;
  std::vector<JointState> desired_;
  std::vector<double> feedforward_;
  std::int64_t now_ns_ = 5'000'000'000;
  std::array<std::uint64_t, kConsoleCount> next_sequence_{1, 1, 1};
  std::array<std::int64_t, kConsoleCount> last_stamp_{};
  std::array<std::vector<double>, kConsoleCount> hands_;
  std::map<std::string, std::uint64_t> accepted_sequence_;
  // The last accepted samples the follower kept (the step invariant's reference).
  StreamSample last_;
  StreamSample before_last_;
  bool have_last_ = false;
  bool have_before_last_ = false;
  std::map<std::uint32_t, std::int64_t> pushed_received_;  // stream → its last pushed receipt
  std::map<std::uint32_t, int> pushed_this_tick_;          // stream → samples pushed since a tick
  std::uint32_t max_pushed_stream_ = 0;
};

void run(FuzzedDataProvider& in) {
  const std::uint8_t setup = in.ConsumeIntegral<std::uint8_t>();
  const TrajectoryLimits limits = limits_variant(setup);
  stream::StreamConfig config;  // the shipped section (trocard-sim.yaml)
  config.ring = (setup & 0x02) ? 4 : 64;
  if (setup & 0x04) config.interpolate_delay_s = 0.014;
  if (setup & 0x08) config.deadline_s = 0.005;
  Harness h(limits, config);
  for (int op = 0; op < 2000 && in.remaining_bytes() > 0; ++op) {
    switch (in.ConsumeIntegralInRange<int>(0, 15)) {
      case 0:
      case 1:
      case 2:
      case 3:
      case 4:
        h.sample(in);
        break;
      case 5:
        h.wire_servo(in);
        break;
      case 6:
        h.wire_move(in);
        break;
      case 7:
        h.drive(in);
        break;
      case 8:
        h.end(in);
        break;
      case 9:
        h.torque_on_for_gate_ = !h.torque_on_for_gate_;
        break;
      default:
        h.tick(in);
        break;
    }
  }
}

}  // namespace
}  // namespace trocar::fuzz

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  FuzzedDataProvider in(data, size);
  try {
    trocar::fuzz::run(in);
  } catch (const trocar::fuzz::KnownFinding&) {
    // An allowed open finding.
  }
  return 0;
}
