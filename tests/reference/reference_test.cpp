#include "trocar/reference/reference.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace trocar::reference {
namespace {

std::vector<ReferenceSample> run(ReferenceConfig c, int steps, double dt = 1e-3) {
  Reference r(c, dt);
  std::vector<ReferenceSample> out;
  for (int k = 0; k < steps; ++k) out.push_back(r.next());
  return out;
}

TEST(ReferenceTest, RawSquareAndSawtoothHaveThePapersShapes) {
  ReferenceConfig c;
  c.variant = Variant::kRaw;
  c.amplitude = 0.5;
  c.period = 2.0;
  c.shape = Shape::kSquare;
  Reference sq(c, 1e-3);
  EXPECT_DOUBLE_EQ(sq.raw(0.2).position, 0.5);
  EXPECT_DOUBLE_EQ(sq.raw(1.2).position, -0.5);
  c.shape = Shape::kSawtooth;
  Reference saw(c, 1e-3);
  EXPECT_DOUBLE_EQ(saw.raw(0.0).position, -0.5);
  EXPECT_DOUBLE_EQ(saw.raw(1.0).position, 0.0);
  EXPECT_DOUBLE_EQ(saw.raw(1.0).velocity, 0.5);
}

TEST(ReferenceTest, SmoothedJerkAndSnapAreTheDerivativesOfTheAcceleration) {
  // Instant timing: θ̈d, jerk and snap are the prefilter's states at the tick, so the central
  // differences of θ̈d and of the jerk must match them to O(T²) away from the square's steps.
  ReferenceConfig c;
  c.shape = Shape::kSquare;
  c.timing = Timing::kInstant;
  const double dt = 1e-3;
  const auto s = run(c, 1900, dt);
  double peak_jerk = 0.0, peak_snap = 0.0, jerk_err = 0.0, snap_err = 0.0;
  for (std::size_t k = 1003; k + 2 < s.size(); ++k) {  // after the step at t = 1 s
    peak_jerk = std::max(peak_jerk, std::abs(s[k].jerk));
    peak_snap = std::max(peak_snap, std::abs(s[k].snap));
    jerk_err = std::max(
        jerk_err, std::abs((s[k + 1].acceleration - s[k - 1].acceleration) / (2 * dt) - s[k].jerk));
    snap_err = std::max(snap_err, std::abs((s[k + 1].jerk - s[k - 1].jerk) / (2 * dt) - s[k].snap));
  }
  // A unit step through ω⁴/(s+ω)⁴ with ω = 25: peak jerk ≈ 2.6e3 for the 1 rad step, snap ≈ ω⁴.
  EXPECT_GT(peak_jerk, 1000.0);
  EXPECT_GT(peak_snap, 1.0e5);
  EXPECT_LT(jerk_err, 5e-3 * peak_jerk);
  EXPECT_LT(snap_err, 2e-2 * peak_snap);
}

TEST(ReferenceTest, SmoothedSquareIsContinuousAndSettlesOnThePlateau) {
  ReferenceConfig c;
  c.shape = Shape::kSquare;
  const auto s = run(c, 4000);
  double max_jump = 0.0;
  for (std::size_t k = 1; k < s.size(); ++k) {
    max_jump = std::max(max_jump, std::abs(s[k].position - s[k - 1].position));
  }
  // The raw square jumps 1 rad; the 4th-order prefilter (ω = 25 rad/s) moves < 0.01 rad per ms.
  EXPECT_LT(max_jump, 0.01);
  EXPECT_NEAR(s[990].position, 0.5, 1e-3) << "settled before the next edge";
  EXPECT_NEAR(s[1990].position, -0.5, 1e-3);
}

TEST(ReferenceTest, InstantDerivativesAreThePrefilterStates) {
  ReferenceConfig c;
  c.shape = Shape::kSawtooth;
  const double dt = 1e-3;
  const auto s = run(c, 3000, dt);
  // Central differences of the position agree with the stated velocity to O(dt²).
  for (std::size_t k = 1000; k < 2900; k += 97) {
    const double v = (s[k + 1].position - s[k - 1].position) / (2 * dt);
    EXPECT_NEAR(s[k].velocity, v, 1e-3) << k;
    const double a = (s[k + 1].velocity - s[k - 1].velocity) / (2 * dt);
    EXPECT_NEAR(s[k].acceleration, a, 0.05) << k;
  }
}

TEST(ReferenceTest, SampledTimingGivesBackwardDifferenceVelocityAndForwardMeanAcceleration) {
  ReferenceConfig c;
  c.shape = Shape::kSquare;
  c.timing = Timing::kSampled;
  const double dt = 1e-3;
  const auto s = run(c, 3000, dt);
  ReferenceConfig ci = c;
  ci.timing = Timing::kInstant;
  const auto inst = run(ci, 3000, dt);
  double max_diff = 0.0;
  for (std::size_t k = 1; k < 2999; ++k) {
    ASSERT_DOUBLE_EQ(s[k].position, inst[k].position) << "timing must not change θd";
    // θ̇d(k) = (θd(k) − θd(k−1))/T.
    EXPECT_NEAR(s[k].velocity, (s[k].position - s[k - 1].position) / dt, 1e-9) << k;
    // θ̈d(k) = (θ̇d(k+1) − θ̇d(k))/T with the prefilter's (instant) velocities: the exact mean
    // acceleration over the coming tick.
    EXPECT_NEAR(s[k].acceleration, (inst[k + 1].velocity - inst[k].velocity) / dt, 1e-9) << k;
    max_diff = std::max(max_diff, std::abs(s[k].velocity - inst[k].velocity));
  }
  EXPECT_GT(max_diff, 1e-3) << "sampled and instant velocities must differ during motion";
}

TEST(ReferenceTest, ParsesNamesAndRejectsUnknown) {
  Shape sh{};
  EXPECT_TRUE(parse("sawtooth", sh));
  EXPECT_EQ(sh, Shape::kSawtooth);
  EXPECT_FALSE(parse("triangle", sh));
  Timing t{};
  EXPECT_TRUE(parse("sampled", t));
  EXPECT_EQ(t, Timing::kSampled);
  EXPECT_FALSE(parse("late", t));
}

}  // namespace
}  // namespace trocar::reference
