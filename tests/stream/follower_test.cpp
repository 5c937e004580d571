#include "trocar/stream/follower.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "stream_test_support.hpp"
#include "trocar/testing/allocation_counter.hpp"

namespace trocar::stream {
namespace {

using test::kPeriod;
using test::kPeriodNs;
using trajectory::JointState;

class StreamFollowerTest : public ::testing::Test {
 protected:
  static StreamConfig config() {
    StreamConfig c;
    // Two sample spacings of a 200 Hz stream, its jitter and a tick: a single dropped sample is
    // interpolated across, not extrapolated.
    c.interpolate_delay_s = 0.014;
    return c;
  }
  StreamFollowerTest() : config_(config()), follower_(config_, test::two_joint_limits(), kPeriod) {}

  StreamSample sample(std::uint32_t stream, std::uint64_t seq, std::int64_t stamp_ns, double p0,
                      double v0 = 0.0, StreamKind kind = StreamKind::kServo) {
    StreamSample s;
    s.kind = kind;
    s.stream = stream;
    s.sequence = seq;
    s.stamp_ns = stamp_ns;
    s.received_ns = stamp_ns;
    s.position[0] = p0;
    s.velocity[0] = v0;
    s.has_velocity = kind == StreamKind::kServo;
    return s;
  }
  StreamTick tick(std::int64_t now_ns, bool torque_on = true) {
    return follower_.update(now_ns, setpoint_, torque_on, desired_, feedforward_);
  }
  std::vector<StreamEvent> events() {
    std::vector<StreamEvent> out;
    StreamEvent e;
    while (follower_.poll_event(e)) out.push_back(e);
    return out;
  }

