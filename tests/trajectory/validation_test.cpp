#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "test_limits.hpp"
#include "trocar/trajectory/plan.hpp"

namespace trocar::trajectory {
namespace {

using test::point;
using test::trajectory;

class ValidationTest : public ::testing::Test {
 protected:
  TrajectoryLimits limits_ = test::three_joint_limits();

  ValidationResult check(const JointTrajectory& t, std::span<const JointState> start = {}) {
    return validate(t, limits_, start);
  }
};

TEST_F(ValidationTest, AcceptsValidQuinticTrajectory) {
  const auto t = trajectory({"j0", "j1"}, {point(1.0, {0.2, -0.1}, {0.1, 0.0}, {0.0, 0.0}),
                                           point(2.0, {0.4, -0.2}, {0.0, 0.0}, {0.0, 0.0})});
  const ValidationResult r = check(t);
  EXPECT_TRUE(r.ok()) << r.text;
  EXPECT_TRUE(r.text.empty());
}

// A trajectory that ends moving is followed by the hold ramp, which must stay
// inside the soft limits as well. Ending at 0.97 rad with 1 rad/s, the ramp (|a| ≤ 20 rad/s²)
// travels ≈ 0.0375 rad and would cross the 1 rad limit.
TEST_F(ValidationTest, RejectsTrajectoryWhoseHoldRampLeavesTheSoftLimits) {
  const auto t = trajectory({"j0"}, {point(1.0, {0.5}, {0.5}), point(1.5, {0.97}, {1.0})});
  const ValidationResult r = check(t);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.violation.reason, Reason::kPositionLimit) << r.text;
  EXPECT_GT(r.violation.value, 1.0);
  // Ending a little further from the limit is fine.
  const auto ok = trajectory({"j0"}, {point(1.0, {0.5}, {0.5}), point(1.5, {0.9}, {1.0})});
  EXPECT_TRUE(check(ok).ok()) << check(ok).text;
}

// Finite points whose spline coefficients overflow to ±inf/NaN are refused (a
// NaN would otherwise pass every limit comparison).
TEST_F(ValidationTest, RejectsSplineWithNonFiniteCoefficients) {
  limits_.joints[0].min_position = -1e308;
  limits_.joints[0].max_position = 1e308;
  limits_.joints[0].max_velocity = 1e308;
  limits_.joints[0].max_acceleration = 1e308;
  const auto t = trajectory(
      {"j0"}, {point(1e-300, {1e300}, {0.0}, {0.0}), point(2e-300, {-1e300}, {0.0}, {0.0})});
  const ValidationResult r = check(t);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.violation.reason, Reason::kNonFinite) << r.text;
}

TEST_F(ValidationTest, RejectsTrajectoryWithoutJointNames) {
  const auto r = check(trajectory({}, {point(1.0, {})}));
  EXPECT_EQ(r.violation.reason, Reason::kNoJoints);
  EXPECT_EQ(r.text, "no joint names");
}

TEST_F(ValidationTest, RejectsTrajectoryWithoutPoints) {
  const auto r = check(trajectory({"j0"}, {}));
  EXPECT_EQ(r.violation.reason, Reason::kEmpty);
  EXPECT_EQ(r.text, "no points");
}

TEST_F(ValidationTest, RejectsMorePointsThanConfigured) {
  limits_.max_points = 3;
  std::vector<TrajectoryPoint> points;
  for (int k = 1; k <= 4; ++k) points.push_back(point(k, {0.0}));
  const auto r = check(trajectory({"j0"}, points));
  EXPECT_EQ(r.violation.reason, Reason::kTooManyPoints);
  EXPECT_EQ(r.text, "4 points, more than the maximum 3");
}

TEST_F(ValidationTest, RejectsUnknownJointNamingIt) {
  const auto r = check(trajectory({"j0", "wrist"}, {point(1.0, {0.0, 0.0})}));
  EXPECT_EQ(r.violation.reason, Reason::kUnknownJoint);
  EXPECT_EQ(r.violation.column, 1);
  EXPECT_EQ(r.text, "joint 'wrist': unknown joint");
}

