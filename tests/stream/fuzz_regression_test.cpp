// What fuzz_stream (tests/fuzz/fuzz_stream.cpp) found in the gate and the follower, one test per
// finding, written against the public API (tests/fuzz/README.md, "Findings"). A finding still
// open is DISABLED_ (the suite stays green) and listed in tests/fuzz/findings/OPEN (the fuzzer
// tolerates it); its test states the behaviour the fix must give. Run them with
// stream_test --gtest_filter='StreamFuzzRegression*' --gtest_also_run_disabled_tests

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "stream_test_support.hpp"
#include "trocar/stream/follower.hpp"
#include "trocar/stream/gate.hpp"

namespace trocar::stream {
namespace {

using test::kPeriod;
using test::kPeriodNs;
using trajectory::JointState;

constexpr double kStep = 2.0 * kPeriod;  // one tick's step at max_velocity (2 rad/s)

// A gate and a follower wired as the bridge wires them, on the two test joints (±1 rad, 2 rad/s,
// 20 rad/s², unless a test changes them), and the largest per-tick change of θd and the extreme
// θd of joint 0 while the stream drives the arm.
class StreamFuzzRegressionTest : public ::testing::Test {
 protected:
  explicit StreamFuzzRegressionTest(double max_acceleration = 20.0)
      : limits_(limits(max_acceleration)),
        gate_(config_, limits_, kPeriod),
        follower_(config_, limits_, kPeriod) {}

  static trajectory::TrajectoryLimits limits(double max_acceleration) {
    trajectory::TrajectoryLimits l = test::two_joint_limits();
    for (auto& j : l.joints) j.max_acceleration = max_acceleration;
    return l;
  }

  // The gate's verdict; accepted samples go to the follower.
  Verdict send(const StreamInput& in) {
    StreamSample s;
    Verdict v = gate_.check(in, true, s);
    if (v.ok()) {
      EXPECT_TRUE(follower_.push(s));
    }
    return v;
  }
  // One tick at now_; θd of joint 0 tracked while the stream writes it.
  StreamTick tick() {
    const double before = theta_[0].position;
    const StreamTick t = follower_.update(now_, setpoint_, true, desired_, feedforward_);
    if (t == StreamTick::kStarted || t == StreamTick::kFollowing) {
      max_step_ = std::max(max_step_, std::abs(desired_[0].position - before));
      max_position_ = std::max(max_position_, desired_[0].position);
      theta_ = desired_;
      setpoint_ = desired_;
    }
    now_ += kPeriodNs;
    return t;
  }
  std::vector<StreamEvent> events() {
    std::vector<StreamEvent> out;
    StreamEvent e;
    while (follower_.poll_event(e)) out.push_back(e);
    return out;
  }

