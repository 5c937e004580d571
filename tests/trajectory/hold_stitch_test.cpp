// A trajectory sent while a hold ramp brakes: it starts where the ramp comes to rest, so a valid
// trajectory is never refused for the ramp's braking acceleration, and the desired state stays
// continuous in position, velocity and acceleration through the ramp and into the stitch.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "test_limits.hpp"
#include "trocar/testing/allocation_counter.hpp"
#include "trocar/trajectory/manager.hpp"

namespace trocar::trajectory {
namespace {

using test::point;
using test::trajectory;

constexpr std::int64_t kPeriodNs = 1'000'000;  // 1 kHz
constexpr double kDt = 1e-3;
constexpr double kMaxVelocity = 2.0;       // test::three_joint_limits()
constexpr double kMaxAcceleration = 20.0;  // also the hold ramp's braking

// One manager driven tick by tick with a perfect follower (measured = last desired).
class Rig {
 public:
  Rig() : limits_(test::three_joint_limits()), manager_(limits_) {}

  void tick() {
    for (std::size_t j = 0; j < 3; ++j) measured_[j] = desired_[j].position;
    now_ += kPeriodNs;
    testing::ScopedAllocationCounter counter;
    ASSERT_EQ(manager_.update(now_, measured_, desired_), UpdateStatus::kOk);
    rt_allocations_ += counter.count();
  }
  void run(int ticks) {
    for (int i = 0; i < ticks; ++i) tick();
  }
  std::vector<Outcome> outcomes() {
    std::vector<Outcome> all;
    Outcome o;
    while (manager_.poll(o)) all.push_back(o);
    return all;
  }

  // j0 at rest at 0.95, near its soft limit 1, then on its way down to −0.5 in 1.5 s. After 0.3 s
  // (at 0.866 rad, −0.74 rad/s, speeding up) the supervisor holds: the ramp brakes at up to
  // +20 rad/s², towards the limit.
  void hold_near_the_limit() {
    tick();
    ASSERT_TRUE(manager_.submit(trajectory({"j0"}, {point(1.0, {0.95})})).accepted);
    run(1100);
    ASSERT_TRUE(manager_.at_rest());
    ASSERT_TRUE(manager_.submit(trajectory({"j0"}, {point(1.5, {-0.5})})).accepted);
    run(301);  // the activation tick, then 0.3 s
    ASSERT_LT(desired_[0].velocity, -0.7);
    held_from_ = desired_[0];
    manager_.abort_all(Reason::kHeld);
    outcomes();
  }