TEST_F(ValidationTest, RejectsDuplicateJoint) {
  const auto r = check(trajectory({"j1", "j1"}, {point(1.0, {0.0, 0.0})}));
  EXPECT_EQ(r.violation.reason, Reason::kDuplicateJoint);
  EXPECT_EQ(r.violation.column, 1);
  EXPECT_EQ(r.violation.joint, 1);
  EXPECT_EQ(r.text, "joint 'j1': joint named twice");
}

TEST_F(ValidationTest, RejectsPointWithWrongNumberOfPositions) {
  const auto r = check(trajectory({"j0", "j1"}, {point(1.0, {0.0, 0.0}), point(2.0, {0.0})}));
  EXPECT_EQ(r.violation.reason, Reason::kSizeMismatch);
  EXPECT_EQ(r.violation.point, 1);
  EXPECT_NE(r.text.find("point 1"), std::string::npos) << r.text;
}

TEST_F(ValidationTest, RejectsVelocitiesGivenOnSomePointsOnly) {
  const auto r = check(trajectory({"j0"}, {point(1.0, {0.0}, {0.0}), point(2.0, {0.1})}));
  EXPECT_EQ(r.violation.reason, Reason::kSizeMismatch);
  EXPECT_EQ(r.violation.point, 1);
}

TEST_F(ValidationTest, RejectsAccelerationsWithoutVelocities) {
  const auto r = check(trajectory({"j0"}, {point(1.0, {0.0}, {}, {0.0})}));
  EXPECT_EQ(r.violation.reason, Reason::kSizeMismatch);
}

TEST_F(ValidationTest, RejectsNonFinitePositionNamingPointAndJoint) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const auto r = check(trajectory({"j0", "j2"}, {point(1.0, {0.0, 0.0}), point(2.0, {0.1, nan})}));
  EXPECT_EQ(r.violation.reason, Reason::kNonFinite);
  EXPECT_EQ(r.violation.point, 1);
  EXPECT_EQ(r.violation.joint, 2);
  EXPECT_EQ(r.text, "point 1, joint 'j2': non-finite value");
}

TEST_F(ValidationTest, RejectsInfiniteVelocityAndNonFiniteTime) {
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(check(trajectory({"j0"}, {point(1.0, {0.0}, {inf})})).violation.reason,
            Reason::kNonFinite);
  const auto r = check(trajectory({"j0"}, {point(inf, {0.0})}));
  EXPECT_EQ(r.violation.reason, Reason::kNonFinite);
  EXPECT_EQ(r.text, "point 0: non-finite value in time_from_start");
}

TEST_F(ValidationTest, RejectsTrajectoryWithNonIncreasingTimes) {
  const auto r =
      check(trajectory({"j0"}, {point(1.0, {0.0}), point(2.0, {0.1}), point(2.0, {0.2})}));
  EXPECT_EQ(r.violation.reason, Reason::kNonIncreasingTime);
  EXPECT_EQ(r.violation.point, 2);
  EXPECT_EQ(r.text, "point 2: time_from_start 2 s must be > 2 s (the previous point's time)");
}

TEST_F(ValidationTest, RejectsTrajectoryLongerThanMaxDurationNamingDurationAndBound) {
  // 2^31 s: once accepted, it tracked for 68 years with its progress stuck at 0.
  const auto r = check(trajectory({"j0"}, {point(1.0, {0.1}), point(2147483648.0, {0.2})}));
  EXPECT_EQ(r.violation.reason, Reason::kDurationTooLong);
  EXPECT_EQ(r.violation.point, 1);
  EXPECT_EQ(r.violation.value, 2147483648.0);
  EXPECT_EQ(r.violation.limit, 3600.0);
  EXPECT_STREQ(to_string(r.violation.reason), "duration_too_long");
  EXPECT_EQ(static_cast<int>(Reason::kDurationTooLong), 18);  // the wire code (idl/README.md)
  EXPECT_EQ(r.text,
            "point 1: duration 2147483648 s (time_from_start of the last point) exceeds the limit "
            "3600 s (trajectory.max_duration_s)");
  EXPECT_TRUE(check(trajectory({"j0"}, {point(3600.0, {0.2})})).ok());  // the bound itself
  limits_.max_duration_s = 10.0;
  const auto shorter = check(trajectory({"j0"}, {point(10.5, {0.2})}));
  EXPECT_EQ(shorter.violation.reason, Reason::kDurationTooLong);
  EXPECT_EQ(shorter.violation.limit, 10.0);
}

