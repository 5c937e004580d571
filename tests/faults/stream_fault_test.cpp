// The fault matrix's stream rows: a console's stream (servo) through the real control loop, the
// shipped trocard-sim.yaml and its models on the sim backend, in simulated time (tick() driven by
// the test, one period of physics per tick), with the StreamGate in front and its events drained
// after every tick exactly as the DDS bridge's StreamPort does. Each row injects one stream fault
// and asserts its reaction in control cycles; docs/SAFETY.md ("Fault matrix, streams") has the
// table.
//
// Cycles count ticks: "from the last sample" counts from the first tick that applied it (its
// telemetry record carries its sequence number), "from the injection" as the fault matrix does,
// from ticks() just before the command or the injection (+1 is the very next tick). A stream
// drives the arm in a tick when that tick's record carries a sequence number; the first record
// without one is the first tick of the hold (or of the trajectory that took over).
//
// Every tick of every row is checked for a step of the set point: |Δθd| ≤ max_velocity·T and
// |Δθ̇d| ≤ max_acceleration·T per joint.

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "trocar/app/daemon_config.hpp"
#include "trocar/plant/plant.hpp"
#include "trocar/runtime/control_loop.hpp"
#include "trocar/sim_bus/sim_bus.hpp"
#include "trocar/stream/gate.hpp"
#include "trocar/stream/move.hpp"
#include "trocar/trajectory/polynomial.hpp"

namespace trocar::faults {
namespace {

using stream::StreamEvent;
using stream::StreamReason;

constexpr std::size_t kJoints = 2;
using Vec = std::array<double, kJoints>;

/// The shipped sim config in simulated time.
app::DaemonConfig shipped() {
  app::DaemonConfig c = app::load_daemon_config(TROCAR_FAULTS_SIM_CONFIG);
  c.dds.enabled = false;
  c.rt.heap_prefault_bytes = 1 << 20;
  c.sim.real_time = false;
  return c;
}

bool torque_on(safety::State s) {
  return s == safety::State::kEnabled || s == safety::State::kTracking;
}

/// The console's hand, relative to where the stream starts, at `t` s of stream time: joint 10
/// speeds up smoothly (1 − cos over 50 ms, peak 125 rad/s² at 4 rad/s) to `speed` and cruises,
/// joint 11 the mirror image at half the speed.
Vec cruise(double t, double speed) {
  constexpr double kRamp = 0.05;
  const double s = t < kRamp ? speed * 0.5 * (t - kRamp / M_PI * std::sin(M_PI * t / kRamp))
                             : speed * (0.5 * kRamp + (t - kRamp));
  return {s, -0.5 * s};
}

/// One telemetry record, the fields the rows judge.
struct Tick {
  std::uint64_t tick = 0;
  std::int64_t time_ns = 0;
  safety::State state = safety::State::kDisabled;
  std::uint64_t sequence = 0;  ///< the stream sample this tick applied (0: none)
  std::uint64_t trajectory = 0;
  Vec p{}, v{}, a{}, torque{};
  bool drives_off = false;  ///< every drive reports disabled or fault
};

/// The daemon's loop, the gate before it, and a console; everything the rows need.
class Rig {
 public:
  Rig()
      : config_(shipped()),
        bus_(config_.sim),
        models_(app::make_models(config_)),
        loop_(config_, bus_, models_->model, models_->link_model),
        gate_(config_.stream, config_.trajectory, config_.period_s) {
    bus_.configure();
    bus_.activate();
    run(5);
    loop_.send_command(safety::Command::kEnable);
    run(20);
    EXPECT_EQ(loop_.status().state, safety::State::kEnabled);
    origin_ = last().p;
  }

  /// `n` ticks; each one's telemetry recorded and checked for a step, then the stream's events
  /// drained the way the bridge does (the gate learns which streams ended).
  void run(long n = 1) {
    for (long k = 0; k < n; ++k) {
      loop_.tick(now_, 0, false);
      now_ += period_ns();
      runtime::TelemetryRecord r;
      while (loop_.poll_telemetry(r)) record(r);
      drain();
    }
  }

  /// The console's sample for the coming tick (stamped half a period before it, taken a quarter
  /// period before it unless `received_offset_ns` says otherwise: relative to the tick's instant).
  stream::StreamInput sample(const std::string& console, std::uint64_t seq, const Vec& p,
                             std::int64_t received_offset_ns) const {
    stream::StreamInput in;
    in.console_id = console;
    in.sequence = seq;
    in.stamp_ns = now_ - period_ns() / 2;
    in.received_ns = now_ + received_offset_ns;
    in.names = {"joint_10", "joint_11"};
    in.position = {p[0], p[1]};
    return in;
  }
  stream::StreamInput sample(const std::string& console, std::uint64_t seq, const Vec& p) const {
    return sample(console, seq, p, -period_ns() / 4);
  }

  /// The gate (with the arm's state as the bridge reads it), then the loop's ring.
  stream::Verdict send(const stream::StreamInput& in) {
    stream::StreamSample s;
    stream::Verdict v = gate_.check(in, torque_on(loop_.status().state), s);
    if (v.ok() && !loop_.push_stream(s)) {
      gate_.unaccept();
      ADD_FAILURE() << "the loop's stream ring is full";
    }
    if (!v.ok()) ++refused_;
    return v;
  }

