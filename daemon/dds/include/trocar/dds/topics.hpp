#pragma once
/// @file
/// The generated IDL types (idl/trocar.idl, C structs trocar_v1_*) and, per type, its topic
/// descriptor and default topic name.

#include <dds/dds.h>

#include <concepts>

#include "trocar.h"

namespace trocar::dds {

/// Major version of the interface these topics belong to (trocar::kInterfaceVersion in the IDL).
inline constexpr unsigned kInterfaceVersion = trocar_kInterfaceVersion;
/// Bounds of the IDL (per sample). kMaxJoints equals trocar::tick::kMaxJoints, the control loop's
/// (checked in trocar/dds/tick_publisher.hpp).
inline constexpr unsigned kMaxJoints = trocar_v1_kMaxJoints;
inline constexpr unsigned kMaxPoints = trocar_v1_kMaxPoints;
inline constexpr unsigned kMaxFaults = trocar_v1_kMaxFaults;
inline constexpr unsigned kMaxArmIdLength = trocar_v1_kMaxArmIdLength;
inline constexpr unsigned kMaxIdLength = trocar_v1_kMaxIdLength;
inline constexpr unsigned kMaxNameLength = trocar_v1_kMaxNameLength;
inline constexpr unsigned kMaxTextLength = trocar_v1_kMaxTextLength;
inline constexpr unsigned kMaxConfigTextLength = trocar_v1_kMaxConfigTextLength;
inline constexpr unsigned kMaxVersionLength = trocar_v1_kMaxVersionLength;

using JointTrajectorySample = trocar_v1_JointTrajectory;
using CommandSample = trocar_v1_Command;
using CommandReplySample = trocar_v1_CommandReply;
using TrajectoryStatusSample = trocar_v1_TrajectoryStatus;
using JointSetpointSample = trocar_v1_JointSetpoint;
using JointTelemetrySample = trocar_v1_JointTelemetry;
using ArmStatusSample = trocar_v1_ArmStatus;
using JointServoSample = trocar_v1_JointServo;
using JointMoveSample = trocar_v1_JointMove;
using StreamStatusSample = trocar_v1_StreamStatus;
using DaemonInfoSample = trocar_v1_DaemonInfo;
using WeightsDigestSample = trocar_v1_WeightsDigest;

/// Descriptor and default topic name of a sample type. Specialised for every topic type.
template <class T>
struct TopicTraits;

#define TROCAR_DDS_TOPIC(Type, topic_name)                       \
  template <>                                                    \
  struct TopicTraits<trocar_v1_##Type> {                         \
    static const dds_topic_descriptor_t* descriptor() noexcept { \
      return &trocar_v1_##Type##_desc;                           \
    }                                                            \
    static constexpr const char* kName = topic_name;             \
  };
TROCAR_DDS_TOPIC(JointTrajectory, "trocar/v1/joint_trajectory")
TROCAR_DDS_TOPIC(Command, "trocar/v1/command")
TROCAR_DDS_TOPIC(CommandReply, "trocar/v1/command_reply")
TROCAR_DDS_TOPIC(TrajectoryStatus, "trocar/v1/trajectory_status")
TROCAR_DDS_TOPIC(JointSetpoint, "trocar/v1/joint_setpoint")
TROCAR_DDS_TOPIC(JointTelemetry, "trocar/v1/joint_telemetry")
TROCAR_DDS_TOPIC(ArmStatus, "trocar/v1/arm_status")
TROCAR_DDS_TOPIC(JointMove, "trocar/v1/move_jp")
TROCAR_DDS_TOPIC(StreamStatus, "trocar/v1/stream_status")
TROCAR_DDS_TOPIC(DaemonInfo, "trocar/v1/daemon_info")
TROCAR_DDS_TOPIC(WeightsDigest, "trocar/v1/weights_digest")
#undef TROCAR_DDS_TOPIC

/// JointServo has two topics (CRTK's servo_jp and interpolate_jp); its default is servo_jp.
template <>
struct TopicTraits<trocar_v1_JointServo> {
  static const dds_topic_descriptor_t* descriptor() noexcept { return &trocar_v1_JointServo_desc; }
  static constexpr const char* kName = "trocar/v1/servo_jp";
};
/// Topic of interpolate_jp (type JointServo).
inline constexpr const char* kInterpolateTopic = "trocar/v1/interpolate_jp";

/// A type with a topic (a specialisation of TopicTraits).
template <class T>
concept TopicType = requires {
  { TopicTraits<T>::descriptor() } -> std::same_as<const dds_topic_descriptor_t*>;
  TopicTraits<T>::kName;
};

}  // namespace trocar::dds
