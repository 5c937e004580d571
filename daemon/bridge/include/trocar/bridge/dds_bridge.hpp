#pragma once
/// @file
/// trocard's DDS front end: trajectories and commands in, outcomes, replies, arm status and the
/// per-tick streams out, for one arm (its arm id is the DDS partition).
///
/// Threads: a runtime::ServiceClient, so every call here — construction, the DDS reads, writes
/// and status checks — runs on the daemon's service thread, never on the RT thread. Inbound
/// samples are taken (not handled in listener callbacks), validated (trocar::dds::from_sample,
/// then the daemon's own submit()/supervisor checks) and handed to the RT thread through the
/// loop's preallocated wait-free rings; telemetry is drained from the RT ring by the service and
/// given to on_telemetry(), which publishes it.
///
/// Every refusal is answered: a TrajectoryStatus / CommandReply with outcome REJECTED, the reason
/// code (idl/README.md) and a text naming the field and the value. Every accepted trajectory gets
/// ACCEPTED at once, ACCEPTED again when its first tick ran (progress 0, stamp = that tick) and
/// with progress every status period, then exactly one final outcome.
///
/// Nothing is lost on the way in: the request readers are keep-all with resource limits (a burst
/// beyond them blocks the client's write, which it sees), every service cycle takes everything
/// they hold, and commands wait in the bridge, in order, until the loop's ring has room; e-stops
/// go ahead of every other command. Nothing is lost on the way out: a reply waits until the
/// reply writer has matched its requester's reader (ReplyGate).

#include <chrono>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "trocar/bridge/daemon_info.hpp"
#include "trocar/bridge/dds_config.hpp"
#include "trocar/bridge/stream_port.hpp"
#include "trocar/dds/convert.hpp"
#include "trocar/dds/endpoint.hpp"
#include "trocar/dds/liveliness_events.hpp"
#include "trocar/dds/malformed_samples.hpp"
#include "trocar/dds/matching.hpp"
#include "trocar/dds/participant.hpp"
#include "trocar/dds/tick_publisher.hpp"
#include "trocar/ros2/ros2_profile.hpp"
#include "trocar/runtime/service.hpp"

namespace trocar::bridge {

/// Reason codes the bridge adds to the table of idl/README.md.
enum class BridgeReason : std::uint16_t {
  kDuplicateId = 105,     ///< a trajectory id that is still in flight.
  kPublisherLost = 106,   ///< the active trajectory's publisher lost liveliness.
  kQueueFull = 107,       ///< kMaxQueuedCommands commands were already waiting; retry.
  kStopping = 108,        ///< the daemon stopped before the command was executed.
  kSupervisorBase = 200,  ///< 200 + safety::Refusal: the supervisor refused the command.
};
/// Reason code of a supervisor refusal (200 + the safety::Refusal value).
[[nodiscard]] std::uint16_t reason_code(safety::Refusal refusal) noexcept;

/// What the bridge needs beyond the daemon's DdsConfig.
struct BridgeOptions {
  /// Cyclone config (path, URI or inline XML); empty: the built-in loopback config.
  std::string cyclone_config;
  /// Also publish JointTelemetry and JointSetpoint reliably on kReliableTelemetryTopic and
  /// kReliableSetpointTopic (for loss-free recording).
  bool reliable_telemetry = false;
  /// What the daemon runs, published once on trocar/v1/daemon_info at start (none: not
  /// published). Checked by the constructor (validate(DaemonInfo)).
  std::optional<DaemonInfo> daemon_info;
  /// The tool tip's pose for the ROS 2 profile's measured_cp (empty: no measured_cp).
  ros2::ToolPoseFn tool_pose;
};

/// Longest a reply to a ROS 2 client's request waits for that client's participant to show a
/// CommandReply / TrajectoryStatus reader (a plain ROS 2 node never does; a tool that also reads
/// the native replies is discovered well within it).
inline constexpr std::chrono::nanoseconds kRos2ReplyMaxWait = std::chrono::milliseconds(500);

/// Topic of the optional reliable telemetry stream (same type as JointTelemetry).
inline constexpr const char* kReliableTelemetryTopic = "trocar/v1/joint_telemetry_reliable";
/// Topic of the optional reliable setpoint stream (same type and QoS as the reliable telemetry).
inline constexpr const char* kReliableSetpointTopic = "trocar/v1/joint_setpoint_reliable";
/// On stop, longest the final WeightsDigest waits for its matched readers' acknowledgements.
inline constexpr std::chrono::nanoseconds kFinalDigestAckWait = std::chrono::seconds(2);
/// History of the reliable telemetry and setpoint writers (samples kept for a slow reader; 2 s
/// at 1 kHz). Both are transient-local with the same depth: a recorder whose reader matches
/// within this many ticks of the daemon's first (discovery takes tens of ms on a loaded
/// machine) still gets every tick from 1.
inline constexpr std::int32_t kReliableTelemetryDepth = 2000;

/// Commands the bridge holds for the loop at most (beyond: refused with kQueueFull).
inline constexpr std::size_t kMaxQueuedCommands = 4096;
/// Samples taken from one request reader in one service cycle at most (bounds the cycle; what
/// is left is taken in the next one, and the reader's limit makes the client wait meanwhile).
inline constexpr std::size_t kMaxTakenPerCycle = 1024;
/// Longest a reply waits for its requester's reader to be discovered.
inline constexpr std::chrono::nanoseconds kReplyMaxWait = std::chrono::seconds(5);
/// Longest the replies wait for a matched reader's acknowledgements before they are written
/// without them (and counted: that reader may miss them). A live reader acknowledges within a few
/// heartbeats (tens of ms).
inline constexpr std::chrono::nanoseconds kReplyAckMaxWait = std::chrono::seconds(1);
/// On stop, longest the replies still waiting get for discovery and acknowledgements.
inline constexpr std::chrono::nanoseconds kReplyFinishWait = std::chrono::seconds(2);

template <class S>
class ReplyGate;

/// The DDS bridge of one arm. Lifecycle (constructor) may throw; the ServiceClient calls do not.
class DdsBridge : public runtime::ServiceClient {
 public:
  /// Joins the domain and creates every reader and writer (topics, QoS of trocar::dds::qos).
  /// @throws trocar::dds::Error, or base::ConfigError on a bad `dds` section.
  DdsBridge(const BridgeConfig& config, const BridgeOptions& options = {});
  ~DdsBridge() override;
  DdsBridge(const DdsBridge&) = delete;
  DdsBridge& operator=(const DdsBridge&) = delete;