  /// The console streams `n` samples of cruise() at `speed` (relative to `base`) from stream
  /// time index `k0`, one per tick; returns the next index. Every sample must pass the gate.
  int stream_for(int k0, int n, const Vec& base, double speed, const std::string& console = "c",
                 stream::StreamKind kind = stream::StreamKind::kServo) {
    for (int k = k0; k < k0 + n; ++k) {
      const Vec h = cruise(k * 1e-3, speed);
      stream::StreamInput in = sample(console, next_seq_++, {base[0] + h[0], base[1] + h[1]});
      in.kind = kind;
      const stream::Verdict v = send(in);
      EXPECT_TRUE(v.ok()) << v.text;
      run();
    }
    return k0 + n;
  }

  [[nodiscard]] std::int64_t period_ns() const { return loop_.period_ns(); }
  [[nodiscard]] const Tick& last() const { return ticks_.back(); }
  /// The first recorded tick at or after `from` for which `pred` holds (nullptr: none).
  const Tick* first(std::uint64_t from, const std::function<bool(const Tick&)>& pred) const {
    for (const Tick& t : ticks_) {
      if (t.tick >= from && pred(t)) return &t;
    }
    return nullptr;
  }
  const Tick& at(std::uint64_t tick) const { return ticks_.at(tick - ticks_.front().tick); }

  app::DaemonConfig config_;
  sim_bus::SimBus bus_;
  std::unique_ptr<runtime::LoopModels> models_;
  runtime::ControlLoop loop_;
  stream::StreamGate gate_;
  std::int64_t now_ = 1'000'000'000;
  std::vector<Tick> ticks_;
  std::vector<StreamEvent> events_;
  std::uint64_t next_seq_ = 1;
  std::uint64_t refused_ = 0;  ///< by the gate
  Vec origin_{};
  double max_dp_ = 0.0;  ///< largest |Δθd| per tick, in ticks at max_velocity
  double max_dv_ = 0.0;  ///< largest |Δθ̇d| per tick, in ticks at max_acceleration
  std::uint64_t max_dp_tick_ = 0;
  std::uint64_t max_dv_tick_ = 0;

