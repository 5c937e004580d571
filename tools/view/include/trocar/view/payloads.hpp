#pragma once
/// @file
/// The JSON payload of each channel (channels.hpp), made from the DDS samples.

#include <cstdint>
#include <string>

#include "trocar/dds/topics.hpp"
#include "trocar/view/channels.hpp"

namespace trocar::view {

/// @name JSON payloads. `seq` is the view's count of that channel's messages (1, 2, …): a client
/// sees from it that nothing between two messages was lost.
/// @{
[[nodiscard]] std::string telemetry_json(const dds::JointTelemetrySample& s, std::uint64_t seq);
[[nodiscard]] std::string arm_status_json(const dds::ArmStatusSample& s, std::uint64_t seq);
[[nodiscard]] std::string faults_json(const dds::ArmStatusSample& s, std::uint64_t seq);
[[nodiscard]] std::string stream_status_json(const dds::StreamStatusSample& s, std::uint64_t seq);
[[nodiscard]] std::string trajectory_status_json(const dds::TrajectoryStatusSample& s,
                                                 std::uint64_t seq);
/// @}

/// Whether two arm statuses carry the same faults (codes, joints and texts, in order).
[[nodiscard]] bool same_faults(const dds::ArmStatusSample& a, const dds::ArmStatusSample& b);

/// A DDS time as nanoseconds since the epoch (0 for a negative one).
[[nodiscard]] std::uint64_t time_ns(const trocar_v1_Time& t) noexcept;

}  // namespace trocar::view