  StreamConfig config_;
  trajectory::TrajectoryLimits limits_;
  StreamGate gate_;
  StreamFollower follower_;
  std::vector<JointState> setpoint_ = std::vector<JointState>(2);
  std::vector<JointState> theta_ = std::vector<JointState>(2);
  std::vector<JointState> desired_ = std::vector<JointState>(2);
  std::vector<double> feedforward_ = std::vector<double>(2, 0.0);
  std::int64_t now_ = 5'000'000'000;
  double max_step_ = 0.0;
  double max_position_ = -1e300;
};

TEST_F(StreamFuzzRegressionTest, RefusesAStampTwoToTheSixtyFourNanosecondsOldAsStale) {
  // received − stamp overflowed int64: wrapped, a stamp 2^64 − 4 ms old looked 4 ms ahead.
  StreamInput in = test::input("c", 1, 0, {0.0, 0.0});
  in.received_ns = std::numeric_limits<std::int64_t>::max();
  in.stamp_ns = std::numeric_limits<std::int64_t>::min() + 4'000'000;
  StreamSample s;
  const Verdict v = gate_.check(in, true, s);
  EXPECT_EQ(v.code, reason_code(StreamReason::kStale)) << v.text;
  EXPECT_EQ(gate_.owner(), "");
}

TEST_F(StreamFuzzRegressionTest, ServoRefusesAFirstSampleWhoseExtrapolationIsBeyondCapture) {
  // At rest at 0; the first sample is at 0 but moving at 2 rad/s and 10 ms old: servo would put
  // θd at 0.02 (ten ticks' steps) at once.
  StreamInput in = test::input("c", 1, now_ - 10 * kPeriodNs, {0.0, 0.0});
  in.received_ns = now_;
  in.velocity = {2.0, 0.0};
  ASSERT_TRUE(send(in).ok());
  EXPECT_EQ(tick(), StreamTick::kIdle);
  const auto e = events();
  ASSERT_EQ(e.size(), 1U);
  EXPECT_EQ(e[0].kind, StreamEvent::Kind::kRefused);
  EXPECT_EQ(e[0].reason, StreamReason::kCapture);
  EXPECT_EQ(e[0].joint, 0);
  EXPECT_NEAR(e[0].value, 0.02, 1e-12);
  EXPECT_NEAR(e[0].limit, kStep, 1e-15);
  EXPECT_EQ(desired_[0].position, 0.0);
}

TEST_F(StreamFuzzRegressionTest, ServoStartsWhereItsExtrapolationMeetsTheSetPoint) {
  // The same sample 0.02 behind: extrapolated to the tick it is at the set point, which moves
  // at the sample's velocity (a stream takes over θ̇d too: velocity_capture).
  setpoint_[0].velocity = 2.0;
  StreamInput in = test::input("c", 1, now_ - 10 * kPeriodNs, {-0.02, 0.0});
  in.received_ns = now_;
  in.velocity = {2.0, 0.0};
  ASSERT_TRUE(send(in).ok());
  EXPECT_EQ(tick(), StreamTick::kStarted);
  EXPECT_NEAR(desired_[0].position, 0.0, 1e-12);
  EXPECT_EQ(desired_[0].velocity, 2.0);
  EXPECT_EQ(tick(), StreamTick::kFollowing);
  EXPECT_NEAR(desired_[0].position, kStep, 1e-12);
  EXPECT_LE(max_step_, kStep * (1.0 + 1e-9));
}

TEST_F(StreamFuzzRegressionTest, ServoRefusesASampleWhoseVelocityDisagreesWithThePositions) {
  // Finding F11 (fixed). Two samples 10 ms apart, both at 0 with a velocity of 2 rad/s: the first
  // leads to 0.02 by the second's stamp, so the second is 0.02 from where its predecessor's
  // velocity leads — more than ½·a_max·dt² allows (the gate judges each step as a whole): refused,
  // and θd never falls back.
  setpoint_[0].velocity = 2.0;
  StreamInput a = test::input("c", 1, now_, {0.0, 0.0});
  a.velocity = {2.0, 0.0};
  ASSERT_TRUE(send(a).ok());
  for (int k = 0; k < 10; ++k) tick();
  StreamInput b = test::input("c", 2, now_, {0.0, 0.0});
  b.velocity = {2.0, 0.0};
  const Verdict v = send(b);
  EXPECT_EQ(v.code, reason_code(StreamReason::kAccelerationStep)) << v.text;
  for (int k = 0; k < 3; ++k) tick();
  EXPECT_LE(max_step_, kStep * (1.0 + 1e-9));  // old code: 0.018
}

TEST_F(StreamFuzzRegressionTest, ServoRefusesAPositionsOnlyStreamsSecondSampleThatJumps) {
  // Finding F11 (fixed). Positions only: the first sample's velocity is 0, so a hand moving at
  // max_velocity (0.02 in 10 ms) is 0.02 from where the first sample leads: refused at the gate,
  // no step in θd.
  ASSERT_TRUE(send(test::input("c", 1, now_, {0.0, 0.0})).ok());
  for (int k = 0; k < 10; ++k) tick();
  const Verdict v = send(test::input("c", 2, now_, {0.02, 0.0}));
  EXPECT_EQ(v.code, reason_code(StreamReason::kAccelerationStep)) << v.text;
  for (int k = 0; k < 3; ++k) tick();
  EXPECT_LE(max_step_, kStep * (1.0 + 1e-9));  // old code: 0.02
}

TEST_F(StreamFuzzRegressionTest, ServoRefusesASampleItCouldNotStopFromInsideTheSoftLimits) {
  // Finding F13 (fixed). At the soft limit 1 rad, a sample moving outwards at max_velocity, then
  // silence: servo would carry it on until the deadline, to 1 + 2 · 0.02 = 1.04 rad. The gate
  // refuses a sample the set point could not stop from inside the limits (position_limit).
  setpoint_[0].position = 1.0;
  setpoint_[0].velocity = 2.0;
  theta_ = setpoint_;
  StreamInput a = test::input("c", 1, now_, {1.0, 0.0});
  a.velocity = {2.0, 0.0};
  const Verdict v = send(a);
  constexpr std::uint16_t kPositionLimit = 9;
  EXPECT_EQ(v.code, kPositionLimit) << v.text;
  for (int k = 0; k < 30; ++k) tick();
  EXPECT_LE(max_position_, 1.0 + kStep);  // old code: 1.04
}

class StreamFuzzRegressionFastTest : public StreamFuzzRegressionTest {
 protected:
  StreamFuzzRegressionFastTest() : StreamFuzzRegressionTest(500.0) {}
};

TEST_F(StreamFuzzRegressionFastTest, InterpolateKeepsThetaDWithinTheSoftLimits) {
  // Finding F14 (fixed). Positions only (a sample without velocities is not judged stoppable:
  // it states no motion), 10 ms apart, up to the soft limit at max_velocity, then silence: past
  // the last sample the reference goes on at its estimated velocity, and the filter took θd out
  // beyond the limit. The envelope brakes θd at max_acceleration to stop at the limit.
  setpoint_[0].position = 0.94;
  theta_ = setpoint_;
  const double p[] = {0.94, 0.96, 0.98, 1.0};
  for (std::uint64_t k = 0; k < 4; ++k) {
    StreamInput in = test::input("c", k + 1, now_, {p[k], 0.0}, StreamKind::kInterpolate);
    const Verdict v = send(in);
    ASSERT_TRUE(v.ok()) << k << ": " << v.text;
    for (int t = 0; t < 10; ++t) tick();
  }
  for (int k = 0; k < 40; ++k) tick();
  EXPECT_LE(max_position_, 1.0);  // old code: 1.028
  EXPECT_GT(max_position_, 0.99) << "it does follow the stream up to the limit";
  EXPECT_LE(max_step_, kStep * (1.0 + 1e-9));
}

TEST_F(StreamFuzzRegressionFastTest, InterpolateNeverMovesFasterThanMaxVelocity) {
  // Finding F12 (fixed). Positions only, 10 ms apart: at rest, then a ramp at max_velocity (the
  // step's mean velocity 2 rad/s, its change 200 rad/s² ≤ 500: accepted). The follower's
  // second-order estimate of the first ramp knot's velocity is 2 + 200 · 0.005 = 3 rad/s, the
  // Hermite segment into it and the filter follow, and θd moves by more than one tick's step.
  const double p[] = {0.0, 0.0, 0.02, 0.04, 0.06, 0.08, 0.08, 0.08};
  for (std::uint64_t k = 0; k < 8; ++k) {
    StreamInput in = test::input("c", k + 1, now_, {p[k], 0.0}, StreamKind::kInterpolate);
    ASSERT_TRUE(send(in).ok()) << k;
    for (int t = 0; t < 10; ++t) tick();
  }
  for (int k = 0; k < 10; ++k) tick();
  EXPECT_LE(max_step_, kStep * (1.0 + 1e-9));
}

TEST_F(StreamFuzzRegressionFastTest, ServoNeverStepsMoreThanMaxVelocityOverATick) {
  // Finding F11 (residual). Following at 1.9 rad/s, a sample whose position is ahead of its
  // predecessor's lead by ½·a_max·T² (the most the gate's whole-step check allows: accepted)
  // would step θd by 0.0019 plus that drift, more than one tick's step at max_velocity; the
  // envelope holds it to one tick's step and θd catches up with the console once it slows down.
  setpoint_[0].velocity = 1.9;
  StreamInput a = test::input("c", 1, now_, {0.0, 0.0});
  a.velocity = {1.9, 0.0};
  ASSERT_TRUE(send(a).ok());
  for (int k = 0; k < 10; ++k) tick();
  const double drift = 0.5 * 500.0 * kPeriod * kPeriod;
  StreamInput b = test::input("c", 2, now_, {1.9 * 10 * kPeriod + drift, 0.0});
  b.velocity = {1.9, 0.0};
  {
    const Verdict v = send(b);
    ASSERT_TRUE(v.ok()) << v.text;
  }
  for (int k = 0; k < 3; ++k) tick();
  EXPECT_LE(max_step_, kStep * (1.0 + 1e-9));  // old code: 0.00215
  // The console moves at 1.9 rad/s, the envelope at 2: two ticks later θd is the console's again.
  EXPECT_NEAR(desired_[0].position, b.position[0] + 1.9 * 2 * kPeriod, 1e-12) << "caught up";
}

}  // namespace
}  // namespace trocar::stream
