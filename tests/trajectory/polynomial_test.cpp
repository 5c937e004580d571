#include "trocar/trajectory/polynomial.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace trocar::trajectory {
namespace {

TEST(PolynomialTest, QuinticMatchesBothBoundaryStatesExactly) {
  const JointState from{0.1, 0.5, -2.0};
  const JointState to{0.7, -0.3, 1.5};
  const Segment s = quintic(from, to, 0.8);
  const JointState a = s.at(0.0);
  const JointState b = s.at(0.8);
  EXPECT_NEAR(a.position, 0.1, 1e-12);
  EXPECT_NEAR(a.velocity, 0.5, 1e-12);
  EXPECT_NEAR(a.acceleration, -2.0, 1e-12);
  EXPECT_NEAR(b.position, 0.7, 1e-12);
  EXPECT_NEAR(b.velocity, -0.3, 1e-12);
  EXPECT_NEAR(b.acceleration, 1.5, 1e-11);
}

TEST(PolynomialTest, CubicMatchesPositionsAndVelocities) {
  const Segment s = cubic(0.2, 1.0, -0.4, 0.5, 1.5);
  EXPECT_NEAR(s.at(0).position, 0.2, 1e-12);
  EXPECT_NEAR(s.at(0).velocity, 1.0, 1e-12);
  EXPECT_NEAR(s.end().position, -0.4, 1e-12);
  EXPECT_NEAR(s.end().velocity, 0.5, 1e-12);
}

TEST(PolynomialTest, RangeFindsInteriorExtremaOfRestToRestQuinticExactly) {
  // 0 → 1 in 1 s at rest: peak velocity 15/8 at t = 0.5, peak acceleration 10/√3 at
  // t = 1/2 − √3/6 (minimum-jerk profile).
  const Segment s = quintic({0, 0, 0}, {1, 0, 0}, 1.0);
  const Range v = range(s, Quantity::kVelocity);
  EXPECT_NEAR(v.max, 15.0 / 8.0, 1e-12);
  EXPECT_NEAR(v.max_at, 0.5, 1e-9);
  EXPECT_NEAR(v.min, 0.0, 1e-12);
  const Range a = range(s, Quantity::kAcceleration);
  EXPECT_NEAR(a.max, 10.0 / std::sqrt(3.0), 1e-9);
  EXPECT_NEAR(a.max_at, 0.5 - std::sqrt(3.0) / 6.0, 1e-9);
  EXPECT_NEAR(a.min, -10.0 / std::sqrt(3.0), 1e-9);
  const Range p = range(s, Quantity::kPosition);
  EXPECT_NEAR(p.min, 0.0, 1e-12);
  EXPECT_NEAR(p.max, 1.0, 1e-12);
}

TEST(PolynomialTest, RangeFindsOvershootOfCubicBetweenEndpoints) {
  // p(u) = 0.9 + 1.9u − 3.65u² + 1.8u³: endpoints 0.9 and 0.95, interior maximum at
  // u = (7.3 − √12.25)/10.8.
  const Segment s = cubic(0.9, 1.9, 0.95, 0.0, 1.0);
  const double u = (7.3 - 3.5) / 10.8;
  const Range p = range(s, Quantity::kPosition);
  EXPECT_NEAR(p.max_at, u, 1e-9);
  EXPECT_NEAR(p.max, 0.9 + 1.9 * u - 3.65 * u * u + 1.8 * u * u * u, 1e-12);
  EXPECT_GT(p.max, 1.19);
}

TEST(PolynomialTest, StopFromConstantVelocityTakesOnePointFiveVOverAAndEndsAtRest) {
  const JointState from{0.2, 1.5, 0.0};
  const Segment s = stop(from, 10.0);
  EXPECT_NEAR(s.duration, 1.5 * 1.5 / 10.0, 1e-9);
  EXPECT_NEAR(s.at(0).position, 0.2, 1e-15);
  EXPECT_NEAR(s.at(0).velocity, 1.5, 1e-15);
  EXPECT_NEAR(s.at(0).acceleration, 0.0, 1e-12);
  const JointState end = s.end();
  EXPECT_NEAR(end.position, 0.2 + 1.5 * s.duration / 2.0, 1e-12);
  EXPECT_NEAR(end.velocity, 0.0, 1e-12);
  EXPECT_NEAR(end.acceleration, 0.0, 1e-9);
  const Range a = range(s, Quantity::kAcceleration);
  EXPECT_LE(std::max(-a.min, a.max), 10.0 * (1 + 1e-9));
  EXPECT_NEAR(a.min, -10.0, 1e-6);  // uses the limit, not less
  const Range v = range(s, Quantity::kVelocity);
  EXPECT_GE(v.min, -1e-12);  // never reverses
}

TEST(PolynomialTest, StopFromAcceleratingStateKeepsAccelerationContinuousAndWithinLimit) {
  const JointState from{0.0, 1.0, 5.0};
  const Segment s = stop(from, 10.0);
  EXPECT_NEAR(s.at(0).acceleration, 5.0, 1e-12);
  const Range a = range(s, Quantity::kAcceleration);
  EXPECT_LE(std::max(-a.min, a.max), 10.0 * (1 + 1e-9));
  EXPECT_NEAR(s.end().velocity, 0.0, 1e-12);
  EXPECT_NEAR(s.end().position, s.duration / 2.0 + 5.0 * s.duration * s.duration / 12.0, 1e-12);
}

TEST(PolynomialTest, StopAtRestIsConstant) {
  const Segment s = stop({0.3, 0.0, 0.0}, 10.0);
  EXPECT_EQ(s.duration, 0.0);
  EXPECT_EQ(s.at(5.0).position, 0.3);
}

}  // namespace
}  // namespace trocar::trajectory
