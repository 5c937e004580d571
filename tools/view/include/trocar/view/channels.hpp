#pragma once
/// @file
/// The channels trocar-view advertises (one per DDS topic it watches, plus its own per-client
/// link report) and the JSON each DDS sample becomes. The JSON keeps the IDL's field names, enums
/// as their IDL names without prefix ("ENABLED"), times as {sec, nanosec} (payloads.hpp).
///
/// C++17: the server's translation unit includes it (websocketpp 0.8 does not build as C++20).

#include <cstddef>
#include <cstdint>
#include <string>

namespace trocar::view {

/// Channel ids (stable: a client may keep them across reconnections).
enum class ChannelId : std::uint32_t {
  kTelemetry = 1,         ///< trocar/v1/joint_telemetry (or its reliable twin), every tick
  kArmStatus = 2,         ///< trocar/v1/arm_status
  kFaults = 3,            ///< the arm's faults, on every change of the set (and on connect)
  kStreamStatus = 4,      ///< trocar/v1/stream_status
  kTrajectoryStatus = 5,  ///< trocar/v1/trajectory_status
  kLink = 6,              ///< the view's report to this client: decimation, skipped frames
  /// The telemetry of every kDisplayDecimation-th tick: what a display needs (a browser that
  /// parses every tick of a 1 kHz arm on a busy machine falls behind and shows old data).
  kTelemetryDisplay = 7,
};

/// Ticks per sample of kTelemetryDisplay (100 Hz at 1 kHz).
inline constexpr std::uint64_t kDisplayDecimation = 10;

/// One advertised channel.
struct ChannelInfo {
  ChannelId id;
  const char* topic;        ///< Foxglove topic name
  const char* schema_name;  ///< the IDL type's name
  const char* schema;       ///< JSON Schema (draft 2020-12) of the payload
  bool high_rate;           ///< decimated for a slow client; false: never dropped
};

/// Every channel, in id order: channel_count() of them from channel_table().
[[nodiscard]] const ChannelInfo* channel_table();
[[nodiscard]] std::size_t channel_count();
/// The channel of an id, or nullptr.
[[nodiscard]] const ChannelInfo* find_channel(std::uint32_t id);

}  // namespace trocar::view