  TrajectoryLimits limits_;
  TrajectoryManager manager_;
  std::int64_t now_ = 1'000'000'000;
  std::vector<double> measured_ = std::vector<double>(3, 0.0);
  std::vector<JointState> desired_ = std::vector<JointState>(3);
  JointState held_from_;
  std::uint64_t rt_allocations_ = 0;
};

// To 0.9 in 1 s: from rest near 0.85 a slow quintic within every limit; from mid-ramp the stitch
// starts with the ramp's +20 rad/s², which alone lifts it by a0·T²·s²(1 − s)³/2 (0.35 rad at
// s = 0.4) beyond the soft limit 1.
JointTrajectory back_near_the_limit() { return trajectory({"j0"}, {point(1.0, {0.9})}); }

// Steps of the desired state of j0 from one tick to the next, and its extremes, while it moves.
struct Continuity {
  double max_position = -1e9;
  double max_abs_velocity = 0.0;
  double max_abs_acceleration = 0.0;
  double max_dp = 0.0;
  double max_dv = 0.0;
  double max_da = 0.0;
  void add(const JointState& previous, const JointState& s) {
    max_position = std::max(max_position, s.position);
    max_abs_velocity = std::max(max_abs_velocity, std::abs(s.velocity));
    max_abs_acceleration = std::max(max_abs_acceleration, std::abs(s.acceleration));
    max_dp = std::max(max_dp, std::abs(s.position - previous.position));
    max_dv = std::max(max_dv, std::abs(s.velocity - previous.velocity));
    max_da = std::max(max_da, std::abs(s.acceleration - previous.acceleration));
  }
};

TEST(HoldStitchTest, TrajectorySentMidHoldRampNearSoftLimitIsAcceptedAndStartsFromTheRampsRest) {
  Rig rig;
  rig.hold_near_the_limit();
  const Segment ramp = stop(rig.held_from_, kMaxAcceleration);
  const int ramp_ticks = static_cast<int>(std::ceil(ramp.duration / kDt));
  const int phase = ramp_ticks / 2;
  rig.run(phase);  // mid-ramp: braking at the full 20 rad/s²
  const JointState mid_ramp = rig.desired_[0];
  ASSERT_GT(mid_ramp.acceleration, 0.95 * kMaxAcceleration);
  ASSERT_LT(mid_ramp.velocity, -0.2);
  // The stitch from the state at this instant breaks the soft limit: what was refused before.
  const std::vector<JointState> now_state = rig.desired_;
  const ValidationResult from_now = validate(back_near_the_limit(), rig.limits_, now_state);
  ASSERT_FALSE(from_now.ok());
  EXPECT_EQ(from_now.violation.reason, Reason::kPositionLimit) << from_now.text;
  EXPECT_NE(from_now.text.find("on the way from the current desired state"), std::string::npos);
  // From where the ramp comes to rest it is valid.
  const JointState rest = ramp.end();
  std::vector<JointState> rest_state = now_state;
  rest_state[0] = rest;
  ASSERT_TRUE(validate(back_near_the_limit(), rig.limits_, rest_state).ok());

  const SubmitResult r = rig.manager_.submit(back_near_the_limit());
  ASSERT_TRUE(r.accepted) << r.text;
  JointState previous = rig.desired_[0];
  Continuity c;
  int ticks = 0;
  std::vector<Outcome> all;
  while (all.empty() && ticks < 2000) {
    rig.tick();
    ++ticks;
    c.add(previous, rig.desired_[0]);
    previous = rig.desired_[0];
    all = rig.outcomes();
  }
  ASSERT_EQ(all.size(), 1u);
  EXPECT_EQ(all[0].id, r.id);
  EXPECT_EQ(all[0].kind, OutcomeKind::kSucceeded) << rig.manager_.describe(all[0]);
  EXPECT_NEAR(rig.desired_[0].position, 0.9, 1e-9);
  EXPECT_LE(c.max_position, 0.9 + 1e-9);  // no overshoot: a quintic from rest
  EXPECT_LE(c.max_abs_velocity, kMaxVelocity * (1 + 1e-9));
  EXPECT_LE(c.max_abs_acceleration, kMaxAcceleration * (1 + 1e-9));
  EXPECT_LE(c.max_dv, kMaxAcceleration * kDt * 1.001);  // no velocity step
  EXPECT_LT(c.max_da, 2.0);                             // no acceleration step (about 20)
  // It took the rest of the ramp plus its 1 s.
  EXPECT_GE(ticks, 1000 + (ramp_ticks - phase) - 2);
  EXPECT_LE(ticks, 1000 + (ramp_ticks - phase) + 2);
  EXPECT_EQ(rig.rt_allocations_, 0u);
}

TEST(HoldStitchTest, FutureStartFallingWithinAHoldRampWaitsForItsRestInsteadOfBeingRejected) {
  Rig rig;
  rig.hold_near_the_limit();
  JointTrajectory t = back_near_the_limit();
  const int phase = static_cast<int>(stop(rig.held_from_, kMaxAcceleration).duration / kDt) / 2;
  t.start_time_ns = rig.now_ + phase * kPeriodNs;  // mid-ramp: the RT side stitches it then
  const SubmitResult r = rig.manager_.submit(t);
  ASSERT_TRUE(r.accepted) << r.text;
  rig.run(phase);
  EXPECT_TRUE(rig.manager_.tracking());
  EXPECT_TRUE(rig.outcomes().empty());  // not rejected at activation
  rig.run(1200);
  const auto all = rig.outcomes();
  ASSERT_EQ(all.size(), 1u);
  EXPECT_EQ(all[0].kind, OutcomeKind::kSucceeded) << rig.manager_.describe(all[0]);
  EXPECT_NEAR(rig.desired_[0].position, 0.9, 1e-9);
}

// Over every phase of the ramp (each tick from the hold to its rest and a little after), and for
// an immediate start (checked by submit()) as for a future start at that phase (checked by the RT
// side at activation): every trajectory valid from the ramp's rest is accepted and succeeds.
TEST(HoldStitchTest, SweepOverTheHoldRampPhaseRefusesNoValidTrajectory) {
  const Segment ramp = [] {
    Rig rig;
    rig.hold_near_the_limit();
    return stop(rig.held_from_, kMaxAcceleration);
  }();
  const int ramp_ticks = static_cast<int>(std::ceil(ramp.duration / kDt));
  int valid = 0, refused = 0, refused_from_now = 0, not_succeeded = 0;
  Continuity c;
  for (int future = 0; future < 2; ++future) {
    for (int phase = 0; phase <= ramp_ticks + 5; ++phase) {
      Rig rig;
      rig.hold_near_the_limit();
      JointTrajectory t = back_near_the_limit();
      std::vector<JointState> rest_state = rig.desired_;
      rest_state[0] = ramp.end();
      if (!validate(t, rig.limits_, rest_state).ok()) continue;
      ++valid;
      if (future) {
        t.start_time_ns = rig.now_ + phase * kPeriodNs;
      } else {
        rig.run(phase);
      }
      // The stitch from the desired state at the start instant, as it was built before.
      const Segment& s = ramp;
      std::vector<JointState> at_start = rig.desired_;
      at_start[0] = s.at(phase * kDt);
      if (!validate(t, rig.limits_, at_start).ok()) ++refused_from_now;

      const SubmitResult r = rig.manager_.submit(t);
      if (!r.accepted) {
        ++refused;
        ADD_FAILURE() << "phase " << phase << (future ? " (future start)" : "") << ": " << r.text;
        continue;
      }
      JointState previous = rig.desired_[0];
      std::vector<Outcome> all;
      for (int i = 0; i < 1500 && all.empty(); ++i) {
        rig.tick();
        c.add(previous, rig.desired_[0]);
        previous = rig.desired_[0];
        all = rig.outcomes();
      }
      if (all.size() != 1 || all[0].kind != OutcomeKind::kSucceeded) {
        ++not_succeeded;
        if (!all.empty() && all[0].kind == OutcomeKind::kRejected) ++refused;
        ADD_FAILURE() << "phase " << phase << (future ? " (future start)" : "") << ": "
                      << (all.empty() ? "no outcome" : rig.manager_.describe(all[0]));
      }
      EXPECT_EQ(rig.rt_allocations_, 0u);
    }
  }
  EXPECT_EQ(valid, 2 * (ramp_ticks + 6));
  // Most phases of the ramp broke a limit with a stitch from the state at that instant.
  EXPECT_GE(refused_from_now, ramp_ticks);
  EXPECT_EQ(refused, 0);
  EXPECT_EQ(not_succeeded, 0);
  EXPECT_LE(c.max_position, 0.95 + 1e-9);  // the ramps' start; the stitches stay below 0.9
  EXPECT_LE(c.max_abs_velocity, kMaxVelocity * (1 + 1e-9));
  EXPECT_LE(c.max_abs_acceleration, kMaxAcceleration * (1 + 1e-9));
  EXPECT_LE(c.max_dp, kMaxVelocity * kDt * 1.001);
  EXPECT_LE(c.max_dv, kMaxAcceleration * kDt * 1.001);
  EXPECT_LT(c.max_da, 2.0);
  std::printf(
      "[ hold-stitch ] ramp %d ticks; %d valid trajectories over its phases: %d refused "
      "(%d would break a limit stitched from the state at their start), max |a| %.3f, "
      "max |Δa| per tick %.3f\n",
      ramp_ticks, valid, refused, refused_from_now, c.max_abs_acceleration, c.max_da);
}

// j0 and j1 as in hold_near_the_limit(), j1 on the way down from 0.95; after 0.3 s a trajectory
// for j0 alone replaces that motion, so j1 brakes on its own hold ramp (towards the limit) while
// j0 goes on moving. Then a trajectory for both: j0 from its motion, j1 from its ramp's rest.
void ramp_j1_while_j0_moves(Rig& rig) {
  rig.tick();
  ASSERT_TRUE(rig.manager_.submit(trajectory({"j0", "j1"}, {point(1.0, {0.0, 0.95})})).accepted);
  rig.run(1100);
  ASSERT_TRUE(rig.manager_.submit(trajectory({"j0", "j1"}, {point(1.5, {0.5, -0.5})})).accepted);
  rig.run(301);
  ASSERT_LT(rig.desired_[1].velocity, -0.7);
  rig.held_from_ = rig.desired_[1];
  ASSERT_TRUE(rig.manager_.submit(trajectory({"j0"}, {point(1.0, {0.6})})).accepted);
  rig.tick();  // j1 is no longer named: its hold ramp starts
  rig.outcomes();
}

JointTrajectory both_back() { return trajectory({"j0", "j1"}, {point(1.0, {0.6, 0.9})}); }

TEST(HoldStitchTest, ReplacementTakingOverAJointOnItsHoldRampStartsThatJointFromTheRampsRest) {
  int phases = 0, refused = 0, refused_from_now = 0;
  Continuity c;
  const int ramp_ticks = 62;
  for (int phase = 0; phase <= ramp_ticks + 5; ++phase) {
    Rig rig;
    ramp_j1_while_j0_moves(rig);
    rig.run(phase);
    ASSERT_TRUE(rig.manager_.tracking());
    ++phases;
    if (!validate(both_back(), rig.limits_, std::vector<JointState>(rig.desired_)).ok()) {
      ++refused_from_now;
    }
    const SubmitResult r = rig.manager_.submit(both_back());
    if (!r.accepted) {
      ++refused;
      ADD_FAILURE() << "phase " << phase << ": " << r.text;
      continue;
    }
    JointState previous = rig.desired_[1];
    std::vector<Outcome> all;
    for (int i = 0; i < 1500 && (all.empty() || all.back().id != r.id); ++i) {
      rig.tick();
      c.add(previous, rig.desired_[1]);
      previous = rig.desired_[1];
      for (const Outcome& o : rig.outcomes()) all.push_back(o);
    }
    ASSERT_FALSE(all.empty());
    EXPECT_EQ(all.back().id, r.id);
    if (all.back().kind != OutcomeKind::kSucceeded) {
      ++refused;
      ADD_FAILURE() << "phase " << phase << ": " << rig.manager_.describe(all.back());
    }
    EXPECT_NEAR(rig.desired_[1].position, 0.9, 1e-9);
    EXPECT_EQ(rig.rt_allocations_, 0u);
  }
  EXPECT_GE(refused_from_now, phases / 3);  // what the stitch from mid-ramp did
  EXPECT_EQ(refused, 0);
  EXPECT_LE(c.max_position, 0.95 + 1e-9);
  EXPECT_LE(c.max_abs_velocity, kMaxVelocity * (1 + 1e-9));
  EXPECT_LE(c.max_abs_acceleration, kMaxAcceleration * (1 + 1e-9));
  EXPECT_LE(c.max_dv, kMaxAcceleration * kDt * 1.001);
  EXPECT_LT(c.max_da, 2.0);
  std::printf(
      "[ hold-stitch ] replacement over %d ramp phases: %d refused (%d would break a limit "
      "stitched from the state at their start), max |a| %.3f, max |Δa| per tick %.3f\n",
      phases, refused, refused_from_now, c.max_abs_acceleration, c.max_da);
}

}  // namespace
}  // namespace trocar::trajectory
