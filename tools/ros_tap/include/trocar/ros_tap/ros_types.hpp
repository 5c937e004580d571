#pragma once
/// @file
/// The ROS 2 message types trocar-ros-tap speaks: those of trocard's ROS 2 / CRTK profile, with
/// the descriptors idlc generates from idl/ros2.idl (rmw_cyclonedds's type names and layouts).

#include <dds/dds.h>

#include <span>
#include <string>
#include <string_view>

namespace trocar::ros_tap {

/// One ROS 2 message type.
struct RosType {
  std::string_view ros_name;  ///< ROS 2's name, e.g. "sensor_msgs/msg/JointState"
  const dds_topic_descriptor_t*
      descriptor{};  ///< its DDS type, "sensor_msgs::msg::dds_::JointState_"
};

/// Every type of the table.
[[nodiscard]] std::span<const RosType> ros_types() noexcept;

/// The type named `name`: ROS 2's name ("sensor_msgs/msg/JointState") or the DDS type name
/// ("sensor_msgs::msg::dds_::JointState_"). @return nullptr when it is not in the table.
[[nodiscard]] const RosType* find_ros_type(std::string_view name) noexcept;

/// The table's ROS 2 names, comma separated (for messages).
[[nodiscard]] std::string ros_type_names();

}  // namespace trocar::ros_tap
