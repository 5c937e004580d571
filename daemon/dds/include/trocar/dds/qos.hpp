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
  /// Resource limits: at most `max_samples` samples held (a keep-all history that reaches it
  /// stops accepting: a reliable reader then withholds its acknowledgement, so the writer blocks
  /// — back-pressure — instead of anything being overwritten).
  Qos& resource_limits(std::int32_t max_samples);
  Qos& volatile_durability();
  /// A writer keeps its last `kept` samples per instance for readers that join later (and a
  /// reader asks for them). Cyclone's writer history keeps, after every reader acknowledged them,
  /// as many as the durability service's history says, not the writer's history: this sets both
  /// the durability and that depth (a reader ignores the depth).
  Qos& transient_local(std::int32_t kept = 1);
  /// Offered (writer) or requested (reader) maximum time between samples of an instance.
  Qos& deadline(std::chrono::nanoseconds period);
  /// Liveliness asserted by the participant itself (a crashed or unplugged writer is noticed
  /// after `lease`).
  Qos& liveliness_automatic(std::chrono::nanoseconds lease);
  /// One DDS partition (trocar uses the arm id). Readers may use wildcards ("*": every arm).
  /// An empty name leaves the default partition.
  Qos& partition(std::string_view name);
  /// Plain CDR only (XCDR1, encapsulation CDR_LE/CDR_BE): what ROS 2 (rmw_cyclonedds) speaks.
  Qos& xcdr1();

  [[nodiscard]] const dds_qos_t* get() const noexcept { return qos_; }

 private:
  dds_qos_t* qos_;
};

/// Cyclone duration from a std::chrono duration.
[[nodiscard]] constexpr dds_duration_t to_duration(std::chrono::nanoseconds d) noexcept {
  return static_cast<dds_duration_t>(d.count());
}

/// @name Histories of the QoS table.
/// Requests (trajectories, commands) and replies are keep-all with resource limits: nothing is
/// ever overwritten. A full reader withholds acknowledgements, so a client's write blocks for at
/// most kRequestMaxBlocking and then fails with DDS_RETCODE_TIMEOUT (back-pressure it sees).
/// @{
/// Trajectories held by a reader or writer at once (up to ~400 KiB each at the IDL bounds).
inline constexpr std::int32_t kTrajectoryLimit = 32;
/// Commands held by a reader or writer at once.
inline constexpr std::int32_t kCommandLimit = 256;
/// Replies (CommandReply, TrajectoryStatus) held by a client's reader.
inline constexpr std::int32_t kReplyLimit = 4096;
/// Replies the daemon's writers keep for retransmission. Keep-last (per arm) and small enough
/// that a client which stops acknowledging (stopped, or its reader full) can never make Cyclone
/// throttle the daemon's writes: 64 replies of at most ~400 bytes stay below Cyclone's initial
/// unacknowledged-bytes mark (WhcHighInit, 30 kB), so a write never waits for such a client.
inline constexpr std::int32_t kReplyWriterDepth = 64;
/// Longest a client's write of a request blocks on a full daemon before it fails.
inline constexpr std::chrono::nanoseconds kRequestMaxBlocking = std::chrono::seconds(1);
/// Longest the daemon's write of a reply may block (it runs on the service thread).
inline constexpr std::chrono::nanoseconds kReplyMaxBlocking = std::chrono::milliseconds(5);
/// @}

/// Default lease of the liveliness of trajectory and command publishers (the daemon holds when
/// the publisher of the active trajectory is not heard from for this long).
inline constexpr std::chrono::nanoseconds kDefaultLivelinessLease = std::chrono::milliseconds(1000);
/// Default deadline of the setpoint and telemetry streams (offered by the daemon; a reader
/// requesting a longer one is compatible).
inline constexpr std::chrono::nanoseconds kDefaultStreamDeadline = std::chrono::milliseconds(100);

/// @name The QoS table. Same QoS for writers and readers of a topic unless said; `arm_id` is the
/// partition.
/// @{
/// JointTrajectory: reliable (writes block ≤ kRequestMaxBlocking), keep-all with
/// kTrajectoryLimit, volatile, liveliness automatic(lease).
[[nodiscard]] Qos trajectory_qos(std::string_view arm_id,
                                 std::chrono::nanoseconds lease = kDefaultLivelinessLease);
/// Command: reliable (writes block ≤ kRequestMaxBlocking), keep-all with kCommandLimit, volatile,
/// liveliness automatic(lease).
[[nodiscard]] Qos command_qos(std::string_view arm_id,
                              std::chrono::nanoseconds lease = kDefaultLivelinessLease);
/// CommandReply and TrajectoryStatus readers: reliable, keep-all with kReplyLimit, volatile.
[[nodiscard]] Qos reply_qos(std::string_view arm_id);
/// The daemon's CommandReply and TrajectoryStatus writers: reliable (writes block at most
/// kReplyMaxBlocking), keep-last kReplyWriterDepth, volatile. The daemon writes a reply only once
/// the writer has matched the requester's reader (trocar::bridge::ReplyGate), so a first request
/// is answered even while discovery is still under way.
[[nodiscard]] Qos reply_writer_qos(std::string_view arm_id);
/// ArmStatus: reliable, transient-local, keep-last 1 (a late joiner gets the current state).
[[nodiscard]] Qos arm_status_qos(std::string_view arm_id);
/// JointSetpoint and JointTelemetry: best-effort, keep-last 1, volatile, deadline.
[[nodiscard]] Qos stream_qos(std::string_view arm_id,
                             std::chrono::nanoseconds deadline = kDefaultStreamDeadline);
/// JointServo (servo_jp, interpolate_jp): reliable without blocking the console (keep-last
/// kServoDepth: a stalled daemon overwrites the oldest, which the sequence numbers show as
/// skipped), volatile, liveliness automatic(lease). A console's samples are consumed every
/// service cycle; a sample is useful for one deadline only, so a keep-all back-pressure that
/// delays the console would make every later sample stale.
[[nodiscard]] Qos servo_qos(std::string_view arm_id,
                            std::chrono::nanoseconds lease = kDefaultLivelinessLease);
/// StreamStatus: reliable, keep-last kStreamStatusDepth, volatile (each status carries counts,
/// so a late one supersedes the ones before it).
[[nodiscard]] Qos stream_status_qos(std::string_view arm_id);
/// @}

/// JointServo samples held by a reader or writer (32 ms of a 1 kHz stream).
inline constexpr std::int32_t kServoDepth = 32;
/// StreamStatus samples a writer or reader keeps.
inline constexpr std::int32_t kStreamStatusDepth = 64;

}  // namespace trocar::dds
