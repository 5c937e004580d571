#pragma once
/// @file
/// The schema texts the recorder writes: idl/trocar.idl whole, and the ROS 2 .msg texts of the
/// ROS 2 / CRTK profile's types (embedded at build time, so an installed recorder needs no source
/// tree).

#include <string>
#include <string_view>

namespace trocar::record {

/// idl/trocar.idl as it was at build time.
const std::string& trocar_idl_text();

/// The complete `ros2msg` schema of ROS 2 type `type` ("sensor_msgs/JointState" or
/// "sensor_msgs/msg/JointState"), as rosbag2 writes it and Foxglove reads it: the type's .msg
/// text, then for every type it uses (transitively, each once, depth first) a line of 80 '=',
/// a line "MSG: <package>/<Name>" and that type's .msg text.
/// @throws std::invalid_argument if `type` or a type it uses is not one the recorder knows.
std::string ros2msg_schema(std::string_view type);

}  // namespace trocar::record