 private:
  void record(const runtime::TelemetryRecord& r) {
    Tick t;
    t.tick = r.tick;
    t.time_ns = r.time_ns;
    t.state = r.state;
    t.sequence = r.stream_sequence;
    t.trajectory = r.trajectory_id;
    t.drives_off = true;
    for (std::size_t j = 0; j < kJoints; ++j) {
      const tick::JointTick& jt = r.joints[j];
      t.p[j] = jt.desired_position;
      t.v[j] = jt.desired_velocity;
      t.a[j] = jt.desired_acceleration;
      t.torque[j] = jt.torque;
      t.drives_off = t.drives_off && (jt.drive_state == hal::DriveState::kDisabled ||
                                      jt.drive_state == hal::DriveState::kFault);
    }
    if (!ticks_.empty() && ticks_.back().tick + 1 == t.tick) {
      for (std::size_t j = 0; j < kJoints; ++j) {
        const trajectory::JointLimits& l = config_.trajectory.joints[j];
        const double dp = std::abs(t.p[j] - ticks_.back().p[j]) / (l.max_velocity * 1e-3);
        const double dv = std::abs(t.v[j] - ticks_.back().v[j]) / (l.max_acceleration * 1e-3);
        if (dp > max_dp_) {
          max_dp_ = dp;
          max_dp_tick_ = t.tick;
        }
        if (dv > max_dv_) {
          max_dv_ = dv;
          max_dv_tick_ = t.tick;
        }
      }
    }
    ticks_.push_back(t);
  }
  // As bridge::StreamPort::drain(): an ended stream, or one refused at its first sample (not a
  // late sample of an ended one), releases its console's ownership.
  void drain() {
    StreamEvent e;
    while (loop_.poll_stream_event(e)) {
      if (e.kind == StreamEvent::Kind::kEnded ||
          (e.kind == StreamEvent::Kind::kRefused && e.reason != StreamReason::kStreamEnded)) {
        gate_.ended(e.stream);
      }
      events_.push_back(e);
    }
  }
};

long long cycles(std::uint64_t from, const Tick* t) {
  return t != nullptr ? static_cast<long long>(t->tick) - static_cast<long long>(from) : -1;
}

const Tick* ended_after(const Rig& rig, std::uint64_t from) {
  return rig.first(from + 1, [](const Tick& t) { return t.sequence == 0; });
}
const Tick* at_rest_after(const Rig& rig, std::uint64_t from) {
  // The hold ramp ends at a velocity of a few ulp, not at an exact 0.
  return rig.first(from + 1, [](const Tick& t) {
    return std::abs(t.v[0]) < 1e-9 && std::abs(t.v[1]) < 1e-9 && std::abs(t.a[0]) < 1e-9 &&
           std::abs(t.a[1]) < 1e-9;
  });
}
int count(const Rig& rig, StreamEvent::Kind kind, StreamReason reason) {
  return static_cast<int>(std::count_if(rig.events_.begin(), rig.events_.end(), [&](auto& e) {
    return e.kind == kind && e.reason == reason;
  }));
}

constexpr double kSpeed = 4.0;  // rad/s of joint 10 while cruising (joint 11: 2)

// ---------------------------------------------------------------------------------------------
// The stream goes quiet (the console killed, the network cut).

TEST(StreamFaultTest, QuietStreamHoldsAtMostDeadlinePlusOnePeriodAfterItsLastSampleAndComesToRest) {
  // When the last sample was taken, relative to the instant of the first tick that applies it:
  // just after the tick before, in between, just before, at it, and after it (the service thread
  // took it between the tick's deadline and its late wake-up).
  const std::int64_t T = 1'000'000;
  const std::int64_t offsets[] = {-T + 1, -T / 2, -T / 4, -1, 0, T / 2};
  for (const std::int64_t offset : offsets) {
    SCOPED_TRACE("received " + std::to_string(offset) + " ns from the tick");
    Rig rig;
    const int k = rig.stream_for(0, 150, rig.origin_, kSpeed);
    // The last sample, taken at `offset`.
    const Vec h = cruise(k * 1e-3, kSpeed);
    ASSERT_TRUE(rig.send(rig.sample("c", rig.next_seq_++,
                                    {rig.origin_[0] + h[0], rig.origin_[1] + h[1]}, offset))
                    .ok());
    const std::int64_t received = rig.now_ + offset;
    rig.run(100);
    const std::uint64_t last_seq = rig.next_seq_ - 1;
    const Tick* applied = rig.first(0, [&](const Tick& t) { return t.sequence == last_seq; });
    ASSERT_NE(applied, nullptr);
    const Tick* hold = ended_after(rig, applied->tick);
    ASSERT_NE(hold, nullptr);
    const Tick* rest = at_rest_after(rig, hold->tick);
    ASSERT_NE(rest, nullptr);
    const long long to_hold = cycles(applied->tick, hold);
    const long long to_rest = cycles(applied->tick, rest);
    const double deadline_cycles = rig.config_.stream.deadline_s / rig.config_.period_s;
    // The stream ends on the first tick more than deadline_s after the sample was taken.
    EXPECT_EQ(to_hold, offset < 0 ? 20 : 21) << "cycles from the last sample to the hold";
    EXPECT_LE(to_hold, std::llround(deadline_cycles) + 1);
    EXPECT_GT(hold->time_ns - received, std::llround(rig.config_.stream.deadline_s * 1e9));
    EXPECT_LE(hold->time_ns - received, std::llround(rig.config_.stream.deadline_s * 1e9) + T);
    // The stream's last tick extrapolated the last sample at its velocity; the hold brakes from
    // there within max_acceleration, along the trajectory follower's hold ramp (stop()).
    const Tick& before = rig.at(hold->tick - 1);
    const double v = std::max(std::abs(before.v[0]), std::abs(before.v[1]));
    double ramp_s = 0.0;
    for (std::size_t j = 0; j < kJoints; ++j) {
      ramp_s = std::max(ramp_s, trajectory::stop({before.p[j], before.v[j], before.a[j]},
                                                 rig.config_.trajectory.joints[j].max_acceleration)
                                    .duration);
    }
    EXPECT_LE(to_rest - to_hold, std::llround(std::ceil(ramp_s * 1e3)) + 1);
    ASSERT_EQ(count(rig, StreamEvent::Kind::kEnded, StreamReason::kDeadline), 1);
    EXPECT_EQ(rig.events_.back().time_ns - rig.events_.back().last_received_ns,
              hold->time_ns - received);
    EXPECT_EQ(rig.loop_.status().state, safety::State::kEnabled);
    EXPECT_LE(rig.max_dp_, 1.0) << "tick " << rig.max_dp_tick_;
    EXPECT_LE(rig.max_dv_, 1.0) << "tick " << rig.max_dv_tick_;
    std::printf(
        "STREAM quiet (received %+lld ns): hold at +%lld cycles (%.3f ms after the sample was "
        "taken), at rest at +%lld; θd moved %.4f rad past the last sample; from %.2f rad/s\n",
        static_cast<long long>(offset), to_hold,
        static_cast<double>(hold->time_ns - received) * 1e-6, to_rest,
        rest->p[0] - (rig.origin_[0] + h[0]), v);
  }
}

TEST(StreamFaultTest, QuietInterpolateStreamHoldsAtTheSameCycleAsServo) {
  Rig rig;
  rig.stream_for(0, 150, rig.origin_, kSpeed, "c", stream::StreamKind::kInterpolate);
  const std::uint64_t last_seq = rig.next_seq_ - 1;
  const std::uint64_t taken = rig.last().tick;  // the tick that took the last sample
  rig.run(100);
  // interpolate plays each sample interpolate_delay_s after its stamp: the last one's first tick
  // is the one whose playback reaches it.
  const Tick* applied = rig.first(0, [&](const Tick& t) { return t.sequence == last_seq; });
  ASSERT_NE(applied, nullptr);
  const Tick* hold = ended_after(rig, applied->tick);
  ASSERT_NE(hold, nullptr);
  // Played at its stamp + interpolate_delay_s (stamped half a period before the tick that took
  // it); the deadline runs from its receipt (a quarter period before that tick), as for servo.
  EXPECT_EQ(cycles(taken, applied),
            std::llround(rig.config_.stream.interpolate_delay_s / rig.config_.period_s));
  EXPECT_EQ(cycles(taken, hold), 20) << "cycles from the tick that took the last sample";
  EXPECT_EQ(count(rig, StreamEvent::Kind::kEnded, StreamReason::kDeadline), 1);
  EXPECT_NE(at_rest_after(rig, hold->tick), nullptr);
  EXPECT_LE(rig.max_dp_, 1.0) << "tick " << rig.max_dp_tick_;
  EXPECT_LE(rig.max_dv_, 1.0) << "tick " << rig.max_dv_tick_;
  std::printf(
      "STREAM quiet interpolate: hold at +%lld cycles from the tick that took the last "
      "sample (played %lld cycles later); at rest at +%lld\n",
      cycles(taken, hold), cycles(taken, applied), cycles(taken, at_rest_after(rig, hold->tick)));
}

TEST(StreamFaultTest, ConsoleSendingOnlyRefusedSamplesHoldsAtTheDeadlineOfItsLastGoodOne) {
  Rig rig;
  const int k = rig.stream_for(0, 150, rig.origin_, kSpeed);
  const std::uint64_t last_good = rig.next_seq_ - 1;
  for (int i = 0; i < 60; ++i) {
    const Vec h = cruise((k + i) * 1e-3, kSpeed);
    stream::StreamInput in =
        rig.sample("c", rig.next_seq_++, {rig.origin_[0] + h[0], rig.origin_[1] + h[1]});
    in.position[1] = std::numeric_limits<double>::quiet_NaN();
    EXPECT_EQ(rig.send(in).code, static_cast<std::uint16_t>(trajectory::Reason::kNonFinite));
    rig.run();
  }
  const Tick* applied = rig.first(0, [&](const Tick& t) { return t.sequence == last_good; });
  ASSERT_NE(applied, nullptr);
  const Tick* hold = ended_after(rig, applied->tick);
  EXPECT_EQ(cycles(applied->tick, hold), 20) << "refused samples do not keep a stream alive";
  EXPECT_EQ(count(rig, StreamEvent::Kind::kEnded, StreamReason::kDeadline), 1);
  EXPECT_EQ(rig.refused_, 60u);
  EXPECT_LE(rig.max_dp_, 1.0);
  EXPECT_LE(rig.max_dv_, 1.0);
  std::printf("STREAM only refused samples after the last good one: hold at +%lld cycles\n",
              cycles(applied->tick, hold));
}

// ---------------------------------------------------------------------------------------------
// Bad samples in a good stream: each refused, the arm follows the good stream as if the bad
// ones had never been sent (θd bit-identical to a twin rig that got the good stream only).

struct BadSampleRow {
  const char* name;
  /// Turns the good sample of the tick into the bad one sent before it.
  std::function<void(stream::StreamInput&, const Rig&)> corrupt;
  std::uint16_t code;
};

std::uint16_t code(StreamReason r) { return stream::reason_code(r); }
std::uint16_t code(trajectory::Reason r) { return static_cast<std::uint16_t>(r); }

const std::vector<BadSampleRow>& bad_rows() {
  static const std::vector<BadSampleRow> rows = {
      {"velocity_step", [](stream::StreamInput& in, const Rig&) { in.position[0] += 0.05; },
       code(StreamReason::kVelocityStep)},
      {"acceleration_step", [](stream::StreamInput& in, const Rig&) { in.position[0] += 0.005; },
       code(StreamReason::kAccelerationStep)},
      {"nan_position",
       [](stream::StreamInput& in, const Rig&) {
         in.position[1] = std::numeric_limits<double>::quiet_NaN();
       },
       code(trajectory::Reason::kNonFinite)},
      {"infinite_effort",
       [](stream::StreamInput& in, const Rig&) {
         in.effort = {0.0, std::numeric_limits<double>::infinity()};
       },
       code(trajectory::Reason::kNonFinite)},
      {"beyond_soft_limit", [](stream::StreamInput& in, const Rig&) { in.position[0] = 1.25; },
       code(trajectory::Reason::kPositionLimit)},
      {"unknown_joint", [](stream::StreamInput& in, const Rig&) { in.names[1] = "joint_12"; },
       code(trajectory::Reason::kUnknownJoint)},
      {"missing_joint",
       [](stream::StreamInput& in, const Rig&) {
         in.names.pop_back();
         in.position.pop_back();
       },
       code(StreamReason::kWrongJoints)},
      {"stale_stamp",
       [](stream::StreamInput& in, const Rig& r) {
         in.stamp_ns -= std::llround(r.config_.stream.max_age_s * 1e9) + 1'000'000;
       },
       code(StreamReason::kStale)},
      {"stamp_ahead",
       [](stream::StreamInput& in, const Rig& r) {
         in.stamp_ns = in.received_ns + std::llround(r.config_.stream.max_lead_s * 1e9) + 1'000'000;
       },
       code(StreamReason::kStale)},
      {"replayed_sequence", [](stream::StreamInput& in, const Rig&) { in.sequence -= 1; },
       code(StreamReason::kOutOfSequence)},
      {"second_console",
       [](stream::StreamInput& in, const Rig& r) {
         // At the arm's set point (a first sample it would capture, were the arm's stream free).
         in.console_id = "console-b";
         in.sequence = 1000 + in.sequence;
         in.position = {r.last().p[0], r.last().p[1]};
       },
       code(StreamReason::kNotOwner)},
  };
  return rows;
}

class StreamBadSampleTest : public ::testing::TestWithParam<std::size_t> {};

TEST_P(StreamBadSampleTest, IsRefusedEveryTimeAndTheArmFollowsTheGoodStreamUnchanged) {
  const BadSampleRow& row = bad_rows()[GetParam()];
  Rig good;
  Rig bad;
  constexpr int kBefore = 150;
  constexpr int kBadTicks = 100;  // a bad sample before the good one in each of these ticks
  constexpr int kAfter = 50;
  int refused = 0;
  std::string text;
  // 2 rad/s: the 0.3 s of the row stay far enough inside the soft limits that the stream could
  // always stop there (StreamGate refuses a sample it could not stop from).
  constexpr double kRowSpeed = 2.0;
  for (int k = 0; k < kBefore + kBadTicks + kAfter; ++k) {
    const Vec h = cruise(k * 1e-3, kRowSpeed);
    const Vec p{good.origin_[0] + h[0], good.origin_[1] + h[1]};
    const std::uint64_t seq = static_cast<std::uint64_t>(k + 1);
    if (k >= kBefore && k < kBefore + kBadTicks) {
      stream::StreamInput in = bad.sample("c", seq, p);
      row.corrupt(in, bad);
      const stream::Verdict v = bad.send(in);
      EXPECT_EQ(v.code, row.code) << v.text;
      if (v.code == row.code) ++refused;
      text = v.text;
    }
    ASSERT_TRUE(good.send(good.sample("c", seq, p)).ok());
    ASSERT_TRUE(bad.send(bad.sample("c", seq, p)).ok());
    good.run();
    bad.run();
  }
  EXPECT_EQ(refused, kBadTicks);
  // No effect in any tick: the set point and the torque are those of the good stream alone.
  ASSERT_EQ(good.ticks_.size(), bad.ticks_.size());
  int differing = 0;
  for (std::size_t i = 0; i < good.ticks_.size(); ++i) {
    const Tick& g = good.ticks_[i];
    const Tick& b = bad.ticks_[i];
    if (g.p != b.p || g.v != b.v || g.a != b.a || g.torque != b.torque ||
        g.sequence != b.sequence) {
      ++differing;
    }
  }
  EXPECT_EQ(differing, 0) << "ticks in which the bad samples changed θd, θ̇d, θ̈d or the torque";
  EXPECT_EQ(bad.loop_.status().state, safety::State::kTracking);
  EXPECT_TRUE(bad.loop_.status().streaming);
  EXPECT_EQ(bad.last().sequence, static_cast<std::uint64_t>(kBefore + kBadTicks + kAfter));
  EXPECT_EQ(bad.gate_.owner(), "c");
  EXPECT_TRUE(bad.events_.size() == 1 && bad.events_[0].kind == StreamEvent::Kind::kStarted)
      << "the good stream ran on, started once, never ended";
  if (std::string(row.name) == "second_console") {
    // Both are told: the refusal names the console refused and the one owning the stream.
    EXPECT_NE(text.find("'console-b'"), std::string::npos) << text;
    EXPECT_NE(text.find("'c'"), std::string::npos) << text;
  }
  EXPECT_LE(bad.max_dp_, 1.0);
  EXPECT_LE(bad.max_dv_, 1.0);
  std::printf("STREAM bad sample %s: %d of %d refused (code %u: %s); %d ticks with an effect\n",
              row.name, refused, kBadTicks, row.code, text.c_str(), differing);
}

INSTANTIATE_TEST_SUITE_P(Servo, StreamBadSampleTest,
                         ::testing::Range<std::size_t>(0, bad_rows().size()),
                         [](const ::testing::TestParamInfo<std::size_t>& p) {
                           return std::string(bad_rows()[p.param].name);
                         });

// ---------------------------------------------------------------------------------------------
// Capture: a stream whose first sample is away from the set point.

TEST(StreamFaultTest, FirstSampleBeyondTheCaptureToleranceIsRefusedAndTheSetPointStays) {
  Rig rig;
  const double tolerance = rig.config_.stream.capture_tolerance;
  const Tick before = rig.last();
  const std::uint64_t from = before.tick;
  // The console's hand 10 % beyond the tolerance on joint 11, at rest, for 100 samples.
  for (int k = 0; k < 100; ++k) {
    ASSERT_TRUE(rig.send(rig.sample("c", rig.next_seq_++,
                                    {rig.origin_[0], rig.origin_[1] - 1.1 * tolerance}))
                    .ok())
        << "the gate cannot know the set point; the tick refuses";
    rig.run();
  }
  EXPECT_EQ(count(rig, StreamEvent::Kind::kRefused, StreamReason::kCapture), 100)
      << "each sample a new stream (the refusal releases the console), each refused";
  ASSERT_FALSE(rig.events_.empty());
  EXPECT_EQ(rig.events_[0].joint, 1);
  EXPECT_NEAR(rig.events_[0].value, 1.1 * tolerance, 1e-12);
  EXPECT_EQ(rig.events_[0].limit, tolerance);
  int moved = 0;
  for (const Tick& t : rig.ticks_) {
    if (t.tick > from && (t.p != before.p || t.v != before.v || t.sequence != 0)) ++moved;
  }
  EXPECT_EQ(moved, 0) << "ticks in which the set point moved";
  EXPECT_FALSE(rig.loop_.status().streaming);
  // Within the tolerance: taken, the set point moves by at most that.
  ASSERT_TRUE(
      rig.send(rig.sample("c", rig.next_seq_++, {rig.origin_[0], rig.origin_[1] - 0.9 * tolerance}))
          .ok());
  rig.run();
  EXPECT_EQ(count(rig, StreamEvent::Kind::kStarted, StreamReason::kNone), 1);
  EXPECT_NEAR(rig.last().p[1], rig.origin_[1] - 0.9 * tolerance, 1e-12);
  EXPECT_LE(rig.max_dp_, 1.0);
  EXPECT_LE(rig.max_dv_, 1.0);
  std::printf("STREAM capture: 100 of 100 first samples %.4f rad away refused, 0 ticks moved\n",
              1.1 * tolerance);
}

// ---------------------------------------------------------------------------------------------
// The operator or the supervisor stops the arm while it follows a stream.

struct StopRow {
  const char* name;
  std::function<void(Rig&)> inject;
  bool torque_off;        ///< the reaction turns the torque off (else: a hold, braking)
  safety::State after;    ///< the state it leaves
  StreamReason reason;    ///< why the stream ended
  long long hold_budget;  ///< cycles from the injection to the stream's end
  /// Samples the console sends from the injection on, one per tick: a console streams on through
  /// a stop that turns the torque off; after a hold or cancel it stops (its sample of the
  /// injection's tick still in flight), and then starts a new stream at the set point (a console
  /// streaming on through a hold: StreamSafetyTest below).
  int later_samples;
};

const std::vector<StopRow>& stop_rows() {
  static const std::vector<StopRow> rows = {
      {"hold", [](Rig& r) { r.loop_.send_command(safety::Command::kHold); }, false,
       safety::State::kEnabled, StreamReason::kHeld, 1, 1},
      {"cancel", [](Rig& r) { r.loop_.send_command(safety::Command::kCancel); }, false,
       safety::State::kEnabled, StreamReason::kHeld, 1, 1},
      {"disable", [](Rig& r) { r.loop_.send_command(safety::Command::kDisable); }, true,
       safety::State::kDisabled, StreamReason::kHeld, 1, 100},
      {"estop", [](Rig& r) { r.loop_.send_command(safety::Command::kEstop); }, true,
       safety::State::kEstop, StreamReason::kHeld, 1, 100},
      {"drive_fault", [](Rig& r) { r.bus_.inject_drive_fault(1, 0x2310); }, true,
       safety::State::kFault, StreamReason::kHeld, 1, 100},
  };
  return rows;
}

class StreamStopTest : public ::testing::TestWithParam<std::size_t> {};

TEST_P(StreamStopTest, EndsTheStreamWithinOneCycleAndRefusesTheConsolesLaterSamples) {
  const StopRow& row = stop_rows()[GetParam()];
  Rig rig;
  int k = rig.stream_for(0, 150, rig.origin_, kSpeed);
  ASSERT_TRUE(rig.loop_.status().streaming);
  const std::uint64_t injected = rig.loop_.ticks();
  row.inject(rig);
  // None of the console's later samples may reach the arm.
  const std::uint64_t first_after = rig.next_seq_;
  std::vector<std::uint16_t> verdicts;
  for (int i = 0; i < row.later_samples; ++i, ++k) {
    const Vec h = cruise(k * 1e-3, kSpeed);
    verdicts.push_back(
        rig.send(rig.sample("c", rig.next_seq_++, {rig.origin_[0] + h[0], rig.origin_[1] + h[1]}))
            .code);
    rig.run();
  }
  rig.run(100);
  const Tick* ended = ended_after(rig, injected);
  ASSERT_NE(ended, nullptr);
  const long long to_end = cycles(injected, ended);
  EXPECT_LE(to_end, row.hold_budget) << "cycles from the injection to the stream's end";
  const Tick* off = rig.first(
      injected + 1, [](const Tick& t) { return t.torque[0] == 0.0 && t.torque[1] == 0.0; });
  const Tick* safe = rig.first(injected + 1, [](const Tick& t) {
    return t.torque[0] == 0.0 && t.torque[1] == 0.0 && t.drives_off;
  });
  const Tick* rest = at_rest_after(rig, injected);
  if (row.torque_off) {
    ASSERT_NE(off, nullptr);
    EXPECT_LE(cycles(injected, off), 1) << "cycles to torque off";
  }
  EXPECT_EQ(rig.loop_.status().state, row.after);
  EXPECT_EQ(count(rig, StreamEvent::Kind::kEnded, row.reason), 1);
  // Not one later sample applied, and each one refused: by the gate (the arm's torque off), or
  // at the tick (a sample of the ended stream, or a new stream away from the braked set point).
  int applied = 0;
  for (const Tick& t : rig.ticks_) {
    if (t.tick > injected && t.sequence >= first_after) ++applied;
  }
  const int gate_refused = static_cast<int>(
      std::count_if(verdicts.begin(), verdicts.end(), [](std::uint16_t c) { return c != 0; }));
  const int tick_refused = count(rig, StreamEvent::Kind::kRefused, StreamReason::kStreamEnded) +
                           count(rig, StreamEvent::Kind::kRefused, StreamReason::kCapture) +
                           count(rig, StreamEvent::Kind::kRefused, StreamReason::kNotEnabled);
  EXPECT_EQ(applied, 0) << "later samples the arm followed";
  EXPECT_EQ(count(rig, StreamEvent::Kind::kStarted, StreamReason::kNone), 1)
      << "a later sample started a new stream";
  EXPECT_EQ(gate_refused + tick_refused, row.later_samples);
  EXPECT_LE(rig.max_dp_, 1.0) << "tick " << rig.max_dp_tick_;
  EXPECT_LE(rig.max_dv_, 1.0) << "tick " << rig.max_dv_tick_;
  std::printf(
      "STREAM %s while streaming at %.1f rad/s: stream ended at +%lld, torque off at %+lld, safe "
      "at %+lld, at rest at %+lld cycles; later samples: %d refused by the gate, %d at the tick, "
      "%d applied\n",
      row.name, kSpeed, to_end, cycles(injected, off), cycles(injected, safe),
      cycles(injected, rest), gate_refused, tick_refused, applied);
  if (row.torque_off) return;
  // Held and at rest: a new stream at the set point starts, without a step.
  ASSERT_NE(rest, nullptr);
  rig.stream_for(0, 100, rig.last().p, 1.0);
  EXPECT_EQ(count(rig, StreamEvent::Kind::kStarted, StreamReason::kNone), 2);
  EXPECT_TRUE(rig.loop_.status().streaming);
  EXPECT_LE(rig.max_dp_, 1.0) << "tick " << rig.max_dp_tick_;
  EXPECT_LE(rig.max_dv_, 1.0) << "tick " << rig.max_dv_tick_;
}

INSTANTIATE_TEST_SUITE_P(Servo, StreamStopTest,
                         ::testing::Range<std::size_t>(0, stop_rows().size()),
                         [](const ::testing::TestParamInfo<std::size_t>& p) {
                           return std::string(stop_rows()[p.param].name);
                         });

// ---------------------------------------------------------------------------------------------
// A trajectory or a move arriving while the arm follows a moving stream.

TEST(StreamFaultTest, TrajectoryArrivingWhileStreamingTakesOverInTheTickItActivatesWithoutAStep) {
  Rig rig;
  rig.stream_for(0, 150, rig.origin_, kSpeed);
  trajectory::JointTrajectory tr;
  tr.joint_names = {"joint_10", "joint_11"};
  tr.points.push_back({{0.8, -0.4}, {}, {}, 0.5});
  const std::uint64_t submitted = rig.loop_.ticks();
  const trajectory::SubmitResult r = rig.loop_.submit(tr);
  ASSERT_TRUE(r.accepted) << r.text;
  rig.run(700);
  const Tick* took = rig.first(submitted + 1, [&](const Tick& t) { return t.trajectory == r.id; });
  ASSERT_NE(took, nullptr);
  EXPECT_EQ(cycles(submitted, took), 1) << "cycles from the submit to the trajectory's first tick";
  EXPECT_EQ(took->sequence, 0u) << "the stream ended in the tick the trajectory activated";
  EXPECT_NE(rig.at(took->tick - 1).sequence, 0u);
  EXPECT_EQ(count(rig, StreamEvent::Kind::kEnded, StreamReason::kPreempted), 1);
  trajectory::Outcome o;
  ASSERT_TRUE(rig.loop_.poll_outcome(o));
  EXPECT_EQ(o.kind, trajectory::OutcomeKind::kSucceeded) << rig.loop_.describe(o);
  EXPECT_LE(rig.max_dp_, 1.0) << "tick " << rig.max_dp_tick_;
  EXPECT_LE(rig.max_dv_, 1.0) << "tick " << rig.max_dv_tick_;
  std::printf(
      "STREAM trajectory while streaming at %.1f rad/s: takes over at +%lld; max |Δθd| %.3f, "
      "|Δθ̇d| %.3f of the per-tick limits\n",
      kSpeed, cycles(submitted, took), rig.max_dp_, rig.max_dv_);
}

TEST(StreamFaultTest, MoveArrivingWhileStreamingTakesOverInTheTickItActivatesWithoutAStep) {
  Rig rig;
  rig.stream_for(0, 150, rig.origin_, kSpeed);
  stream::MoveGoal goal{{"joint_10", "joint_11"}, {0.9, -0.45}};
  const trajectory::JointTrajectory mv = stream::plan_move(
      goal, trajectory::stitch_origin(rig.loop_.desired_snapshot()), rig.config_.trajectory);
  const std::uint64_t submitted = rig.loop_.ticks();
  const trajectory::SubmitResult r = rig.loop_.submit(mv);
  ASSERT_TRUE(r.accepted) << r.text;
  rig.run(static_cast<long>(std::ceil(mv.points[0].time_from_start * 1e3)) + 300);
  const Tick* took = rig.first(submitted + 1, [&](const Tick& t) { return t.trajectory == r.id; });
  ASSERT_NE(took, nullptr);
  EXPECT_EQ(cycles(submitted, took), 1);
  EXPECT_EQ(took->sequence, 0u);
  EXPECT_NE(rig.at(took->tick - 1).sequence, 0u);
  EXPECT_EQ(count(rig, StreamEvent::Kind::kEnded, StreamReason::kPreempted), 1);
  trajectory::Outcome o;
  ASSERT_TRUE(rig.loop_.poll_outcome(o));
  EXPECT_EQ(o.kind, trajectory::OutcomeKind::kSucceeded) << rig.loop_.describe(o);
  EXPECT_NEAR(rig.last().p[0], 0.9, 1e-9);
  EXPECT_LE(rig.max_dp_, 1.0) << "tick " << rig.max_dp_tick_;
  EXPECT_LE(rig.max_dv_, 1.0) << "tick " << rig.max_dv_tick_;
  std::printf(
      "STREAM move while streaming at %.1f rad/s: takes over at +%lld (a %.3f s move); max "
      "|Δθd| %.3f, |Δθ̇d| %.3f of the per-tick limits\n",
      kSpeed, cycles(submitted, took), mv.points[0].time_from_start, rig.max_dp_, rig.max_dv_);
}

// ---------------------------------------------------------------------------------------------
// What these rows found, and the daemon now guarantees (docs/SAFETY.md, "Fault matrix, streams":
// found failing, then fixed: the capture and acceleration checks see a stream's first velocity,
// a quiet servo stream coasts at constant velocity, and the gate refuses a sample the set point
// could not stop from inside the soft limits).

// A servo stream's first sample has velocity 0 unless the console gives one, and nothing checks
// it against the set point's velocity (the capture check compares positions only), nor the
// second sample's velocity against the first's (the gate's acceleration check starts at the
// third): a console that streams on through a hold is captured again by the braking set point
// (2 mrad) in the next tick, θ̇d stepping from the ramp's velocity to 0 and back to the hand's.
TEST(StreamSafetyTest, ConsoleStreamingOnThroughAHoldRestartsWithoutAVelocityStep) {
  Rig rig;
  int k = rig.stream_for(0, 150, rig.origin_, kSpeed);
  const std::uint64_t injected = rig.loop_.ticks();
  rig.loop_.send_command(safety::Command::kHold);
  for (int i = 0; i < 50; ++i, ++k) {
    const Vec h = cruise(k * 1e-3, kSpeed);
    (void)rig.send(
        rig.sample("c", rig.next_seq_++, {rig.origin_[0] + h[0], rig.origin_[1] + h[1]}));
    rig.run();
  }
  const Tick* restarted = rig.first(injected + 2, [](const Tick& t) { return t.sequence != 0; });
  std::printf(
      "STREAM hold, console streaming on: a new stream at %+lld cycles; max "
      "|Δθ̇d| %.2f × max_acceleration·T at tick %+lld\n",
      cycles(injected, restarted), rig.max_dv_,
      static_cast<long long>(rig.max_dv_tick_) - static_cast<long long>(injected));
  EXPECT_LE(rig.max_dv_, 1.0) << "tick " << rig.max_dv_tick_;
}

// The same at a resting set point: a hand already moving when its stream starts (its first
// sample within the capture tolerance) makes θ̇d step from 0 to the hand's velocity.
TEST(StreamSafetyTest, StreamStartingWithAMovingHandAtARestingSetPointStepsNoVelocity) {
  Rig rig;
  // The hand passes the set point at kSpeed: its first sample is on it. The gate refuses the
  // second (from the first's velocity, 0, to kSpeed in one sample is far above max_acceleration),
  // and every later one measured from the first: the stream holds the first sample and ends.
  int refused = 0;
  for (int k = 0; k < 50; ++k) {
    const double d = kSpeed * k * 1e-3;
    const stream::Verdict v =
        rig.send(rig.sample("c", rig.next_seq_++, {rig.origin_[0] + d, rig.origin_[1] - 0.5 * d}));
    if (!v.ok()) {
      EXPECT_EQ(v.code, code(StreamReason::kAccelerationStep)) << v.text;
      ++refused;
    }
    rig.run();
  }
  // Refused by the gate until the stream's deadline ends it (it follows only the first sample);
  // then each sample is a new stream's first, refused at the tick (capture: the hand has moved).
  EXPECT_GE(refused, 19);
  std::printf(
      "STREAM a stream starting with the hand at %.1f rad/s: max |Δθ̇d| %.2f × "
      "max_acceleration·T\n",
      kSpeed, rig.max_dv_);
  EXPECT_LE(rig.max_dv_, 1.0) << "tick " << rig.max_dv_tick_;
}

// servo extrapolates the last sample with its velocity and acceleration for up to deadline_s:
// quiet while accelerating, θ̇d = v + a·t passes max_velocity (and |Δθd| per tick max_velocity·T).
TEST(StreamSafetyTest, QuietStreamWhileAcceleratingNeverExtrapolatesPastMaxVelocity) {
  Rig rig;
  constexpr double kAccel = 450.0;  // within max_acceleration (500)
  double v = 0.0;
  for (int k = 0; k < 20; ++k) {  // from rest to 9 rad/s (within max_velocity, 10)
    const double t = k * 1e-3;
    v = kAccel * t;
    ASSERT_TRUE(rig.send(rig.sample("c", rig.next_seq_++,
                                    {rig.origin_[0] + 0.5 * kAccel * t * t, rig.origin_[1]}))
                    .ok());
    rig.run();
  }
  rig.run(60);
  double v_max = 0.0;
  for (const Tick& t : rig.ticks_) v_max = std::max(v_max, std::abs(t.v[0]));
  std::printf(
      "STREAM quiet at %.2f rad/s accelerating at %.0f rad/s²: θ̇d up to %.2f "
      "rad/s (max_velocity %.1f), |Δθd| up to %.2f × max_velocity·T\n",
      v, kAccel, v_max, rig.config_.trajectory.joints[0].max_velocity, rig.max_dp_);
  EXPECT_LE(v_max, rig.config_.trajectory.joints[0].max_velocity * (1.0 + 1e-12));
  EXPECT_LE(rig.max_dp_, 1.0 + 1e-9) << "tick " << rig.max_dp_tick_;  // at max_velocity exactly
}

// Quiet while moving fast toward a soft limit: θd runs on at the stream's velocity for the
// deadline, then brakes, past the soft limit (the gate keeps every sample inside it).
TEST(StreamSafetyTest, QuietStreamNearTheSoftLimitKeepsTheSetPointInsideIt) {
  Rig rig;
  constexpr double kFast = 9.5;
  const double soft_max = rig.config_.trajectory.joints[0].max_position;
  // The gate refuses every sample from which the set point, coasting for the deadline and then
  // braking, would leave the soft limits: the stream's last accepted sample is one it can stop
  // from, and the rest are refused (position_limit).
  int k = 0;
  int refused = 0;
  double last = 0.0;
  while (rig.origin_[0] + cruise((k + 1) * 1e-3, kFast)[0] <= soft_max - 0.005) {
    const Vec h = cruise(k * 1e-3, kFast);
    const stream::Verdict v =
        rig.send(rig.sample("c", rig.next_seq_++, {rig.origin_[0] + h[0], rig.origin_[1] + h[1]}));
    if (v.ok()) {
      last = rig.origin_[0] + h[0];
    } else {
      EXPECT_EQ(v.code, code(trajectory::Reason::kPositionLimit)) << v.text;
      ++refused;
    }
    rig.run();
    ++k;
  }
  EXPECT_GT(refused, 0);
  rig.run(200);
  double p_max = 0.0;
  for (const Tick& t : rig.ticks_) p_max = std::max(p_max, t.p[0]);
  std::printf(
      "STREAM quiet at %.1f rad/s, last sample %.4f rad: θd up to %.4f rad (soft "
      "limit %.2f, hard %.2f); state %s, fault %s\n",
      kFast, last, p_max, soft_max, rig.config_.safety.joints[0].max_position,
      safety::to_string(rig.loop_.status().state),
      rig.loop_.describe(rig.loop_.status().fault).c_str());
  EXPECT_LE(p_max, soft_max);
  EXPECT_EQ(rig.loop_.status().state, safety::State::kEnabled);
}

}  // namespace
}  // namespace trocar::faults