  StreamConfig config_;
  StreamFollower follower_;
  std::vector<JointState> setpoint_ = std::vector<JointState>(2);
  std::vector<JointState> desired_ = std::vector<JointState>(2);
  std::vector<double> feedforward_ = std::vector<double>(2, 0.0);
  std::int64_t t0_ = 5'000'000'000;
};

TEST_F(StreamFollowerTest, ServoFollowsTheNewestSampleExtrapolatedToTheTick) {
  setpoint_[0].velocity = 0.5;  // the arm moves as the hand does: the stream takes it over
  ASSERT_TRUE(follower_.push(sample(1, 1, t0_, 0.001, 0.5)));
  EXPECT_EQ(tick(t0_ + kPeriodNs), StreamTick::kStarted);
  // 1 ms after its stamp, at 0.5 rad/s: 0.5 mrad further.
  EXPECT_NEAR(desired_[0].position, 0.0015, 1e-12);
  EXPECT_NEAR(desired_[0].velocity, 0.5, 1e-12);
  EXPECT_EQ(follower_.applied_sequence(), 1u);
  ASSERT_TRUE(follower_.push(sample(1, 2, t0_ + kPeriodNs, 0.0015, 0.5)));
  ASSERT_TRUE(follower_.push(sample(1, 3, t0_ + 2 * kPeriodNs, 0.002, 0.5)));
  EXPECT_EQ(tick(t0_ + 2 * kPeriodNs), StreamTick::kFollowing);
  EXPECT_NEAR(desired_[0].position, 0.002, 1e-12);  // the newest, stamped at the tick
  EXPECT_EQ(follower_.applied_sequence(), 3u);
  const std::vector<StreamEvent> e = events();
  ASSERT_EQ(e.size(), 1u);
  EXPECT_EQ(e[0].kind, StreamEvent::Kind::kStarted);
}

TEST_F(StreamFollowerTest, FirstSampleBeyondTheCaptureToleranceIsRefusedAndTheSetpointStays) {
  setpoint_[0].position = 0.2;
  desired_[0].position = 0.2;
  ASSERT_TRUE(follower_.push(sample(1, 1, t0_, 0.2 + 0.0025)));
  EXPECT_EQ(tick(t0_ + kPeriodNs), StreamTick::kIdle);
  EXPECT_EQ(desired_[0].position, 0.2);
  std::vector<StreamEvent> e = events();
  ASSERT_EQ(e.size(), 1u);
  EXPECT_EQ(e[0].reason, StreamReason::kCapture);
  EXPECT_EQ(e[0].joint, 0);
  EXPECT_NEAR(e[0].value, 0.0025, 1e-12);
  EXPECT_EQ(e[0].limit, 0.002);
  // The rest of that stream is refused too; a new stream at the set point starts.
  ASSERT_TRUE(follower_.push(sample(1, 2, t0_ + kPeriodNs, 0.2)));
  ASSERT_TRUE(follower_.push(sample(2, 3, t0_ + kPeriodNs, 0.2 + 0.0015)));
  EXPECT_EQ(tick(t0_ + 2 * kPeriodNs), StreamTick::kStarted);
  e = events();
  ASSERT_EQ(e.size(), 2u);
  EXPECT_EQ(e[0].reason, StreamReason::kStreamEnded);
  EXPECT_EQ(e[1].kind, StreamEvent::Kind::kStarted);
  EXPECT_EQ(e[1].stream, 2u);
}

TEST_F(StreamFollowerTest, AServoStreamStartsOnlyWithTheSetPointsVelocity) {
  setpoint_[0].velocity = 0.3;  // e.g. braking on a hold
  ASSERT_TRUE(follower_.push(sample(1, 1, t0_, 0.0, 0.0)));
  EXPECT_EQ(tick(t0_ + kPeriodNs), StreamTick::kIdle);
  const std::vector<StreamEvent> e = events();
  ASSERT_EQ(e.size(), 1u);
  EXPECT_EQ(e[0].reason, StreamReason::kVelocityCapture);
  EXPECT_NEAR(e[0].value, 0.3, 1e-12);
  EXPECT_NEAR(e[0].limit, 20.0 * kPeriod, 1e-12);  // one tick at max_acceleration
}

TEST_F(StreamFollowerTest, AQuietServoStreamCoastsAtConstantVelocity) {
  // Accelerating at 10 rad/s² at 0.5 rad/s: after kAccelerationPeriods (5 ms) the acceleration
  // stops.
  setpoint_[0].velocity = 0.5;
  StreamSample s = sample(1, 1, t0_, 0.0, 0.5);
  s.acceleration[0] = 10.0;
  ASSERT_TRUE(follower_.push(s));
  (void)tick(t0_ + kPeriodNs);
  EXPECT_NEAR(desired_[0].velocity, 0.51, 1e-12);
  (void)tick(t0_ + 10 * kPeriodNs);
  EXPECT_NEAR(desired_[0].velocity, 0.55, 1e-12);
  EXPECT_NEAR(desired_[0].position, 0.5 * 0.010 + 10.0 * 0.005 * (0.010 - 0.0025), 1e-12);
  EXPECT_EQ(desired_[0].acceleration, 0.0);
}

TEST_F(StreamFollowerTest, AQuietStreamEndsAtTheFirstTickPastItsDeadline) {
  ASSERT_TRUE(follower_.push(sample(1, 1, t0_, 0.0)));
  const std::int64_t deadline_ns = std::llround(config_.deadline_s * 1e9);
  int ended_at = -1;
  for (int k = 1; k <= 40 && ended_at < 0; ++k) {
    if (tick(t0_ + k * kPeriodNs) == StreamTick::kEnded) ended_at = k;
  }
  // Active through now − received = deadline, ended on the tick after: deadline + 1 period.
  EXPECT_EQ(ended_at, deadline_ns / kPeriodNs + 1);
  EXPECT_FALSE(follower_.active());
  EXPECT_EQ(follower_.applied_sequence(), 0u);
  const std::vector<StreamEvent> e = events();
  ASSERT_EQ(e.size(), 2u);
  EXPECT_EQ(e[1].kind, StreamEvent::Kind::kEnded);
  EXPECT_EQ(e[1].reason, StreamReason::kDeadline);
  EXPECT_EQ(e[1].sequence, 1u);
}

TEST_F(StreamFollowerTest, TorqueOffEndsTheStreamAndRefusesItsSamples) {
  ASSERT_TRUE(follower_.push(sample(1, 1, t0_, 0.0)));
  EXPECT_EQ(tick(t0_ + kPeriodNs), StreamTick::kStarted);
  ASSERT_TRUE(follower_.push(sample(1, 2, t0_ + kPeriodNs, 0.0)));
  EXPECT_EQ(tick(t0_ + 2 * kPeriodNs, false), StreamTick::kEnded);
  const std::vector<StreamEvent> e = events();
  ASSERT_EQ(e.size(), 3u);
  EXPECT_EQ(e[1].reason, StreamReason::kHeld);
  EXPECT_EQ(e[2].reason, StreamReason::kStreamEnded);
}

// A 200 Hz stream of a 1 Hz hand motion (0.3 rad peak) with ±1 ms stamp jitter and dropped
// samples, played at 1 kHz: θd, θ̇d and θ̈d change by little per tick (no steps), and θd is
// the motion delayed by the stated delay.
TEST_F(StreamFollowerTest, InterpolateIsContinuousThroughJitterAndDropsAndLagsByTheStatedDelay) {
  const double w = 2.0 * M_PI;
  // Starts at 0 with zero velocity, acceleration and jerk (a stream's start is no step).
  auto hand = [w](double t) { return 0.075 * std::pow(1.0 - std::cos(w * t), 2); };
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> jitter(-1e-3, 1e-3);
  std::uint64_t seq = 0;
  double next_sample = 0.0;
  JointState previous{};
  double max_dp = 0, max_dv = 0, max_da = 0, max_da_rejoin = 0, max_error = 0;
  const double delay = config_.interpolate_delay_s;
  for (int k = 0; k < 3000; ++k) {
    const double t = k * kPeriod;
    const std::int64_t now = t0_ + k * kPeriodNs;
    // Samples due by this tick (stamped at their jittered sampling instant).
    while (next_sample <= t) {
      const double ts = std::max(0.0, next_sample + jitter(rng));
      ++seq;
      // Every 10th sample dropped (a gap of two spacings, within the delay), and once two in a
      // row (a gap of three spacings, which the delay does not cover: bridged at the last
      // velocity, then rejoined).
      const bool dropped = seq % 10 == 0 || (seq >= 302 && seq <= 303);
      if (!dropped) {
        StreamSample s =
            sample(1, seq, t0_ + std::llround(ts * 1e9), hand(ts), 0.0, StreamKind::kInterpolate);
        s.received_ns = now;
        ASSERT_TRUE(follower_.push(s));
      }
      next_sample += 0.005;
    }
    const StreamTick r = tick(now);
    ASSERT_TRUE(r == StreamTick::kStarted || r == StreamTick::kFollowing) << "tick " << k;
    const JointState& d = desired_[0];
    const bool rejoining = t > 1.49 && t < 1.6;  // around the three dropped in a row
    if (k > 0) {
      max_dp = std::max(max_dp, std::abs(d.position - previous.position));
      max_dv = std::max(max_dv, std::abs(d.velocity - previous.velocity));
      const double da = std::abs(d.acceleration - previous.acceleration);
      (rejoining ? max_da_rejoin : max_da) = std::max(rejoining ? max_da_rejoin : max_da, da);
    }
    if (t > 0.5 && !rejoining) {
      max_error = std::max(max_error, std::abs(d.position - hand(t - delay)));
    }
    previous = d;
  }
  // The motion's own per-tick changes: |v|max·T = 1.2e-3, |a|max·T = 1.2e-2, |j|max·T ≈ 0.1.
  EXPECT_LT(max_dp, 1.5e-3);
  EXPECT_LT(max_dv, 1.5e-2);
  // θ̈d steps by at most 3ω·Δα·T per tick where the spline's curvature α changes at a knot; with
  // ±1 ms jitter on 5 ms the velocity estimates' error (∝ jerk·h²) makes Δα ≈ 2 rad/s².
  EXPECT_LT(max_da, 3.0);
  // Rejoining after the long gap: a change of the slope Δs reaches the acceleration through the
  // filter as at most 3ω²·Δs·T per tick (Δs ≈ 0.1 rad/s here): bounded, no step.
  EXPECT_LT(max_da_rejoin, 12.0);
  EXPECT_GT(max_da_rejoin, 0.5);  // the gap is really there
  EXPECT_LT(max_error, 1.5e-4);
  EXPECT_GT(max_error, 0.0);
}

TEST_F(StreamFollowerTest, UpdateAllocatesNothing) {
  testing::ScopedAllocationCounter counter;
  for (int k = 0; k < 2000; ++k) {
    const StreamKind kind = k < 1000 ? StreamKind::kServo : StreamKind::kInterpolate;
    const std::uint32_t stream = k < 1000 ? 1 : 2;
    const std::int64_t now = t0_ + k * kPeriodNs;
    (void)follower_.push(sample(stream, static_cast<std::uint64_t>(k + 1), now, 0.0, 0.0, kind));
    (void)tick(now);
    StreamEvent e;
    while (follower_.poll_event(e)) {
    }
  }
  EXPECT_EQ(counter.count(), 0u);
  EXPECT_EQ(follower_.kind(), StreamKind::kInterpolate);
}

}  // namespace
}  // namespace trocar::stream
