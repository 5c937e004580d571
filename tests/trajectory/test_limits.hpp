#pragma once
// Shared fixtures of the trajectory tests: three joints with soft limits ±1 rad, 2 rad/s,
// 20 rad/s².

#include <string>
#include <vector>

#include "trocar/trajectory/limits.hpp"
#include "trocar/trajectory/trajectory.hpp"

namespace trocar::trajectory::test {

inline TrajectoryLimits three_joint_limits() {
  TrajectoryLimits limits;
  for (const char* name : {"j0", "j1", "j2"}) {
    JointLimits j;
    j.name = name;
    j.min_position = -1.0;
    j.max_position = 1.0;
    j.max_velocity = 2.0;
    j.max_acceleration = 20.0;
    j.path_tolerance = 0.1;
    j.goal_tolerance = 0.01;
    limits.joints.push_back(j);
  }
  limits.max_points = 16;
  limits.goal_time_tolerance = 0.5;
  limits.submission_slots = 4;
  return limits;
}

inline TrajectoryPoint point(double t, std::vector<double> p, std::vector<double> v = {},
                             std::vector<double> a = {}) {
  TrajectoryPoint pt;
  pt.time_from_start = t;
  pt.positions = std::move(p);
  pt.velocities = std::move(v);
  pt.accelerations = std::move(a);
  return pt;
}

inline JointTrajectory trajectory(std::vector<std::string> names,
                                  std::vector<TrajectoryPoint> points) {
  JointTrajectory t;
  t.joint_names = std::move(names);
  t.points = std::move(points);
  return t;
}

}  // namespace trocar::trajectory::test
