#include "trocar/stream/move.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "stream_test_support.hpp"
#include "trocar/trajectory/plan.hpp"

namespace trocar::stream {
namespace {

TEST(MoveTest, DurationIsTheShortestWithinVelocityAccelerationAndJerk) {
  // D = 0.5: velocity 1.875·0.5/2 = 0.469 s; acceleration √(5.774·0.5/20) = 0.380 s; jerk
  // ∛(60·0.5/400) = 0.422 s.
  EXPECT_NEAR(move_duration(0.5, 2.0, 20.0, 400.0), 0.46875, 1e-12);
  EXPECT_NEAR(move_duration(0.5, 100.0, 20.0, 1e9), std::sqrt(10.0 / std::sqrt(3.0) * 0.5 / 20.0),
              1e-12);
  EXPECT_NEAR(move_duration(0.5, 100.0, 1e6, 400.0), std::cbrt(60.0 * 0.5 / 400.0), 1e-12);
  EXPECT_EQ(move_duration(0.0, 2.0, 20.0, 400.0), kMinMoveDuration);
}

TEST(MoveTest, PlannedMoveStaysWithinEveryLimitAndArrivesAtRest) {
  const trajectory::TrajectoryLimits limits = test::two_joint_limits();
  std::vector<trajectory::JointState> origin(2);
  origin[0].position = -0.3;
  origin[1].position = 0.1;
  const MoveGoal goal{{"b", "a"}, {0.15, 0.6}};
  const trajectory::JointTrajectory t = plan_move(goal, origin, limits);
  ASSERT_EQ(t.points.size(), 1u);
  // Joint a moves 0.9 rad: velocity needs 1.875·0.9/2 = 0.844 s, the longest.
  EXPECT_NEAR(t.points[0].time_from_start, 0.84375, 1e-12);
  const trajectory::ValidationResult v = trajectory::validate(t, limits, origin);
  EXPECT_TRUE(v.ok()) << v.text;
  // Its jerk bound (20·20 = 400 rad/s³ by default) holds at the ends: 60·0.9/T³.
  EXPECT_LE(60.0 * 0.9 / std::pow(t.points[0].time_from_start, 3), 400.0);
}

}  // namespace
}  // namespace trocar::stream
