#include "trocar/stream/move.hpp"

#include <algorithm>
#include <cmath>

namespace trocar::stream {

double move_duration(double distance, double max_velocity, double max_acceleration,
                     double max_jerk) noexcept {
  // Peaks of the minimum-jerk quintic over distance D in time T: velocity 15/8·D/T (at τ = 1/2),
  // acceleration 10/√3·D/T² (at τ = 1/2 ∓ √3/6), jerk 60·D/T³ (at τ = 0 and 1).
  const double d = std::abs(distance);
  double t = kMinMoveDuration;
  if (max_velocity > 0.0) t = std::max(t, 1.875 * d / max_velocity);
  if (max_acceleration > 0.0)
    t = std::max(t, std::sqrt(10.0 / std::sqrt(3.0) * d / max_acceleration));
  if (max_jerk > 0.0) t = std::max(t, std::cbrt(60.0 * d / max_jerk));
  return t;
}

trajectory::JointTrajectory plan_move(const MoveGoal& goal,
                                      std::span<const trajectory::JointState> origin,
                                      const trajectory::TrajectoryLimits& limits,
                                      std::span<const double> max_jerk) {
  trajectory::JointTrajectory t;
  t.joint_names = goal.joint_names;
  trajectory::TrajectoryPoint point;
  point.positions = goal.positions;
  double duration = kMinMoveDuration;
  for (std::size_t c = 0; c < goal.joint_names.size() && c < goal.positions.size(); ++c) {
    for (std::size_t j = 0; j < limits.joints.size(); ++j) {
      const trajectory::JointLimits& l = limits.joints[j];
      if (l.name != goal.joint_names[c]) continue;
      const double from = j < origin.size() ? origin[j].position : goal.positions[c];
      const double jerk = j < max_jerk.size() && max_jerk[j] > 0.0
                              ? max_jerk[j]
                              : kDefaultJerkPerAcceleration * l.max_acceleration;
      if (std::isfinite(goal.positions[c]) && std::isfinite(from)) {
        duration = std::max(duration, move_duration(goal.positions[c] - from, l.max_velocity,
                                                    l.max_acceleration, jerk));
      }
    }
  }
  // At rest at the goal: with velocities and accelerations given the stitch is the quintic.
  point.velocities.assign(goal.positions.size(), 0.0);
  point.accelerations.assign(goal.positions.size(), 0.0);
  point.time_from_start = duration;
  t.points.push_back(std::move(point));
  return t;
}

}  // namespace trocar::stream