  void on_start(runtime::ControlLoop& loop) override;
  bool poll(runtime::ControlLoop& loop) override;
  void on_telemetry(const runtime::TelemetryRecord& record) override;
  void on_outcome(runtime::ControlLoop& loop, const trajectory::Outcome& outcome) override;
  void on_reply(const safety::CommandReply& reply) override;
  void on_stop(runtime::ControlLoop& loop) override;
  /// A console's samples wake the service thread at once (StreamPort::wait_samples()), so each
  /// reaches the next tick instead of waiting for the next service cycle.
  [[nodiscard]] bool waits_for_input() const override { return true; }
  bool wait_input(std::int64_t until_ns) noexcept override;
  void on_input(runtime::ControlLoop& loop) override;

  /// The Cyclone config in use, for the log ("built-in loopback config" or the path).
  [[nodiscard]] const std::string& config_description() const noexcept { return config_text_; }

 private:
  struct Track {
    std::string client_id;
    dds_instance_handle_t writer = 0;
    std::optional<dds::ParticipantKey> requester;
    double duration_s = 0.0;
    std::int64_t first_tick_ns = 0;  // CLOCK_MONOTONIC of the first tick that used it
    bool started = false;
    bool lost = false;  // its publisher lost liveliness
    std::string lost_text;
  };
  struct PendingCommand {
    std::string request_id;  // empty: the bridge's own (a hold after a lost publisher)
    dds::CommandKind kind = dds::CommandKind::kHold;
    control::ControlMode mode = control::ControlMode::kPd;
    std::optional<dds::ParticipantKey> requester;
    bool ros2_pause = false;  // a CRTK pause: the arm is PAUSED once it succeeded
  };

  void take_commands();
  void forward_commands(runtime::ControlLoop& loop);
  bool forward(runtime::ControlLoop& loop, PendingCommand& c);
  void take_trajectories(runtime::ControlLoop& loop);
  void take_moves(runtime::ControlLoop& loop);
  /// Submits a checked trajectory (or a planned move) and tracks it under the client's id;
  /// answers ACCEPTED or REJECTED. `what`: "trajectory" or "move", for the texts.
  void submit_tracked(runtime::ControlLoop& loop, const std::string& client_id,
                      const trajectory::JointTrajectory& trajectory, dds_instance_handle_t writer,
                      const std::optional<dds::ParticipantKey>& requester, const char* what);
  /// Refuses a client id still in flight (duplicate_id). @return true if it was refused.
  bool refuse_duplicate(const std::string& client_id,
                        const std::optional<dds::ParticipantKey>& requester, const char* what);
  void check_liveliness(runtime::ControlLoop& loop);
  void on_publisher_lost(runtime::ControlLoop& loop, Track& track);
  void publish_progress(std::int64_t now_mono_ns);
  void publish_status(runtime::ControlLoop& loop, bool force);
  /// A WeightsDigest of the loop's latest weights snapshot when its tick is new.
  void publish_digest(runtime::ControlLoop& loop);
  void write_digest(std::uint64_t tick, std::int64_t stamp_realtime_ns, std::uint64_t hash,
                    std::size_t count, bool final_digest);
  void send_reply(const dds::Reply& reply, const std::optional<dds::ParticipantKey>& requester);
  void send_status(const dds::Reply& reply, const std::optional<dds::ParticipantKey>& requester);
  [[nodiscard]] dds::IncomingOptions incoming() const;
  /// The native move path: checks, plans and submits one JointMove (native or mapped from ROS).
  void handle_move(runtime::ControlLoop& loop, const dds::JointMoveSample& sample,
                   dds_instance_handle_t writer,
                   const std::optional<dds::ParticipantKey>& requester);
  /// @name The ROS 2 / CRTK profile (only with config.ros2.enabled).
  /// @{
  void take_ros2_commands(runtime::ControlLoop& loop);
  void take_ros2_streams(runtime::ControlLoop& loop);
  void take_ros2_moves(runtime::ControlLoop& loop);
  void publish_ros2_state(runtime::ControlLoop& loop, bool force);
  /// Remembers a participant that sent ROS samples: replies to it wait kRos2ReplyMaxWait at most.
  void note_ros2_requester(const std::optional<dds::ParticipantKey>& participant);
  [[nodiscard]] std::int64_t reply_max_wait_ns(
      const std::optional<dds::ParticipantKey>& requester) const;
  /// @}

