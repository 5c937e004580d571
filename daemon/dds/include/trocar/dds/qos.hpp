#pragma once
/// @file
/// QoS policies as a small builder, and trocar's QoS table (idl/README.md, "QoS") as named
/// functions, so the daemon and every client agree on them by construction.

#include <dds/dds.h>

#include <chrono>
#include <cstdint>
#include <string_view>

namespace trocar::dds {

/// Owns a dds_qos_t. Builder methods return *this. Movable, not copyable (copy() for a copy).
class Qos {
 public:
  Qos();
  ~Qos();
  Qos(const Qos&) = delete;
  Qos& operator=(const Qos&) = delete;
  Qos(Qos&& other) noexcept;
  Qos& operator=(Qos&& other) noexcept;

  [[nodiscard]] Qos copy() const;

  /// Reliable; a write blocks at most `max_blocking` when the history is full of unacked data.
  Qos& reliable(std::chrono::nanoseconds max_blocking = std::chrono::milliseconds(100));
  Qos& best_effort();
  Qos& keep_last(std::int32_t depth);
  Qos& keep_all();
  Qos& volatile_durability();
  /// The writer keeps its last samples (per the history) for readers that join later.
  Qos& transient_local();
  /// Offered (writer) or requested (reader) maximum time between samples of an instance.
  Qos& deadline(std::chrono::nanoseconds period);
  /// Liveliness asserted by the participant itself (a crashed or unplugged writer is noticed
  /// after `lease`).
  Qos& liveliness_automatic(std::chrono::nanoseconds lease);
  /// One DDS partition (trocar uses the arm id). Readers may use wildcards ("*": every arm).
  /// An empty name leaves the default partition.
  Qos& partition(std::string_view name);

  [[nodiscard]] const dds_qos_t* get() const noexcept { return qos_; }

 private:
  dds_qos_t* qos_;
};

/// Cyclone duration from a std::chrono duration.
[[nodiscard]] constexpr dds_duration_t to_duration(std::chrono::nanoseconds d) noexcept {
  return static_cast<dds_duration_t>(d.count());
}

/// History depths of the QoS table.
inline constexpr std::int32_t kTrajectoryDepth = 4;
inline constexpr std::int32_t kCommandDepth = 16;
inline constexpr std::int32_t kReplyDepth = 32;

/// Default lease of the liveliness of trajectory and command publishers (the daemon holds when
/// the publisher of the active trajectory is not heard from for this long).
inline constexpr std::chrono::nanoseconds kDefaultLivelinessLease = std::chrono::milliseconds(1000);
/// Default deadline of the setpoint and telemetry streams (offered by the daemon; a reader
/// requesting a longer one is compatible).
inline constexpr std::chrono::nanoseconds kDefaultStreamDeadline = std::chrono::milliseconds(100);

/// @name The QoS table. Same QoS for writers and readers of a topic; `arm_id` is the partition.
/// @{
/// JointTrajectory: reliable, keep-last kTrajectoryDepth, volatile, liveliness automatic(lease).
[[nodiscard]] Qos trajectory_qos(std::string_view arm_id,
                                 std::chrono::nanoseconds lease = kDefaultLivelinessLease);
/// Command: reliable, keep-last kCommandDepth, volatile, liveliness automatic(lease).
[[nodiscard]] Qos command_qos(std::string_view arm_id,
                              std::chrono::nanoseconds lease = kDefaultLivelinessLease);
/// CommandReply and TrajectoryStatus: reliable, keep-last kReplyDepth, volatile.
[[nodiscard]] Qos reply_qos(std::string_view arm_id);
/// ArmStatus: reliable, transient-local, keep-last 1 (a late joiner gets the current state).
[[nodiscard]] Qos arm_status_qos(std::string_view arm_id);
/// JointSetpoint and JointTelemetry: best-effort, keep-last 1, volatile, deadline.
[[nodiscard]] Qos stream_qos(std::string_view arm_id,
                             std::chrono::nanoseconds deadline = kDefaultStreamDeadline);
/// @}

}  // namespace trocar::dds
