#include "trocar/trajectory/manager.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <vector>

#include "test_limits.hpp"
#include "trocar/testing/allocation_counter.hpp"

namespace trocar::trajectory {
namespace {

using test::point;
using test::trajectory;

constexpr std::int64_t kPeriodNs = 1'000'000;  // 1 kHz
constexpr double kDt = 1e-3;

class TrajectoryManagerTest : public ::testing::Test {
 protected:
  TrajectoryLimits limits_ = test::three_joint_limits();
  TrajectoryManager manager_{limits_};
  std::int64_t now_ = 1'000'000'000;
  std::vector<double> measured_ = std::vector<double>(3, 0.0);
  std::vector<JointState> desired_ = std::vector<JointState>(3);
  std::vector<double> offset_ = std::vector<double>(3, 0.0);  // measured = desired + offset
  std::uint64_t rt_allocations_ = 0;

  // One RT tick with measured = previous desired + offset (a perfect follower).
  void tick() {
    for (std::size_t j = 0; j < 3; ++j) measured_[j] = desired_[j].position + offset_[j];
    now_ += kPeriodNs;
    testing::ScopedAllocationCounter counter;
    ASSERT_EQ(manager_.update(now_, measured_, desired_), UpdateStatus::kOk);
    rt_allocations_ += counter.count();
  }
  void run(double seconds) {
    const auto n = static_cast<int>(std::lround(seconds / kDt));
    for (int i = 0; i < n; ++i) tick();
  }
  std::vector<Outcome> outcomes() {
    std::vector<Outcome> all;
    Outcome o;
    while (manager_.poll(o)) all.push_back(o);
    return all;
  }
  std::uint64_t submit_ok(const JointTrajectory& t) {
    const SubmitResult r = manager_.submit(t);
    EXPECT_TRUE(r.accepted) << r.text;
    return r.id;
  }
};

TEST_F(TrajectoryManagerTest, FollowsTrajectoryThroughItsPointsAndSucceeds) {
  tick();
  const auto id =
      submit_ok(trajectory({"j0", "j1"}, {point(0.5, {0.2, -0.1}), point(1.0, {0.4, 0.1})}));
  tick();  // activation tick: t = 0 of the trajectory
  EXPECT_TRUE(manager_.tracking());
  EXPECT_EQ(manager_.active_id(), id);
  run(0.5);
  EXPECT_NEAR(desired_[0].position, 0.2, 1e-9);  // point 0 at t = 0.5 s
  EXPECT_NEAR(desired_[1].position, -0.1, 1e-9);
  run(0.5);
  EXPECT_NEAR(desired_[0].position, 0.4, 1e-9);
  EXPECT_NEAR(desired_[1].position, 0.1, 1e-9);
  EXPECT_NEAR(desired_[0].velocity, 0.0, 1e-9);
  tick();
  const auto all = outcomes();
  ASSERT_EQ(all.size(), 1u);
  EXPECT_EQ(all[0].id, id);
  EXPECT_EQ(all[0].kind, OutcomeKind::kSucceeded);
  EXPECT_FALSE(manager_.tracking());
  EXPECT_EQ(desired_[2].position, 0.0);  // the unnamed joint held
  EXPECT_EQ(rt_allocations_, 0u);
}

TEST_F(TrajectoryManagerTest, ReplacementMidMotionKeepsPositionVelocityAndAccelerationContinuous) {
  tick();
  submit_ok(trajectory({"j0"}, {point(1.0, {0.8})}));
  run(0.4);  // mid-motion: moving fast and accelerating
  const JointState before = desired_[0];
  EXPECT_GT(before.velocity, 1.0);
  submit_ok(trajectory({"j0"}, {point(1.2, {-0.2})}));  // reverse: must not jump
  JointState previous = before;
  double max_dv = 0.0;
  double max_da = 0.0;
  for (int i = 0; i < 1300; ++i) {
    tick();
    const JointState& s = desired_[0];
    EXPECT_LE(std::abs(s.position - previous.position), 2.0 * kDt * 1.001);
    max_dv = std::max(max_dv, std::abs(s.velocity - previous.velocity));
    max_da = std::max(max_da, std::abs(s.acceleration - previous.acceleration));
    previous = s;
  }
  EXPECT_LE(max_dv, 20.0 * kDt * 1.001);  // |Δv| per tick within a_max · dt
  EXPECT_LT(max_da, 0.5);                 // no acceleration step (jerk-limited, a few 100 rad/s³)
  const auto all = outcomes();
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all[0].kind, OutcomeKind::kReplaced);
  EXPECT_EQ(all[1].kind, OutcomeKind::kSucceeded);
  EXPECT_NEAR(desired_[0].position, -0.2, 1e-9);
  EXPECT_EQ(rt_allocations_, 0u);
}

TEST_F(TrajectoryManagerTest, FutureStartWaitsAsPendingThenStartsFromTheHeldState) {
  tick();
  auto t = trajectory({"j1"}, {point(0.5, {0.3})});
  t.start_time_ns = now_ + 200 * kPeriodNs;
  submit_ok(t);
  run(0.1);
  EXPECT_TRUE(manager_.has_pending());
  EXPECT_FALSE(manager_.tracking());
  EXPECT_EQ(desired_[1].position, 0.0);
  run(0.1);
  EXPECT_TRUE(manager_.tracking());  // started at its start instant
  EXPECT_FALSE(manager_.has_pending());
  run(0.25);
  EXPECT_NEAR(desired_[1].position, 0.15, 0.01);  // halfway through a symmetric quintic
  run(0.3);
  const auto all = outcomes();
  ASSERT_EQ(all.size(), 1u);
  EXPECT_EQ(all[0].kind, OutcomeKind::kSucceeded);
}

TEST_F(TrajectoryManagerTest, NewerFutureTrajectoryReplacesThePendingOne) {
  tick();
  auto first = trajectory({"j0"}, {point(0.5, {0.3})});
  first.start_time_ns = now_ + 100 * kPeriodNs;
  const auto id1 = submit_ok(first);
  tick();
  auto second = trajectory({"j0"}, {point(0.5, {-0.3})});
  second.start_time_ns = now_ + 50 * kPeriodNs;
  const auto id2 = submit_ok(second);
  tick();
  auto all = outcomes();
  ASSERT_EQ(all.size(), 1u);
  EXPECT_EQ(all[0].id, id1);
  EXPECT_EQ(all[0].kind, OutcomeKind::kReplaced);
  run(1.0);
  all = outcomes();
  ASSERT_EQ(all.size(), 1u);
  EXPECT_EQ(all[0].id, id2);
  EXPECT_EQ(all[0].kind, OutcomeKind::kSucceeded);
  EXPECT_NEAR(desired_[0].position, -0.3, 1e-9);
}

TEST_F(TrajectoryManagerTest, PathToleranceViolationAbortsAndDeceleratesWithinLimitToHold) {
  tick();
  const auto id = submit_ok(trajectory({"j0", "j1"}, {point(1.0, {0.8, 0.0})}));
  run(0.5);
  offset_[1] = 0.15;  // j1 lags beyond its 0.1 path tolerance
  tick();
  tick();
  auto all = outcomes();
  ASSERT_EQ(all.size(), 1u);
  EXPECT_EQ(all[0].id, id);
  EXPECT_EQ(all[0].kind, OutcomeKind::kAborted);
  EXPECT_EQ(all[0].violation.reason, Reason::kPathTolerance);
  EXPECT_EQ(all[0].violation.joint, 1);
  EXPECT_NEAR(all[0].violation.value, 0.15, 1e-9);
  EXPECT_NE(manager_.describe(all[0]).find("joint 'j1': following error 0.15"), std::string::npos)
      << manager_.describe(all[0]);
  // j0 was moving at ~1.5 rad/s: it decelerates within 20 rad/s² and holds.
  EXPECT_GT(desired_[0].velocity, 1.0);
  JointState previous = desired_[0];
  for (int i = 0; i < 300; ++i) {
    tick();
    EXPECT_LE(std::abs(desired_[0].acceleration), 20.0 * (1 + 1e-6));
    EXPECT_LE(std::abs(desired_[0].velocity - previous.velocity), 20.0 * kDt * 1.001);
    EXPECT_GE(desired_[0].velocity, -1e-9);  // never reverses
    previous = desired_[0];
  }
  EXPECT_NEAR(desired_[0].velocity, 0.0, 1e-9);
  const double held = desired_[0].position;
  run(0.1);
  EXPECT_EQ(desired_[0].position, held);
  EXPECT_TRUE(manager_.at_rest());
}

TEST_F(TrajectoryManagerTest, GoalNotReachedWithinGoalTimeToleranceAborts) {
  tick();
  submit_ok(trajectory({"j2"}, {point(0.5, {0.3})}));
  offset_[2] = -0.05;  // settles 0.05 short: inside the path tolerance, outside the goal's 0.01
  run(0.5 + 0.5);
  EXPECT_TRUE(outcomes().empty());  // still within end + goal_time_tolerance
  run(0.01);
  const auto all = outcomes();
  ASSERT_EQ(all.size(), 1u);
  EXPECT_EQ(all[0].kind, OutcomeKind::kAborted);
  EXPECT_EQ(all[0].violation.reason, Reason::kGoalTolerance);
  EXPECT_EQ(all[0].violation.joint, 2);
  EXPECT_NEAR(all[0].violation.value, 0.05, 1e-9);
  EXPECT_NEAR(all[0].violation.time, 1.0, 2e-3);
}

TEST_F(TrajectoryManagerTest, CancelFromNonRtCancelsActiveAndPendingAndHolds) {
  tick();
  const auto a = submit_ok(trajectory({"j0"}, {point(1.0, {0.8})}));
  run(0.3);
  auto future = trajectory({"j0"}, {point(1.0, {0.0})});
  future.start_time_ns = now_ + 1'000 * kPeriodNs;
  const auto p = submit_ok(future);
  tick();
  ASSERT_TRUE(manager_.cancel());
  tick();
  const auto all = outcomes();
  ASSERT_EQ(all.size(), 2u);
  std::map<std::uint64_t, OutcomeKind> kinds;
  for (const Outcome& o : all) kinds[o.id] = o.kind;
  EXPECT_EQ(kinds[a], OutcomeKind::kCancelled);
  EXPECT_EQ(kinds[p], OutcomeKind::kCancelled);
  EXPECT_FALSE(manager_.tracking());
  EXPECT_FALSE(manager_.has_pending());
  run(0.5);
  EXPECT_NEAR(desired_[0].velocity, 0.0, 1e-9);
  EXPECT_LT(desired_[0].position, 0.8);
}

TEST_F(TrajectoryManagerTest, RtRejectsStitchThatBreaksLimitsAtActivationAndKeepsTheActiveOne) {
  tick();
  const auto moving = submit_ok(trajectory({"j0"}, {point(1.0, {0.8})}));
  // Future start: validated without the stitch; when it starts j0 runs at ~1.9 rad/s, and stopping
  // at 0.5 within 20 ms is far beyond 20 rad/s².
  auto abrupt = trajectory({"j0"}, {point(0.02, {0.5})});
  abrupt.start_time_ns = now_ + 500 * kPeriodNs;
  const auto rejected = submit_ok(abrupt);
  run(0.6);
  auto all = outcomes();
  ASSERT_EQ(all.size(), 1u);
  EXPECT_EQ(all[0].id, rejected);
  EXPECT_EQ(all[0].kind, OutcomeKind::kRejected);
  EXPECT_EQ(all[0].violation.point, 0);
  EXPECT_TRUE(all[0].violation.along_path);
  EXPECT_EQ(manager_.active_id(), moving);
  run(0.6);
  all = outcomes();
  ASSERT_EQ(all.size(), 1u);
  EXPECT_EQ(all[0].kind, OutcomeKind::kSucceeded);
}

TEST_F(TrajectoryManagerTest, SubmitChecksStitchAgainstPublishedDesiredState) {
  tick();
  submit_ok(trajectory({"j0"}, {point(1.0, {0.8})}));
  run(0.5);
  const DesiredSnapshot& snap = manager_.desired_snapshot();
  EXPECT_GT(snap.tick, 0u);
  EXPECT_NEAR(snap.joints[0].position, desired_[0].position, 1e-12);
  const SubmitResult r = manager_.submit(trajectory({"j0"}, {point(0.02, {0.4})}));
  EXPECT_FALSE(r.accepted);
  EXPECT_EQ(r.violation.reason, Reason::kAccelerationLimit);
}

TEST_F(TrajectoryManagerTest, RefusesSubmissionWhenEverySlotIsInFlight) {
  tick();
  for (int i = 0; i < 4; ++i) submit_ok(trajectory({"j0"}, {point(1.0, {0.1 * i})}));
  const SubmitResult busy = manager_.submit(trajectory({"j0"}, {point(1.0, {0.5})}));
  EXPECT_FALSE(busy.accepted);
  EXPECT_EQ(busy.violation.reason, Reason::kBusy);
  tick();  // RT takes all four: three are replaced at once
  EXPECT_EQ(outcomes().size(), 3u);
  EXPECT_TRUE(manager_.submit(trajectory({"j0"}, {point(1.0, {0.5})})).accepted);
}

TEST_F(TrajectoryManagerTest, ResetAndSupervisorStopsAbortWithTheirReasons) {
  tick();
  submit_ok(trajectory({"j0"}, {point(1.0, {0.8})}));
  run(0.2);
  manager_.abort_all(Reason::kHeld);
  auto all = outcomes();
  ASSERT_EQ(all.size(), 1u);
  EXPECT_EQ(all[0].kind, OutcomeKind::kAborted);
  EXPECT_EQ(all[0].violation.reason, Reason::kHeld);
  submit_ok(trajectory({"j0"}, {point(1.0, {0.8})}));
  run(0.2);
  const std::vector<double> measured = {0.05, -0.3, 0.2};
  manager_.reset(measured);
  all = outcomes();
  ASSERT_EQ(all.size(), 1u);
  EXPECT_EQ(all[0].violation.reason, Reason::kStopped);
  offset_ = {0.0, 0.0, 0.0};
  tick();
  EXPECT_EQ(desired_[0].position, 0.05);
  EXPECT_EQ(desired_[1].position, -0.3);
  EXPECT_EQ(desired_[1].velocity, 0.0);
  submit_ok(trajectory({"j0"}, {point(1.0, {0.8})}));
  run(0.2);
  manager_.cancel_all();
  all = outcomes();
  ASSERT_EQ(all.size(), 1u);
  EXPECT_EQ(all[0].kind, OutcomeKind::kCancelled);
}

TEST_F(TrajectoryManagerTest, EveryTrajectoryGetsExactlyOneOutcome) {
  std::map<std::uint64_t, int> count;
  std::uint32_t seed = 12345;
  auto next = [&] {
    seed = seed * 1664525u + 1013904223u;
    return seed >> 8;
  };
  tick();
  for (int round = 0; round < 300; ++round) {
    const std::uint32_t r = next();
    JointTrajectory t;
    switch (r % 6) {
      case 0:
        t = trajectory({"j0"}, {point(0.05 + 0.001 * (r % 200), {0.3})});
        break;
      case 1:
        t = trajectory({"j0", "j3"}, {point(0.2, {0.0, 0.0})});
        break;  // unknown joint
      case 2:
        t = trajectory({"j1"}, {point(0.3, {-0.2}), point(0.6, {0.1})});
        break;
      case 3:
        t = trajectory({"j2"}, {point(0.1, {0.9})});
        break;  // usually too fast
      case 4:
        t = trajectory({"j0", "j1"}, {point(0.4, {0.1, 0.1})});
        t.start_time_ns = now_ + static_cast<std::int64_t>(r % 300) * kPeriodNs;
        break;
      default:
        manager_.cancel();
        break;
    }
    if (!t.points.empty()) {
      const SubmitResult s = manager_.submit(t);
      if (!s.accepted)
        ++count[s.id];  // the rejection is its outcome
      else
        count[s.id] += 0;
    }
    offset_[0] = (r % 37 == 0) ? 0.2 : 0.0;  // occasional path violation
    const auto ticks = static_cast<int>(r % 120);
    for (int i = 0; i < ticks; ++i) tick();
    for (const Outcome& o : outcomes()) ++count[o.id];
  }
  manager_.cancel();
  offset_[0] = 0.0;
  run(3.0);
  for (const Outcome& o : outcomes()) ++count[o.id];
  ASSERT_GT(count.size(), 200u);
  for (const auto& [id, n] : count) EXPECT_EQ(n, 1) << "trajectory " << id;
  EXPECT_EQ(rt_allocations_, 0u);
}

TEST_F(TrajectoryManagerTest, UpdateRefusesWrongSizedSpans) {
  std::vector<double> two(2, 0.0);
  EXPECT_EQ(manager_.update(now_, two, desired_), UpdateStatus::kSizeMismatch);
}

TEST_F(TrajectoryManagerTest, UnnamedJointsBroughtToRestWhenANewTrajectoryDropsThem) {
  tick();
  submit_ok(trajectory({"j0", "j1"}, {point(1.0, {0.8, 0.8})}));
  run(0.5);
  EXPECT_GT(desired_[1].velocity, 1.0);
  submit_ok(trajectory({"j0"}, {point(0.5, {0.5})}));  // j1 no longer named
  JointState previous = desired_[1];
  for (int i = 0; i < 300; ++i) {
    tick();
    EXPECT_LE(std::abs(desired_[1].velocity - previous.velocity), 20.0 * kDt * 1.001);
    previous = desired_[1];
  }
  EXPECT_NEAR(desired_[1].velocity, 0.0, 1e-9);
}

}  // namespace
}  // namespace trocar::trajectory
