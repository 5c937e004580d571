#pragma once
/// @file
/// CRTK's `move`: one goal, and the daemon makes the motion. A move becomes a one-point
/// trajectory whose only segment is the trajectory follower's stitch from the set point to the
/// goal: the quintic that joins (p, v, a) now to (goal, 0, 0) — from rest, the minimum-jerk
/// profile 10τ³ − 15τ⁴ + 6τ⁵. Its duration is the shortest for which that profile, from rest,
/// keeps every named joint within its max_velocity (peak 1.875·D/T), max_acceleration
/// (5.7735·D/T²) and max_jerk (60·D/T³, at the ends), D the joint's distance; the joints arrive
/// together. From a moving set point the follower's stitch check (submit() and again at the tick)
/// refuses a goal the limits cannot reach in that time. Not time-optimal (a seven-phase
/// jerk-limited profile is up to ~1.5× faster); smooth, and checked by the same code as every
/// trajectory. Non-RT.

#include <span>
#include <string>
#include <vector>

#include "trocar/trajectory/limits.hpp"
#include "trocar/trajectory/polynomial.hpp"
#include "trocar/trajectory/trajectory.hpp"

namespace trocar::stream {

/// Shortest move a goal gets [s] (a goal at the set point still makes one short, checked move).
inline constexpr double kMinMoveDuration = 0.01;

/// A move's goal: some of the arm's joints (the others hold).
struct MoveGoal {
  std::vector<std::string> joint_names;
  std::vector<double> positions;  ///< one per name
};

/// Jerk bound of joints whose max_jerk is 0 (unbounded in the config): this many times their
/// max_acceleration per second.
inline constexpr double kDefaultJerkPerAcceleration = 20.0;

/// The trajectory that performs `goal` from `origin` (per joint of the loop, the state a
/// trajectory starting now is stitched from: trajectory::stitch_origin()). Names, sizes, finite
/// values and soft limits are checked by the follower's submit() as for any trajectory; a name
/// this arm does not have gets a duration from no joint (submit() refuses it). `max_jerk`: per
/// joint of the loop, ≤ 0 for kDefaultJerkPerAcceleration · max_acceleration.
[[nodiscard]] trajectory::JointTrajectory plan_move(const MoveGoal& goal,
                                                    std::span<const trajectory::JointState> origin,
                                                    const trajectory::TrajectoryLimits& limits,
                                                    std::span<const double> max_jerk = {});

/// The duration plan_move() gives a rest-to-rest move of `distance` within the three bounds.
[[nodiscard]] double move_duration(double distance, double max_velocity, double max_acceleration,
                                   double max_jerk) noexcept;

}  // namespace trocar::stream
