#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "test_limits.hpp"
#include "trocar/trajectory/plan.hpp"

namespace trocar::trajectory {
namespace {

using test::point;
using test::trajectory;

// Position of joint j at time t (t ≥ time(0)) read from the plan's segments.
double position_at(const Plan& plan, std::size_t j, double t) {
  std::size_t k = 0;
  while (k + 2 < plan.point_count() && t >= plan.time(k + 1)) ++k;
  return plan.segment(k, j).at(t - plan.time(k)).position;
}

// One-sided second differences of the position on each side of t: both estimate a(t) to O(h), so
// a jump in acceleration at t shows as a difference of the jump's size.
struct Sides {
  double v_left, v_right, a_left, a_right;
};
Sides one_sided(const Plan& plan, std::size_t j, double t, double h) {
  const auto p = [&](double x) { return position_at(plan, j, x); };
  // Evaluate the left side on the segment that ends at t (position_at picks the right one there).
  std::size_t k = 0;
  while (k + 2 < plan.point_count() && t - 0.5 * h >= plan.time(k + 1)) ++k;
  const Segment& left = plan.segment(k, j);
  const double tl = t - plan.time(k);
  const auto pl = [&](double x) { return left.at(x).position; };
  Sides s;
  s.v_left = (3 * pl(tl) - 4 * pl(tl - h) + pl(tl - 2 * h)) / (2 * h);
  s.v_right = (-3 * p(t) + 4 * p(t + h) - p(t + 2 * h)) / (2 * h);
  s.a_left = (pl(tl) - 2 * pl(tl - h) + pl(tl - 2 * h)) / (h * h);
  s.a_right = (p(t) - 2 * p(t + h) + p(t + 2 * h)) / (h * h);
  return s;
}

class InterpolationTest : public ::testing::Test {
 protected:
  TrajectoryLimits limits_ = test::three_joint_limits();
  Plan plan_{16, 3};

