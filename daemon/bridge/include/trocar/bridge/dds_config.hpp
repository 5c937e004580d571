#pragma once
/// @file
/// The DDS interface's configuration (section `dds:` of the daemon's config), read and checked
/// here, where it is used.

#include <cstdint>
#include <string>
#include <vector>

#include "trocar/config/yaml_reader.hpp"
#include "trocar/ros2/ros2_config.hpp"

namespace trocar::bridge {

/// What the daemon does when the DDS writer of the active trajectory loses liveliness (the client
/// crashed or was unplugged).
enum class ClientLostPolicy : std::uint8_t { kHold = 0, kContinue };

const char* to_string(ClientLostPolicy policy) noexcept;
bool parse(const std::string& text, ClientLostPolicy& out) noexcept;

/// The DDS interface (section `dds:`).
struct DdsConfig {
  bool enabled = true;
  int domain_id = 0;
  /// Cyclone DDS XML config (path or file:// URI); empty: CYCLONEDDS_URI, else Cyclone defaults.
  std::string config;
  /// Publish every this many telemetry records as JointSetpoint/JointTelemetry (1: every tick).
  std::uint32_t telemetry_decimation = 1;
  /// ArmStatus publication period [s] (also on every state change).
  double status_period_s = 0.1;
  /// Deadline promised on the setpoint/telemetry streams [s] (clients notice a silent daemon).
  double stream_deadline_s = 0.1;
  /// Liveliness lease of the clients' trajectory writers the daemon expects [s].
  double client_lease_s = 0.5;
  ClientLostPolicy on_client_lost = ClientLostPolicy::kHold;
};

/// What the bridge of one arm needs.
struct BridgeConfig {
  std::string arm_id = "arm0";           ///< the DDS partition
  std::vector<std::string> joint_names;  ///< the loop's joints, in its order
  /// The bus's passive joints (the loop's passive_joint_names()), in the order of the records'
  /// `passive`: the ROS 2 profile's measured_js and measured_cp use them.
  std::vector<std::string> passive_joint_names;
  /// A passive reading older than this many cycles is not used (ros2::PassiveJoints).
  std::uint32_t max_passive_age_cycles = 0;
  DdsConfig dds;
  ros2::Ros2Config ros2;  ///< the ROS 2 / CRTK profile beside the native topics
};

/// Reads section `dds:` into `out` (keys absent keep their values). @throws base::ConfigError
void read_config(config::YamlReader section, DdsConfig& out);
/// @throws base::ConfigError naming "dds.<key>", the value and the range.
void validate(const DdsConfig& config);

}  // namespace trocar::bridge
