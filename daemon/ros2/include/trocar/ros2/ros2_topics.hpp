#pragma once
/// @file
/// The ROS 2 message types of idl/ros2.idl as trocar::dds topic types (Sample, Topic, Writer,
/// Reader), and the profile's topic names and QoS.

#include <dds/dds.h>

#include <cstdint>

#include "ros2.h"
#include "trocar/dds/endpoint.hpp"
#include "trocar/dds/topics.hpp"

namespace trocar::ros2 {

using JointStateSample = sensor_msgs_msg_dds__JointState_;
using PoseStampedSample = geometry_msgs_msg_dds__PoseStamped_;
using OperatingStateSample = crtk_msgs_msg_dds__OperatingState_;
using StringStampedSample = crtk_msgs_msg_dds__StringStamped_;

/// @name The profile's ROS 2 topic names (below the namespace: rt/<namespace>/<name> on DDS).
/// @{
inline constexpr const char* kMeasuredJs = "measured_js";
inline constexpr const char* kSetpointJs = "setpoint_js";
inline constexpr const char* kMeasuredCp = "measured_cp";
inline constexpr const char* kOperatingState = "operating_state";
inline constexpr const char* kStateCommand = "state_command";
inline constexpr const char* kServoJp = "servo_jp";
inline constexpr const char* kInterpolateJp = "interpolate_jp";
inline constexpr const char* kMoveJp = "move_jp";
/// @}

/// ROS 2's default QoS depth (rmw_qos_profile_default: keep-last 10).
inline constexpr std::int32_t kRosDefaultDepth = 10;

/// ROS 2's default QoS (reliable, keep-last 10, volatile) in the default partition, XCDR1.
/// `max_blocking`: longest a write waits for a full history (the daemon's writers never wait long).
[[nodiscard]] dds::Qos default_qos(std::chrono::nanoseconds max_blocking);
/// History of the per-tick writers (measured_js, setpoint_js, measured_cp): 1 s at 1 kHz. The
/// depth is not part of QoS matching, so ROS 2 readers with the default profile still match; a
/// reliable reader deep enough to keep up gets every sample, as from the native reliable
/// telemetry, where a keep-last-10 writer would overwrite what a briefly descheduled reader had
/// not yet acknowledged.
inline constexpr std::int32_t kTickWriterDepth = 1000;
/// The per-tick writers' QoS: default_qos() with a history of kTickWriterDepth.
[[nodiscard]] dds::Qos tick_writer_qos(std::chrono::nanoseconds max_blocking);
/// A latched topic as CRTK's operating_state: reliable, transient-local, keep-last 1, XCDR1.
[[nodiscard]] dds::Qos latched_qos();

}  // namespace trocar::ros2

namespace trocar::dds {

#define TROCAR_ROS2_TOPIC(Type, default_name)                                           \
  template <>                                                                           \
  struct TopicTraits<Type> {                                                            \
    static const dds_topic_descriptor_t* descriptor() noexcept { return &Type##_desc; } \
    static constexpr const char* kName = default_name;                                  \
  };
TROCAR_ROS2_TOPIC(sensor_msgs_msg_dds__JointState_, "rt/measured_js")
TROCAR_ROS2_TOPIC(geometry_msgs_msg_dds__PoseStamped_, "rt/measured_cp")
TROCAR_ROS2_TOPIC(crtk_msgs_msg_dds__OperatingState_, "rt/operating_state")
TROCAR_ROS2_TOPIC(crtk_msgs_msg_dds__StringStamped_, "rt/state_command")
#undef TROCAR_ROS2_TOPIC

}  // namespace trocar::dds
