#pragma once
/// @file
/// Trajectory files for `trocarctl send --file` (strict: any malformed input is refused with the
/// file, line/key and the reason; the daemon then checks the semantics — joints, limits, times).
///
/// CSV: a header `time_from_start,<joint>,...[,<joint>.velocity,...][,<joint>.acceleration,...]`,
/// one row per point; `#` starts a comment line; velocities/accelerations for all joints or none.
/// YAML: `joint_names: [..]` and `points:` of `{time_from_start, positions, velocities?,
/// accelerations?}`; unknown keys are refused.

#include <string>

#include "trocar/trajectory/trajectory.hpp"

namespace trocar::ctl {

/// Reads a .csv, .yaml or .yml file. @throws CtlError(kExitUsage) naming what and why.
trajectory::JointTrajectory load_trajectory_file(const std::string& path);
trajectory::JointTrajectory parse_trajectory_csv(const std::string& text,
                                                 const std::string& source);
trajectory::JointTrajectory parse_trajectory_yaml(const std::string& text,
                                                  const std::string& source);

}  // namespace trocar::ctl