  BridgeConfig config_;
  BridgeOptions options_;
  std::string config_text_;
  // Before participant_: counts from the first sample on, and outlives every reader.
  dds::MalformedSampleMonitor malformed_;
  dds::Participant participant_;
  dds::Topic<dds::JointTrajectorySample> trajectory_topic_;
  dds::Topic<dds::CommandSample> command_topic_;
  dds::Topic<dds::CommandReplySample> reply_topic_;
  dds::Topic<dds::TrajectoryStatusSample> status_topic_;
  dds::Topic<dds::ArmStatusSample> arm_topic_;
  dds::Reader<dds::JointTrajectorySample> trajectory_reader_;
  dds::Reader<dds::CommandSample> command_reader_;
  dds::Writer<dds::CommandReplySample> reply_writer_;
  dds::Writer<dds::TrajectoryStatusSample> status_writer_;
  dds::Writer<dds::ArmStatusSample> arm_writer_;
  dds::TickPublisher ticks_;
  std::unique_ptr<dds::Topic<dds::JointTelemetrySample>> reliable_topic_;
  std::unique_ptr<dds::Writer<dds::JointTelemetrySample>> reliable_writer_;
  dds::Sample<dds::JointTelemetrySample> reliable_sample_;

  std::unique_ptr<ReplyGate<dds::CommandReplySample>> reply_gate_;
  std::unique_ptr<ReplyGate<dds::TrajectoryStatusSample>> status_gate_;
  dds::WriterParticipants command_writers_;
  dds::WriterParticipants trajectory_writers_;
  dds::LivelinessEvents liveliness_;
  std::vector<dds::LivelinessEvent> liveliness_scratch_;
  dds::Topic<dds::JointMoveSample> move_topic_;
  dds::Reader<dds::JointMoveSample> move_reader_;
  dds::WriterParticipants move_writers_;
  std::unique_ptr<StreamPort> streams_;  // servo_jp / interpolate_jp in, StreamStatus out
  dds::Sample<dds::ArmStatusSample> arm_sample_;

  std::map<std::uint64_t, Track> tracks_;             // daemon id → client id (in flight)
  std::map<std::uint64_t, PendingCommand> commands_;  // command sequence → request
  std::deque<PendingCommand> queued_estops_;          // taken, not yet in the loop's ring
  std::deque<PendingCommand> queued_commands_;        // taken, not yet in the loop's ring
  trocar_v1_ArmCounters counters_{};
  std::uint64_t active_id_ = 0;  // daemon id of the trajectory the loop runs
  std::int64_t realtime_offset_ns_ = 0;
  std::chrono::steady_clock::time_point last_status_{};
  std::chrono::steady_clock::time_point last_progress_{};
  // What the last ArmStatus said (published again on any change).
  std::optional<dds::ArmState> last_state_;
  // Set while the arm holds because the active trajectory's publisher was lost; cleared by the
  // next accepted command or trajectory.
  std::string held_for_;
  std::unique_ptr<ros2::Ros2Profile> ros2_;
  dds::Sample<dds::JointServoSample> ros2_servo_;  // a ROS servo_jp / interpolate_jp, mapped
  dds::Sample<dds::JointMoveSample> ros2_move_;    // a ROS move_jp, mapped
  bool ros2_paused_ = false;  // a CRTK pause succeeded and nothing has moved the arm since
  std::set<dds::ParticipantKey> ros2_requesters_;
  // What the daemon runs (written once, at start) and what it has learned (every status window,
  // and once more after the loop stopped): reliable, transient-local, keep-last 1.
  dds::Topic<dds::DaemonInfoSample> info_topic_;
  dds::Writer<dds::DaemonInfoSample> info_writer_;
  dds::Topic<dds::WeightsDigestSample> digest_topic_;
  dds::Writer<dds::WeightsDigestSample> digest_writer_;
  dds::Sample<dds::WeightsDigestSample> digest_sample_;
  std::optional<std::uint64_t> digest_tick_;  // tick of the last WeightsDigest written
  std::uint64_t last_record_tick_ = 0;        // the last telemetry record's tick and time
  std::int64_t last_record_ns_ = 0;
  std::unique_ptr<dds::Topic<dds::JointSetpointSample>> reliable_setpoint_topic_;
  std::unique_ptr<dds::Writer<dds::JointSetpointSample>> reliable_setpoint_writer_;
  dds::Sample<dds::JointSetpointSample> reliable_setpoint_;
};

}  // namespace trocar::bridge
