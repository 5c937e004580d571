#pragma once
// trocar-dds-bench --ros2: the ROS 2 / CRTK profile's figures beside the native ones.

#include <string>

#include "trocar/ctl/client.hpp"

namespace trocar::ctl {

struct Ros2BenchOptions {
  std::string arm;  ///< the daemon's arm id (its ROS 2 namespace is "/<arm>")
  int domain = 0;
  std::string config;      ///< Cyclone config (empty: the built-in loopback one)
  double window_s = 60.0;  ///< measured_js window [s]
  double stream_s = 5.0;   ///< each servo stream [s]
  std::string work;        ///< per-run details go here
};

/// Measures, on an enabled arm at rest: the write → first tick that followed it of a 1 kHz
/// servo stream on the native topic (trocar/v1/servo_jp) and then on the ROS profile's
/// (rt/<arm>/servo_jp, sensor_msgs/JointState), and measured_js's rate and loss on a reliable
/// ROS-default reader over the window. Prints a Markdown table. @throws CtlError.
void run_ros2_bench(Client& client, const Ros2BenchOptions& options);

}  // namespace trocar::ctl