TEST_F(ValidationTest, RejectsFirstPointAtTimeZero) {
  const auto r = check(trajectory({"j0"}, {point(0.0, {0.0})}));
  EXPECT_EQ(r.violation.reason, Reason::kNonIncreasingTime);
  EXPECT_EQ(r.violation.point, 0);
}

TEST_F(ValidationTest, RejectsPointOutsideSoftLimits) {
  const auto r = check(trajectory({"j0", "j1"}, {point(1.0, {0.0, 0.5}), point(2.0, {0.0, 1.2})}));
  EXPECT_EQ(r.violation.reason, Reason::kPositionLimit);
  EXPECT_EQ(r.violation.point, 1);
  EXPECT_EQ(r.violation.joint, 1);
  EXPECT_FALSE(r.violation.along_path);
  EXPECT_EQ(r.text, "point 1, joint 'j1': position 1.2 at t = 2 s outside the soft limit 1");
}

TEST_F(ValidationTest, RejectsPointVelocityAboveLimit) {
  const auto r = check(trajectory({"j2"}, {point(1.0, {0.0}, {-2.5})}));
  EXPECT_EQ(r.violation.reason, Reason::kVelocityLimit);
  EXPECT_DOUBLE_EQ(r.violation.value, -2.5);
  EXPECT_DOUBLE_EQ(r.violation.limit, 2.0);
}

TEST_F(ValidationTest, RejectsPointAccelerationAboveLimit) {
  const auto r = check(trajectory({"j0"}, {point(1.0, {0.0}, {0.0}, {25.0})}));
  EXPECT_EQ(r.violation.reason, Reason::kAccelerationLimit);
  EXPECT_DOUBLE_EQ(r.violation.value, 25.0);
}

TEST_F(ValidationTest, RejectsSplineThatOvershootsSoftLimitBetweenInLimitPoints) {
  // Both points are inside ±1 rad with |v| < 2 rad/s, but the cubic between them peaks at
  // ≈ 1.195 rad.
  const auto r = check(trajectory({"j0"}, {point(1.0, {0.9}, {1.9}), point(2.0, {0.95}, {0.0})}));
  ASSERT_EQ(r.violation.reason, Reason::kPositionLimit) << r.text;
  EXPECT_TRUE(r.violation.along_path);
  EXPECT_EQ(r.violation.point, 1);
  const double u = (7.3 - 3.5) / 10.8;
  EXPECT_NEAR(r.violation.value, 0.9 + 1.9 * u - 3.65 * u * u + 1.8 * u * u * u, 1e-9);
  EXPECT_NEAR(r.violation.time, 1.0 + u, 1e-9);
  EXPECT_NE(r.text.find("along the spline from point 0"), std::string::npos) << r.text;
}

TEST_F(ValidationTest, RejectsSplineWhoseVelocityExceedsLimitBetweenPointsAtRest) {
  // Positions only: rest at both points; 1 rad in 0.5 s peaks at 15/8 · 1/0.5 = 3.75 rad/s
  // in the middle of the segment, although every point has zero velocity.
  const auto r = check(trajectory({"j0"}, {point(1.0, {0.0}), point(1.5, {1.0})}));
  ASSERT_EQ(r.violation.reason, Reason::kVelocityLimit) << r.text;
  EXPECT_NEAR(r.violation.value, 3.75, 1e-9);
  EXPECT_NEAR(r.violation.time, 1.25, 1e-9);
  EXPECT_EQ(r.text,
            "point 1, joint 'j0': velocity 3.75 at t = 1.25 s along the spline from point 0 "
            "exceeds the limit 2");
}

TEST_F(ValidationTest, RejectsSplineWhoseAccelerationExceedsLimitBetweenPoints) {
  // 0.2 rad in 0.2 s rest to rest: peak velocity 1.875 rad/s (inside), peak acceleration
  // 10/√3 · 0.2/0.04 ≈ 28.9 rad/s² (outside).
  const auto r = check(trajectory({"j1"}, {point(1.0, {0.0}), point(1.2, {0.2})}));
  ASSERT_EQ(r.violation.reason, Reason::kAccelerationLimit) << r.text;
  EXPECT_NEAR(std::abs(r.violation.value), 10.0 / std::sqrt(3.0) * 5.0, 1e-6);
  EXPECT_EQ(r.violation.joint, 1);
}

