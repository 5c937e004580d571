#include "trocar/stream/gate.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "stream_test_support.hpp"

namespace trocar::stream {
namespace {

using test::input;
using test::kPeriodNs;

class StreamGateTest : public ::testing::Test {
 protected:
  StreamGateTest() : gate_(StreamConfig{}, test::two_joint_limits(), test::kPeriod) {}
  Verdict check(const StreamInput& in, bool torque_on = true) {
    return gate_.check(in, torque_on, out_);
  }
  StreamGate gate_;
  StreamSample out_;
  std::int64_t t0_ = 5'000'000'000;
};

TEST_F(StreamGateTest, AcceptsASampleAndMapsItsJointsToTheLoopOrder) {
  StreamInput in = input("console", 1, t0_, {0.2, 0.1});
  in.names = {"b", "a"};  // any order
  in.effort = {0.5, -0.5};
  const Verdict v = check(in);
  ASSERT_TRUE(v.ok()) << v.text;
  EXPECT_EQ(out_.position[0], 0.1);
  EXPECT_EQ(out_.position[1], 0.2);
  EXPECT_EQ(out_.effort[0], -0.5);
  EXPECT_TRUE(out_.has_effort);
  EXPECT_EQ(out_.stream, 1u);
  EXPECT_EQ(gate_.owner(), "console");
  EXPECT_EQ(gate_.counters().accepted, 1u);
}

TEST_F(StreamGateTest, RefusesEveryMalformedSampleWithItsReasonAndKeepsTheStream) {
  ASSERT_TRUE(check(input("c", 1, t0_, {0.0, 0.0})).ok());
  struct Case {
    StreamInput in;
    std::uint16_t code;
    const char* text;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<Case> cases;
  cases.push_back({input("c", 2, t0_ + kPeriodNs, {nan, 0.0}), 7, "non_finite: position[0]"});
  {
    StreamInput in = input("c", 2, t0_ + kPeriodNs, {0.0, 0.0});
    in.names = {"a"};
    in.position = {0.0};
    cases.push_back({in, 126, "wrong_joints: name: 1 names for the arm's 2 joints"});
  }
  {
    StreamInput in = input("c", 2, t0_ + kPeriodNs, {0.0, 0.0});
    in.names = {"a", "x"};
    cases.push_back({in, 4, "unknown_joint: name[1]: 'x'"});
  }
  {
    StreamInput in = input("c", 2, t0_ + kPeriodNs, {0.0, 0.0});
    in.names = {"a", "a"};
    cases.push_back({in, 5, "duplicate_joint: name[1]"});
  }
  {
    StreamInput in = input("c", 2, t0_ + kPeriodNs, {0.0, 0.0});
    in.velocity = {0.0};
    cases.push_back({in, 6, "size_mismatch: velocity: 1 values for 2 names"});
  }
  cases.push_back({input("c", 2, t0_ + kPeriodNs, {1.5, 0.0}), 9, "position_limit: position[0]"});
  // 0.003 rad in 1 ms is 3 rad/s, above 2.
  cases.push_back({input("c", 2, t0_ + kPeriodNs, {0.003, 0.0}), 123, "velocity_step"});
  cases.push_back({input("c", 1, t0_ + kPeriodNs, {0.0, 0.0}), 122, "out_of_sequence"});
  {
    StreamInput in = input("c", 2, t0_ + kPeriodNs, {0.0, 0.0});
    in.received_ns = in.stamp_ns + 60'000'000;  // 60 ms old when taken
    cases.push_back({in, 121, "stale: stamp: the sample is 60 ms old"});
  }
  {
    // Late and malformed: refused for its shape (the console learns what to fix first).
    StreamInput in = input("c", 2, t0_ + kPeriodNs, {0.0, 0.0});
    in.received_ns = in.stamp_ns + 60'000'000;
    in.velocity = {0.0};
    cases.push_back({in, 6, "size_mismatch: velocity: 1 values for 2 names"});
  }
  cases.push_back({input("other", 1, t0_ + kPeriodNs, {0.0, 0.0}), 120,
                   "not_owner: console_id: 'other' — console 'c' owns"});
  for (const Case& c : cases) {
    const Verdict v = check(c.in);
    EXPECT_EQ(v.code, c.code) << v.text;
    EXPECT_NE(v.text.find(c.text), std::string::npos) << v.text << " | expected: " << c.text;
  }
  EXPECT_EQ(gate_.counters().refused, cases.size());
  // Nothing refused changed the stream: the next good sample steps from the first one.
  const Verdict v = check(input("c", 2, t0_ + kPeriodNs, {0.00001, 0.0}));  // 10 rad/s² from rest
  EXPECT_TRUE(v.ok()) << v.text;
  EXPECT_EQ(out_.stream, 1u);
}

TEST_F(StreamGateTest, RefusesAStepThatNeedsMoreThanTheAccelerationLimit) {
  // interpolate every 10 ms: mean velocities 0.05, 0.15, then 0.45 rad/s: 5, 10, then 30 rad/s²
  // > 20, judged over the stream's spacing.
  const std::int64_t dt = 10 * kPeriodNs;
  const StreamKind k = StreamKind::kInterpolate;
  ASSERT_TRUE(check(input("c", 1, t0_, {0.0, 0.0}, k)).ok());
  ASSERT_TRUE(check(input("c", 2, t0_ + dt, {0.0005, 0.0}, k)).ok());
  ASSERT_TRUE(check(input("c", 3, t0_ + 2 * dt, {0.002, 0.0}, k)).ok());
  const Verdict v = check(input("c", 4, t0_ + 3 * dt, {0.0065, 0.0}, k));
  EXPECT_EQ(v.code, 124) << v.text;
  EXPECT_NE(v.text.find("max_acceleration 20"), std::string::npos) << v.text;
}

TEST_F(StreamGateTest, JudgesAServoStepOverOneControlPeriodWhateverTheConsolesRate) {
  // The same 10 ms step as servo: applied at one tick, it may change the motion only by what one
  // period at max_acceleration allows (½·20·(1 ms)² = 1e-5 rad from the previous sample's lead).
  const std::int64_t dt = 10 * kPeriodNs;
  ASSERT_TRUE(check(input("c", 1, t0_, {0.0, 0.0})).ok());
  EXPECT_EQ(check(input("c", 2, t0_ + dt, {0.0005, 0.0})).code, 124);
  EXPECT_TRUE(check(input("c", 3, t0_ + dt, {0.000005, 0.0})).ok());
}

TEST_F(StreamGateTest, RefusesAHandAlreadyMovingWhenItsStreamStarts) {
  // The first sample's velocity is 0 (none given): 1 rad/s at the second is 1000 rad/s².
  ASSERT_TRUE(check(input("c", 1, t0_, {0.0, 0.0})).ok());
  const Verdict v = check(input("c", 2, t0_ + kPeriodNs, {0.001, 0.0}));
  EXPECT_EQ(v.code, 124) << v.text;
}

TEST_F(StreamGateTest, RefusesASampleTheSetPointCouldNotStopFromInsideTheSoftLimits) {
  // At 1 rad/s toward +1 rad: coasting for the deadline (20 ms + 2 ticks) and braking at 20 rad/s²
  // (0.75·v²/a = 0.038 rad) reaches 0.96 + 0.022 + 0.038 = 1.02 > 1.
  StreamInput in = input("c", 1, t0_, {0.96, 0.0});
  in.velocity = {1.0, 0.0};
  const Verdict v = check(in);
  EXPECT_EQ(v.code, 9) << v.text;
  EXPECT_NE(v.text.find("could not stop inside the soft limits"), std::string::npos) << v.text;
  in.position = {0.9, 0.0};  // 0.96 from here: it can
  EXPECT_TRUE(check(in).ok());
}

TEST_F(StreamGateTest, EstimatesServoVelocityAndAccelerationFromTheSteps) {
  // p = t² (a = 2, v(t) = 2t), sampled every 2 ms from rest at t = 0.
  for (int k = 0; k < 4; ++k) {
    const double t = 0.002 * k;
    ASSERT_TRUE(check(input("c", static_cast<std::uint64_t>(k + 1), t0_ + std::llround(t * 1e9),
                            {t * t, 0.0}))
                    .ok());
  }
  const double t = 0.006;
  EXPECT_TRUE(out_.has_velocity);
  EXPECT_NEAR(out_.velocity[0], 2 * t, 1e-9);
  EXPECT_NEAR(out_.acceleration[0], 2.0, 1e-6);
}

TEST_F(StreamGateTest, RefusesEveryoneButTheOwnerUntilItsStreamEnds) {
  ASSERT_TRUE(check(input("a", 1, t0_, {0.0, 0.0})).ok());
  EXPECT_EQ(check(input("b", 1, t0_, {0.0, 0.0})).code, 120);
  gate_.ended(out_.stream);
  EXPECT_TRUE(gate_.owner().empty());
  const Verdict v = check(input("b", 1, t0_ + kPeriodNs, {0.0, 0.0}));
  ASSERT_TRUE(v.ok()) << v.text;
  EXPECT_EQ(gate_.owner(), "b");
  EXPECT_EQ(out_.stream, 2u);  // a new stream, which the RT side starts only at the set point
}

// The RT side's ring was full for a stream's first sample: that stream never existed for it, so
// it will never end it either. Had the gate kept the owner, every other console would be refused
// (not_owner) for good.
TEST_F(StreamGateTest, AnUnacceptedFirstSampleReleasesTheStreamItBegan) {
  ASSERT_TRUE(check(input("a", 1, t0_, {0.0, 0.0})).ok());
  gate_.unaccept();
  EXPECT_TRUE(gate_.owner().empty());
  EXPECT_EQ(gate_.stream(), 0u);
  EXPECT_EQ(gate_.counters().accepted, 0u);
  EXPECT_EQ(gate_.counters().refused, 1u);
  const Verdict v = check(input("b", 1, t0_ + kPeriodNs, {0.0, 0.0}));
  ASSERT_TRUE(v.ok()) << v.text;
  EXPECT_EQ(gate_.owner(), "b");
}

TEST_F(StreamGateTest, AnUnacceptedSwitchToInterpolateKeepsTheRunningServoStream) {
  ASSERT_TRUE(check(input("a", 1, t0_, {0.0, 0.0})).ok());
  ASSERT_TRUE(check(input("a", 2, t0_ + kPeriodNs, {0.0, 0.0})).ok());
  const std::uint32_t servo = gate_.stream();
  ASSERT_TRUE(check(input("a", 3, t0_ + 2 * kPeriodNs, {0.0, 0.0}, StreamKind::kInterpolate)).ok());
  ASSERT_NE(gate_.stream(), servo);
  gate_.unaccept();
  EXPECT_EQ(gate_.owner(), "a");
  EXPECT_EQ(gate_.stream(), servo);
  // The servo stream goes on, its next step judged against its own last sample.
  const Verdict v = check(input("a", 4, t0_ + 3 * kPeriodNs, {0.0, 0.0}));
  ASSERT_TRUE(v.ok()) << v.text;
  EXPECT_EQ(out_.stream, servo);
  EXPECT_EQ(out_.kind, StreamKind::kServo);
}

TEST_F(StreamGateTest, SwitchingServoToInterpolateStartsANewStream) {
  ASSERT_TRUE(check(input("a", 1, t0_, {0.0, 0.0})).ok());
  ASSERT_TRUE(check(input("a", 2, t0_ + kPeriodNs, {0.0, 0.0}, StreamKind::kInterpolate)).ok());
  EXPECT_EQ(out_.stream, 2u);
  EXPECT_EQ(out_.kind, StreamKind::kInterpolate);
  EXPECT_FALSE(out_.has_velocity);  // interpolate interpolates linearly without velocities
}

TEST_F(StreamGateTest, RefusesWhileTheArmIsDisabledAndCountsSkippedSequenceNumbers) {
  EXPECT_EQ(check(input("a", 1, t0_, {0.0, 0.0}), false).code, 127);
  ASSERT_TRUE(check(input("a", 2, t0_, {0.0, 0.0})).ok());
  ASSERT_TRUE(check(input("a", 5, t0_ + 3 * kPeriodNs, {0.0, 0.0})).ok());
  EXPECT_EQ(gate_.counters().skipped, 2u);
}

TEST_F(StreamGateTest, ARefusedSampleArrivedAndIsNotCountedAsSkipped) {
  ASSERT_TRUE(check(input("a", 1, t0_, {0.0, 0.0})).ok());
  ASSERT_TRUE(check(input("a", 2, t0_ + kPeriodNs, {0.0, 0.0})).ok());
  // 3 rad/s: refused for its step, but it arrived.
  EXPECT_EQ(check(input("a", 3, t0_ + 2 * kPeriodNs, {0.003, 0.0})).code, 123);
  ASSERT_TRUE(check(input("a", 4, t0_ + 3 * kPeriodNs, {0.0, 0.0})).ok());
  EXPECT_EQ(gate_.counters().skipped, 0u);
  // 5 and 6 never came.
  ASSERT_TRUE(check(input("a", 7, t0_ + 6 * kPeriodNs, {0.0, 0.0})).ok());
  EXPECT_EQ(gate_.counters().skipped, 2u);
  EXPECT_EQ(gate_.counters().received, 5u);
  EXPECT_EQ(gate_.counters().accepted, 4u);
  EXPECT_EQ(gate_.counters().refused, 1u);
}

TEST_F(StreamGateTest, AnUnacceptedSampleMaySendItsNumberAgainAndItsGapCountsOnce) {
  ASSERT_TRUE(check(input("a", 1, t0_, {0.0, 0.0})).ok());
  ASSERT_TRUE(check(input("a", 2, t0_ + kPeriodNs, {0.0, 0.0})).ok());
  ASSERT_TRUE(check(input("a", 5, t0_ + 4 * kPeriodNs, {0.0, 0.0})).ok());
  EXPECT_EQ(gate_.counters().skipped, 2u);
  gate_.unaccept();  // the RT side's ring was full: 5 was refused (queue_full)
  // The console sends 5 again: above the last accepted (2), taken; 3 and 4 are not counted twice.
  const Verdict again = check(input("a", 5, t0_ + 5 * kPeriodNs, {0.0, 0.0}));
  ASSERT_TRUE(again.ok()) << again.text;
  ASSERT_TRUE(check(input("a", 6, t0_ + 6 * kPeriodNs, {0.0, 0.0})).ok());
  EXPECT_EQ(gate_.counters().skipped, 2u);
  EXPECT_EQ(gate_.counters().accepted, 4u);
  EXPECT_EQ(gate_.counters().refused, 1u);
  // And what was accepted last is the order's reference again.
  EXPECT_EQ(check(input("a", 6, t0_ + 7 * kPeriodNs, {0.0, 0.0})).code, 122);
}

}  // namespace
}  // namespace trocar::stream
