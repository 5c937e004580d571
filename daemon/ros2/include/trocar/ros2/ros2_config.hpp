#pragma once
/// @file
/// The ROS 2 / CRTK profile's configuration (section `ros2:` of the daemon's config), read and
/// checked here, where it is used.

#include <string>
#include <string_view>

#include "trocar/config/yaml_reader.hpp"

namespace trocar::ros2 {

/// The ROS 2 / CRTK profile (section `ros2:`).
struct Ros2Config {
  /// Speak ROS 2 beside the native interface (needs dds.enabled).
  bool enabled = false;
  /// ROS 2 namespace of every topic (`rt/<namespace>/<name>` on the wire); empty: "/<arm_id>"
  /// (see default_namespace()).
  std::string ros_namespace;
  /// header.frame_id of measured_js, setpoint_js and measured_cp; empty: "<arm_id>_base".
  std::string base_frame;
};

/// Reads section `ros2:` into `out` (keys absent keep their values; YAML key `namespace`).
/// @throws base::ConfigError
void read_config(config::YamlReader section, Ros2Config& out);
/// @throws base::ConfigError naming "ros2.<key>", the value and the rule it breaks.
void validate(const Ros2Config& config);

/// Why `ns` is not a ROS 2 namespace ("" when it is): it must start with '/', hold only
/// [A-Za-z0-9_/], have no "//", no trailing '/', and no token may start with a digit (rcl's rule).
[[nodiscard]] std::string namespace_problem(std::string_view ns);
/// "/<arm_id>" with every character outside [A-Za-z0-9_] replaced by '_' (and '_' put before a
/// leading digit), so that any arm id gives a valid namespace ("arm0" → "/arm0").
[[nodiscard]] std::string default_namespace(std::string_view arm_id);
/// The namespace in use: config.ros_namespace, or default_namespace(arm_id).
[[nodiscard]] std::string resolved_namespace(const Ros2Config& config, std::string_view arm_id);
/// The base frame in use: config.base_frame, or "<arm_id>_base".
[[nodiscard]] std::string resolved_base_frame(const Ros2Config& config, std::string_view arm_id);
/// The DDS topic name of ROS 2 topic `<namespace>/<name>`: "rt" + namespace + "/" + name.
[[nodiscard]] std::string dds_topic_name(std::string_view ros_namespace, std::string_view name);

}  // namespace trocar::ros2
