#pragma once
/// @file
/// Configuration of trajectory following: the joints (in the daemon's joint order) with their soft
/// limits and default tolerances, plus the sizes everything is preallocated for. Plain structs
/// with defaults; the YAML loader fills them and calls validate().

#include <cstddef>
#include <string>
#include <vector>

#include "trocar/base/config_error.hpp"

namespace trocar::trajectory {

/// One joint as trajectories see it.
struct JointLimits {
  std::string name;
  double min_position = -1.0;      ///< soft limit [rad] (or [m]); the spline must stay inside.
  double max_position = 1.0;       ///< soft limit [rad] (or [m]).
  double max_velocity = 2.0;       ///< |v| limit along the spline [rad/s].
  double max_acceleration = 20.0;  ///< |a| limit along the spline [rad/s²]; also the hold rate.
  /// |desired − measured| above this while moving aborts the trajectory and holds; 0: unchecked.
  double path_tolerance = 0.1;
  /// |final − measured| at most this for success; 0: any position counts as reached.
  double goal_tolerance = 0.01;
};

/// Everything trajectory following needs to be preallocated and checked.
struct TrajectoryLimits {
  std::vector<JointLimits> joints;  ///< the daemon's joints, in its order.
  std::size_t max_points = 256;     ///< most points a trajectory may have.
  /// Time after the last point within which the goal tolerance must be met [s]; 0: at the end.
  double goal_time_tolerance = 0.5;
  /// Longest trajectory accepted: time_from_start of its last point [s]. Bounds the time a client
  /// can tie the arm to one trajectory, and keeps the times' nanosecond arithmetic exact.
  double max_duration_s = 3600.0;
  /// Trajectories in flight at once (active + pending + submitted, not yet seen by RT); each owns a
  /// preallocated buffer of max_points × joints. At least 2.
  std::size_t submission_slots = 4;
};

/// Checks the config. @throws base::ConfigError naming the key path and value, e.g.
/// "trajectory.joints[2].max_velocity: -1 must be > 0".
void validate(const TrajectoryLimits& limits, const std::string& path = "trajectory");

}  // namespace trocar::trajectory
