#include "trocar/ros_tap/ros_types.hpp"

#include <array>

#include "ros2.h"

namespace trocar::ros_tap {
namespace {

const std::array<RosType, 9> kTypes{{
    {"builtin_interfaces/msg/Time", &builtin_interfaces_msg_dds__Time__desc},
    {"std_msgs/msg/Header", &std_msgs_msg_dds__Header__desc},
    {"sensor_msgs/msg/JointState", &sensor_msgs_msg_dds__JointState__desc},
    {"geometry_msgs/msg/Point", &geometry_msgs_msg_dds__Point__desc},
    {"geometry_msgs/msg/Quaternion", &geometry_msgs_msg_dds__Quaternion__desc},
    {"geometry_msgs/msg/Pose", &geometry_msgs_msg_dds__Pose__desc},
    {"geometry_msgs/msg/PoseStamped", &geometry_msgs_msg_dds__PoseStamped__desc},
    {"crtk_msgs/msg/OperatingState", &crtk_msgs_msg_dds__OperatingState__desc},
    {"crtk_msgs/msg/StringStamped", &crtk_msgs_msg_dds__StringStamped__desc},
}};

}  // namespace

std::span<const RosType> ros_types() noexcept { return kTypes; }

const RosType* find_ros_type(std::string_view name) noexcept {
  for (const RosType& t : kTypes) {
    if (name == t.ros_name || name == t.descriptor->m_typename) return &t;
  }
  return nullptr;
}

std::string ros_type_names() {
  std::string out;
  for (const RosType& t : kTypes) {
    if (!out.empty()) out += ", ";
    out += t.ros_name;
  }
  return out;
}

}  // namespace trocar::ros_tap