  void prepare_ok(const JointTrajectory& t) {
    const Violation v = prepare(t, limits_, {}, plan_);
    ASSERT_TRUE(v.ok()) << describe(v, limits_, t.joint_names);
  }
};

TEST_F(InterpolationTest, QuinticSegmentsAreC2ContinuousAtJoinsMeasuredNumerically) {
  prepare_ok(trajectory({"j0", "j1"}, {point(0.5, {0.0, 0.1}, {0.3, -0.2}, {1.0, 0.5}),
                                       point(1.0, {0.2, 0.0}, {0.5, -0.1}, {-2.0, 1.5}),
                                       point(1.6, {0.5, 0.05}, {0.2, 0.3}, {3.0, -1.0}),
                                       point(2.4, {0.4, 0.3}, {0.0, 0.0}, {0.0, 0.0})}));
  EXPECT_EQ(plan_.profile(), Profile::kQuintic);
  constexpr double h = 1e-4;
  for (std::size_t j = 0; j < 2; ++j) {
    for (std::size_t k = 1; k + 1 < plan_.point_count(); ++k) {
      const double t = plan_.time(k);
      // Analytically: end of segment k−1 equals start of segment k.
      const JointState l = plan_.segment(k - 1, j).end();
      const JointState r = plan_.segment(k, j).at(0.0);
      EXPECT_NEAR(l.position, r.position, 1e-12);
      EXPECT_NEAR(l.velocity, r.velocity, 1e-11);
      EXPECT_NEAR(l.acceleration, r.acceleration, 1e-9);
      // Numerically from positions alone: accelerations of several rad/s² agree to O(h·jerk).
      const Sides s = one_sided(plan_, j, t, h);
      EXPECT_NEAR(s.v_left, s.v_right, 1e-5) << "joint " << j << " join " << k;
      EXPECT_NEAR(s.a_left, s.a_right, 0.05) << "joint " << j << " join " << k;
      EXPECT_NEAR(s.a_right, plan_.knot(k, j).acceleration, 0.05);
    }
  }
}

TEST_F(InterpolationTest, SplinePassesThroughEveryPointAtItsTime) {
  prepare_ok(trajectory(
      {"j2"}, {point(0.5, {0.1}, {0.0}), point(1.0, {0.3}, {0.2}), point(2.0, {-0.2}, {0.0})}));
  EXPECT_EQ(plan_.profile(), Profile::kCubic);
  EXPECT_NEAR(plan_.segment(0, 2).at(0).position, 0.1, 1e-12);
  EXPECT_NEAR(plan_.segment(0, 2).end().position, 0.3, 1e-12);
  EXPECT_NEAR(plan_.segment(1, 2).end().position, -0.2, 1e-12);
  EXPECT_NEAR(plan_.segment(1, 2).end().velocity, 0.0, 1e-12);
}

TEST_F(InterpolationTest, CubicProfileIsC1AndItsStitchEndsWithTheFirstSegmentsAcceleration) {
  prepare_ok(trajectory(
      {"j0"}, {point(0.5, {0.0}, {0.0}), point(1.0, {0.3}, {0.5}), point(1.5, {0.4}, {0.0})}));
  const JointState l = plan_.segment(0, 0).end();
  const JointState r = plan_.segment(1, 0).at(0);
  EXPECT_NEAR(l.position, r.position, 1e-12);
  EXPECT_NEAR(l.velocity, r.velocity, 1e-12);
  // Acceleration jumps at a cubic join (C¹ only, as documented): here from −3.2 to −1.6 rad/s².
  EXPECT_GT(std::abs(l.acceleration - r.acceleration), 1.0);
  EXPECT_NEAR(plan_.knot(0, 0).acceleration, 2.0 * plan_.segment(0, 0).c[2], 1e-12);
}

TEST_F(InterpolationTest, PositionsOnlyProfileIsSmoothC2AndEndsAtRest) {
  prepare_ok(trajectory({"j1"}, {point(0.5, {0.0}), point(1.0, {0.2}), point(1.5, {0.5}),
                                 point(2.0, {0.6}), point(2.5, {0.3})}));
  EXPECT_EQ(plan_.profile(), Profile::kPositionsOnly);
  constexpr double h = 1e-4;
  for (std::size_t k = 1; k + 1 < plan_.point_count(); ++k) {
    const Sides s = one_sided(plan_, 1, plan_.time(k), h);
    EXPECT_NEAR(s.v_left, s.v_right, 1e-5);  // no linear kink
    EXPECT_NEAR(s.a_left, s.a_right, 0.05);
  }
  // Monotone rise: velocity estimates positive where the points rise on both sides …
  EXPECT_GT(plan_.knot(1, 1).velocity, 0.0);
  EXPECT_GT(plan_.knot(2, 1).velocity, 0.0);
  // … zero at the local maximum (point 3) and at the end.
  EXPECT_EQ(plan_.knot(3, 1).velocity, 0.0);
  EXPECT_EQ(plan_.end_state(1).velocity, 0.0);
  EXPECT_NEAR(plan_.end_state(1).acceleration, 0.0, 1e-9);
  // No overshoot above the maximum point 0.6.
  EXPECT_LE(range(plan_.segment(2, 1), Quantity::kPosition).max, 0.6 + 1e-12);
  EXPECT_LE(range(plan_.segment(3, 1), Quantity::kPosition).max, 0.6 + 1e-12);
}

TEST_F(InterpolationTest, StitchJoinsCurrentStateToFirstPointWithPvaContinuous) {
  prepare_ok(trajectory({"j0", "j1"}, {point(0.5, {0.3, -0.2}, {0.1, 0.0}, {0.0, 0.0}),
                                       point(1.0, {0.4, -0.2}, {0.0, 0.0}, {0.0, 0.0})}));
  const std::vector<JointState> current = {{0.1, 0.4, -1.0}, {-0.1, -0.3, 2.0}, {0.0, 0.0, 0.0}};
  std::vector<Segment> out(3);
  ASSERT_TRUE(stitch(plan_, current, limits_, out).ok());
  for (std::size_t j = 0; j < 2; ++j) {
    EXPECT_NEAR(out[j].at(0).position, current[j].position, 1e-12);
    EXPECT_NEAR(out[j].at(0).velocity, current[j].velocity, 1e-12);
    EXPECT_NEAR(out[j].at(0).acceleration, current[j].acceleration, 1e-12);
    const JointState end = out[j].end();
    const JointState next = plan_.segment(0, j).at(0);
    EXPECT_NEAR(end.position, next.position, 1e-12);
    EXPECT_NEAR(end.velocity, next.velocity, 1e-11);
    EXPECT_NEAR(end.acceleration, next.acceleration, 1e-9);
  }
}

}  // namespace
}  // namespace trocar::trajectory