TEST_F(ValidationTest, RejectsStitchFromCurrentStateThatExceedsAccelerationLimit) {
  // j0 moves at 1.9 rad/s; coming to p = 0 by 0.05 s needs far more than 20 rad/s².
  const std::vector<JointState> start = {{0.0, 1.9, 0.0}, {0.0, 0.0, 0.0}, {0.0, 0.0, 0.0}};
  const auto r = check(trajectory({"j0"}, {point(0.05, {0.0})}), start);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.violation.reason, Reason::kAccelerationLimit);
  EXPECT_EQ(r.violation.point, 0);
  EXPECT_TRUE(r.violation.along_path);
  EXPECT_NE(r.text.find("on the way from the current desired state to point 0"), std::string::npos)
      << r.text;
  // Without the current state, the same trajectory is fine (RT checks it at activation).
  EXPECT_TRUE(check(trajectory({"j0"}, {point(0.05, {0.0})})).ok());
}

TEST_F(ValidationTest, AllowsJointOutsideSoftLimitsToMoveBackIn) {
  const std::vector<JointState> start = {{1.05, 0.0, 0.0}, {0.0, 0.0, 0.0}, {0.0, 0.0, 0.0}};
  const auto r = check(trajectory({"j0"}, {point(2.0, {0.5})}), start);
  EXPECT_TRUE(r.ok()) << r.text;
}

TEST_F(ValidationTest, RejectsNegativeOrMissizedTolerance) {
  auto t = trajectory({"j0", "j1"}, {point(1.0, {0.0, 0.0})});
  t.path_tolerance = {0.1};
  EXPECT_EQ(check(t).violation.reason, Reason::kInvalidTolerance);
  t.path_tolerance = {0.1, -0.2};
  const auto r = check(t);
  EXPECT_EQ(r.violation.reason, Reason::kInvalidTolerance);
  EXPECT_EQ(r.violation.joint, 1);
  t.path_tolerance = {};
  t.goal_time_tolerance = -1.0;
  EXPECT_EQ(check(t).violation.reason, Reason::kInvalidTolerance);
}

TEST_F(ValidationTest, LimitsValidateNamesKeyPathAndValue) {
  EXPECT_NO_THROW(validate(limits_));
  auto bad = limits_;
  bad.joints[2].max_velocity = -1.0;
  try {
    validate(bad);
    FAIL();
  } catch (const base::ConfigError& e) {
    EXPECT_STREQ(e.what(), "trajectory.joints[2].max_velocity: -1 must be > 0");
  }
  bad = limits_;
  bad.joints[1].name = "j0";
  try {
    validate(bad, "daemon.trajectory");
    FAIL();
  } catch (const base::ConfigError& e) {
    EXPECT_STREQ(e.what(), "daemon.trajectory.joints[1].name: \"j0\" is already joints[0]");
  }
  bad = limits_;
  bad.joints[0].max_position = -2.0;
  EXPECT_THROW(validate(bad), base::ConfigError);
  bad = limits_;
  bad.submission_slots = 1;
  EXPECT_THROW(validate(bad), base::ConfigError);
  for (const double d : {0.0, -1.0, std::numeric_limits<double>::infinity(),
                         std::numeric_limits<double>::quiet_NaN(), 86400.5}) {
    bad = limits_;
    bad.max_duration_s = d;
    try {
      validate(bad);
      ADD_FAILURE() << d;
    } catch (const base::ConfigError& e) {
      EXPECT_EQ(std::string(e.what()).rfind("trajectory.max_duration_s: ", 0), 0u) << e.what();
      EXPECT_NE(std::string(e.what()).find("must be in (0, 86400] s"), std::string::npos)
          << e.what();
    }
  }
  bad = limits_;
  bad.max_duration_s = 86400.0;
  EXPECT_NO_THROW(validate(bad));
}

}  // namespace
}  // namespace trocar::trajectory
