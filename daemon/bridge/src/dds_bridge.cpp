#include "trocar/bridge/dds_bridge.hpp"

#include <spdlog/spdlog.h>
#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>

#include "reply_gate.hpp"
#include "trocar/base/clock.hpp"
#include "trocar/control/weights_digest.hpp"
#include "trocar/dds/loopback_config.hpp"
#include "trocar/dds/qos.hpp"
#include "trocar/text/printable.hpp"

namespace trocar::bridge {
namespace {

using Clock = std::chrono::steady_clock;

using base::clock_ns;

std::chrono::nanoseconds seconds(double s) {
  return std::chrono::nanoseconds(static_cast<std::int64_t>(std::llround(s * 1e9)));
}

std::string cyclone_config(const BridgeConfig& config, const BridgeOptions& options) {
  if (!options.cyclone_config.empty()) return options.cyclone_config;
  if (!config.dds.config.empty()) return config.dds.config;
  return dds::loopback_config_xml();
}

dds::ParticipantOptions participant_options(const BridgeConfig& config,
                                            const BridgeOptions& options) {
  validate(config.dds);
  return dds::ParticipantOptions{static_cast<dds_domainid_t>(config.dds.domain_id),
                                 cyclone_config(config, options)};
}

dds::TickPublisherOptions tick_options(const BridgeConfig& config) {
  dds::TickPublisherOptions o;
  o.deadline = seconds(config.dds.stream_deadline_s);
  o.decimation = std::max<std::uint32_t>(1, config.dds.telemetry_decimation);
  return o;
}

dds::Outcome to_outcome(trajectory::OutcomeKind kind) noexcept {
  switch (kind) {
    case trajectory::OutcomeKind::kRejected:
      return dds::Outcome::kRejected;
    case trajectory::OutcomeKind::kSucceeded:
      return dds::Outcome::kSucceeded;
    case trajectory::OutcomeKind::kAborted:
      return dds::Outcome::kAborted;
    case trajectory::OutcomeKind::kReplaced:
      return dds::Outcome::kReplaced;
    case trajectory::OutcomeKind::kCancelled:
      return dds::Outcome::kCancelled;
  }
  return dds::Outcome::kAborted;
}

safety::Command to_command(dds::CommandKind kind) noexcept {
  switch (kind) {
    case dds::CommandKind::kEnable:
      return safety::Command::kEnable;
    case dds::CommandKind::kDisable:
      return safety::Command::kDisable;
    case dds::CommandKind::kEstop:
      return safety::Command::kEstop;
    case dds::CommandKind::kReset:
      return safety::Command::kReset;
    case dds::CommandKind::kHold:
      return safety::Command::kHold;
    case dds::CommandKind::kCancel:
      return safety::Command::kCancel;
    case dds::CommandKind::kSetMode:
      return safety::Command::kSetMode;
  }
  return safety::Command::kHold;
}

dds::SupervisorState to_state(safety::State s) noexcept {
  switch (s) {
    case safety::State::kDisabled:
      return dds::SupervisorState::kDisabled;
    case safety::State::kEnabled:
      return dds::SupervisorState::kEnabled;
    case safety::State::kTracking:
      return dds::SupervisorState::kTracking;
    case safety::State::kFault:
      return dds::SupervisorState::kFault;
    case safety::State::kEstop:
      return dds::SupervisorState::kEstop;
  }
  return dds::SupervisorState::kFault;
}

dds::LatencyInfo to_latency(const rt::LatencySummary& s) noexcept {
  return dds::LatencyInfo{s.count, s.p50_ns, s.p99_ns, s.p999_ns, s.max_ns};
}

bool same(const dds::ArmState& a, const dds::ArmState& b) noexcept {
  if (a.state != b.state || a.mode != b.mode || a.active_trajectory_id != b.active_trajectory_id ||
      a.faults.size() != b.faults.size()) {
    return false;
  }
  for (std::size_t i = 0; i < a.faults.size(); ++i) {
    if (a.faults[i].code != b.faults[i].code || a.faults[i].text != b.faults[i].text) return false;
  }
  return true;
}

template <class... Seq>
void preallocate(std::uint32_t n, Seq&... seqs) {
  (dds::resize_sequence(seqs, n), ...);
}

// The supervisor's refusal as a stable snake_case name (idl/README.md, codes 200-).
const char* refusal_name(safety::Refusal r) noexcept {
  switch (r) {
    case safety::Refusal::kNone:
      return "none";
    case safety::Refusal::kAlreadyEnabled:
      return "already_enabled";
    case safety::Refusal::kAlreadyDisabled:
      return "already_disabled";
    case safety::Refusal::kNotEnabled:
      return "not_enabled";
    case safety::Refusal::kFaultLatched:
      return "fault_latched";
    case safety::Refusal::kEstopLatched:
      return "estop_latched";
    case safety::Refusal::kNothingToReset:
      return "nothing_to_reset";
    case safety::Refusal::kQuickStopInProgress:
      return "quick_stop_in_progress";
    case safety::Refusal::kNoFeedback:
      return "no_feedback";
    case safety::Refusal::kDriveFault:
      return "drive_fault";
    case safety::Refusal::kFeedbackStale:
      return "feedback_stale";
    case safety::Refusal::kFeedbackInvalid:
      return "feedback_invalid";
    case safety::Refusal::kOutsideHardLimits:
      return "outside_hard_limits";
    case safety::Refusal::kAlreadyInMode:
      return "already_in_mode";
    case safety::Refusal::kModeSwitchInProgress:
      return "mode_switch_in_progress";
    case safety::Refusal::kInvalidMode:
      return "invalid_mode";
    case safety::Refusal::kInvalidCommand:
      return "invalid_command";
  }
  return "unknown_refusal";
}

ReplyGateOptions reply_gate_options() {
  ReplyGateOptions o;
  o.max_wait = kReplyMaxWait;
  o.window = static_cast<std::uint32_t>(dds::kReplyWriterDepth);
  o.ack_max_wait = kReplyAckMaxWait;
  return o;
}

}  // namespace

std::uint16_t reason_code(safety::Refusal refusal) noexcept {
  return static_cast<std::uint16_t>(static_cast<std::uint16_t>(BridgeReason::kSupervisorBase) +
                                    static_cast<std::uint16_t>(refusal));
}

DdsBridge::DdsBridge(const BridgeConfig& config, const BridgeOptions& options)
    : config_(config),
      options_(options),
      config_text_(!options.cyclone_config.empty() ? options.cyclone_config
                   : !config.dds.config.empty()    ? config.dds.config
                                                   : "built-in loopback config "
                                                     "(tools/config/cyclonedds-loopback.xml)"),
      participant_(participant_options(config, options)),
      trajectory_topic_(participant_),
      command_topic_(participant_),
      reply_topic_(participant_),
      status_topic_(participant_),
      arm_topic_(participant_),
      trajectory_reader_(participant_, trajectory_topic_,
                         dds::trajectory_qos(config.arm_id, seconds(config.dds.client_lease_s))),
      command_reader_(participant_, command_topic_,
                      dds::command_qos(config.arm_id, seconds(config.dds.client_lease_s))),
      reply_writer_(participant_, reply_topic_, dds::reply_writer_qos(config.arm_id)),
      status_writer_(participant_, status_topic_, dds::reply_writer_qos(config.arm_id)),
      arm_writer_(participant_, arm_topic_, dds::arm_status_qos(config.arm_id)),
      ticks_(participant_, config.arm_id, config.joint_names, tick_options(config)),
      reply_gate_(std::make_unique<ReplyGate<dds::CommandReplySample>>(
          config.arm_id, reply_writer_, reply_gate_options(), "CommandReply")),
      status_gate_(std::make_unique<ReplyGate<dds::TrajectoryStatusSample>>(
          config.arm_id, status_writer_, reply_gate_options(), "TrajectoryStatus")),
      command_writers_(command_reader_.get()),
      trajectory_writers_(trajectory_reader_.get()),
      liveliness_(trajectory_reader_.get()),
      move_topic_(participant_),
      move_reader_(participant_, move_topic_,
                   dds::trajectory_qos(config.arm_id, seconds(config.dds.client_lease_s))),
      move_writers_(move_reader_.get()),
      streams_(std::make_unique<StreamPort>(participant_, config)),
      info_topic_(participant_),
      info_writer_(participant_, info_topic_, dds::arm_status_qos(config.arm_id)),
      digest_topic_(participant_),
      digest_writer_(participant_, digest_topic_, dds::arm_status_qos(config.arm_id)) {
  if (options.daemon_info) validate(*options.daemon_info);
  if (!dds::set_string(digest_sample_->arm_id, config.arm_id)) {
    throw std::invalid_argument("DDS: arm id " + text::quoted(config.arm_id) +
                                " does not fit a WeightsDigest");
  }
  if (options.reliable_telemetry) {
    reliable_topic_ = std::make_unique<dds::Topic<dds::JointTelemetrySample>>(
        participant_, kReliableTelemetryTopic);
    dds::Qos q = dds::stream_qos(config.arm_id, seconds(config.dds.stream_deadline_s));
    // Never block the service thread for long: a reader that falls 2 s behind loses samples.
    // Transient-local: a recorder started before the daemon is matched only after discovery,
    // which can take longer than the daemon's first ticks; the ticks written before the match
    // are handed to it then (a volatile writer would drop them for that reader).
    q.reliable(std::chrono::milliseconds(1))
        .keep_last(kReliableTelemetryDepth)
        .transient_local(kReliableTelemetryDepth);
    reliable_writer_ =
        std::make_unique<dds::Writer<dds::JointTelemetrySample>>(participant_, *reliable_topic_, q);
    dds::JointTelemetrySample& t = *reliable_sample_;
    const std::vector<std::string> names = config.joint_names;
    const auto n = static_cast<std::uint32_t>(names.size());
    (void)dds::set_string(t.arm_id, config.arm_id);  // TickPublisher checked both bounds
    dds::resize_sequence(t.name, n);
    for (std::uint32_t j = 0; j < n; ++j) (void)dds::set_string(t.name._buffer[j], names[j]);
    preallocate(n, t.position, t.velocity, t.effort, t.position_error, t.velocity_error,
                t.pd_torque, t.nn_torque, t.learning_rate_input, t.learning_rate_feedback,
                t.learning_rate_output, t.drive_state, t.link_position, t.link_source,
                t.max_abs_output_weight);
    // The set points likewise, on their own topic with the same QoS.
    reliable_setpoint_topic_ = std::make_unique<dds::Topic<dds::JointSetpointSample>>(
        participant_, kReliableSetpointTopic);
    reliable_setpoint_writer_ = std::make_unique<dds::Writer<dds::JointSetpointSample>>(
        participant_, *reliable_setpoint_topic_, q);
    dds::JointSetpointSample& s = *reliable_setpoint_;
    (void)dds::set_string(s.arm_id, config.arm_id);
    dds::resize_sequence(s.name, n);
    for (std::uint32_t j = 0; j < n; ++j) (void)dds::set_string(s.name._buffer[j], names[j]);
    preallocate(n, s.position, s.velocity, s.acceleration);
  }
  if (config.ros2.enabled) {
    ros2::validate(config.ros2);
    ros2_ = std::make_unique<ros2::Ros2Profile>(
        participant_, config.ros2, config.arm_id, config.joint_names, options.tool_pose,
        ros2::PassiveJoints{config.passive_joint_names, config.max_passive_age_cycles});
    streams_->wake_on(ros2_->servo_reader());
    streams_->wake_on(ros2_->interpolate_reader());
  }
  trajectory_reader_.set_status_mask(DDS_LIVELINESS_CHANGED_STATUS | DDS_DATA_AVAILABLE_STATUS);
  liveliness_scratch_.reserve(dds::LivelinessEvents::kMaxPending);
  realtime_offset_ns_ = dds::realtime_minus_monotonic_ns();
  spdlog::info("DDS: arm '{}' (partition) on domain {}, config: {}", config_.arm_id,
               config_.dds.domain_id, config_text_);
}

DdsBridge::~DdsBridge() = default;

dds::IncomingOptions DdsBridge::incoming() const {
  dds::IncomingOptions o;
  o.arm_id = config_.arm_id;
  o.realtime_minus_monotonic_ns = realtime_offset_ns_;
  return o;
}

void DdsBridge::send_reply(const dds::Reply& reply,
                           const std::optional<dds::ParticipantKey>& requester) {
  reply_gate_->send(reply, requester, clock_ns(CLOCK_MONOTONIC), reply_max_wait_ns(requester));
}

void DdsBridge::send_status(const dds::Reply& reply,
                            const std::optional<dds::ParticipantKey>& requester) {
  status_gate_->send(reply, requester, clock_ns(CLOCK_MONOTONIC), reply_max_wait_ns(requester));
}

void DdsBridge::note_ros2_requester(const std::optional<dds::ParticipantKey>& participant) {
  // Bounded: a storm of short-lived ROS nodes only makes later replies to them wait longer.
  constexpr std::size_t kMaxRemembered = 1024;
  if (!participant) return;
  if (ros2_requesters_.size() >= kMaxRemembered) ros2_requesters_.clear();
  ros2_requesters_.insert(*participant);
}

std::int64_t DdsBridge::reply_max_wait_ns(
    const std::optional<dds::ParticipantKey>& requester) const {
  if (requester && ros2_requesters_.count(*requester) != 0) return kRos2ReplyMaxWait.count();
  return -1;  // the gate's own
}

bool DdsBridge::wait_input(std::int64_t until_ns) noexcept {
  return streams_->wait_samples(until_ns);
}

void DdsBridge::on_input(runtime::ControlLoop& loop) {
  realtime_offset_ns_ = dds::realtime_minus_monotonic_ns();
  streams_->take_samples(loop, incoming());
  if (ros2_) take_ros2_streams(loop);
}

void DdsBridge::on_start(runtime::ControlLoop& loop) {
  last_status_ = Clock::now();
  last_progress_ = Clock::now();
  if (options_.daemon_info) {
    try {
      // Once: transient-local keeps it for every reader that joins later.
      auto info = std::make_unique<dds::Sample<dds::DaemonInfoSample>>();  // 130 KiB: heap
      to_sample(config_.arm_id, *options_.daemon_info, **info);
      const dds_return_t rc = info_writer_.write(**info);
      if (rc < 0) spdlog::warn("DDS: DaemonInfo not sent: {}", dds::retcode_text(rc));
    } catch (const std::exception& e) {
      spdlog::error("DDS: DaemonInfo not sent: {}", text::printable(e.what()));
    }
  }
  publish_digest(loop);
  publish_status(loop, true);
  streams_->on_start(loop);
  publish_ros2_state(loop, true);
}

bool DdsBridge::poll(runtime::ControlLoop& loop) {
  realtime_offset_ns_ = dds::realtime_minus_monotonic_ns();
  take_commands();
  if (ros2_) take_ros2_commands(loop);
  forward_commands(loop);
  streams_->poll(loop, incoming());
  if (ros2_) take_ros2_streams(loop);
  take_trajectories(loop);
  take_moves(loop);
  if (ros2_) take_ros2_moves(loop);
  check_liveliness(loop);
  const auto now = Clock::now();
  if (now - last_progress_ >= seconds(config_.dds.status_period_s)) {
    publish_progress(clock_ns(CLOCK_MONOTONIC));
    last_progress_ = now;
  }
  // Last, so that every reply of this cycle (and those the service delivered before it) goes out
  // in this cycle when the gates allow.
  const std::int64_t now_ns = clock_ns(CLOCK_MONOTONIC);
  reply_gate_->flush(now_ns);
  status_gate_->flush(now_ns);
  publish_status(loop, false);
  publish_ros2_state(loop, false);
  publish_digest(loop);
  return true;
}

void DdsBridge::take_commands() {
  const dds::IncomingOptions opts = incoming();
  const dds_return_t n = command_reader_.take(
      [&](const dds::CommandSample& sample, const dds_sample_info_t& info) {
        ++counters_.commands_received;
        const auto requester = command_writers_.of(info.publication_handle);
        auto r = dds::from_sample(sample, opts);
        if (!r) {
          ++counters_.commands_rejected;
          std::string id(sample.request_id, strnlen(sample.request_id, sizeof sample.request_id));
          if (id.size() >= sizeof sample.request_id) id = "?";
          spdlog::warn("DDS: command {} refused: {}", text::quoted(id),
                       text::printable(r.rejection().text));
          send_reply(dds::rejected(id, r.rejection()), requester);
          return;
        }
        const dds::CommandRequest& c = r.value();
        PendingCommand pc{c.request_id, c.kind, c.mode, requester};
        if (c.kind == dds::CommandKind::kEstop) {
          queued_estops_.push_back(std::move(pc));  // never refused, never behind anything
          return;
        }
        if (queued_commands_.size() >= kMaxQueuedCommands) {
          ++counters_.commands_rejected;
          send_reply(
              dds::rejected(c.request_id,
                            dds::Rejection{static_cast<std::uint16_t>(BridgeReason::kQueueFull),
                                           "queue_full: " + std::to_string(kMaxQueuedCommands) +
                                               " commands are waiting for the loop; retry"}),
              requester);
          return;
        }
        queued_commands_.push_back(std::move(pc));
      },
      kMaxTakenPerCycle);
  if (n < 0) spdlog::warn("DDS: taking commands failed: {}", dds::retcode_text(n));
}

bool DdsBridge::forward(runtime::ControlLoop& loop, PendingCommand& c) {
  const std::uint64_t seq = loop.send_command(to_command(c.kind), c.mode);
  if (seq == 0) return false;  // the loop's ring is full: stays queued, in order
  if (!c.request_id.empty()) {
    spdlog::info("DDS: command {} ({}) queued as #{}", text::quoted(c.request_id),
                 dds::to_string(c.kind), seq);
  }
  commands_[seq] = std::move(c);
  return true;
}

void DdsBridge::forward_commands(runtime::ControlLoop& loop) {
  // E-stops first: in the loop they travel in their own ring, which is emptied before any other.
  while (!queued_estops_.empty() && forward(loop, queued_estops_.front())) {
    queued_estops_.pop_front();
  }
  while (!queued_commands_.empty() && forward(loop, queued_commands_.front())) {
    queued_commands_.pop_front();
  }
}

void DdsBridge::on_reply(const safety::CommandReply& reply) {
  const auto it = commands_.find(reply.sequence);
  if (it == commands_.end()) return;  // another client's command (or one of the service's own)
  const PendingCommand pc = it->second;
  commands_.erase(it);
  if (pc.request_id.empty()) return;  // the bridge's own hold
  dds::Reply r;
  r.id = pc.request_id;
  r.stamp_realtime_ns = clock_ns(CLOCK_REALTIME);
  if (reply.result.accepted) {
    r.outcome = dds::Outcome::kSucceeded;
    r.progress = 1.0;
    r.reason_text =
        std::string(dds::to_string(pc.kind)) + ": done, state " + safety::to_string(reply.state);
    held_for_.clear();  // the operator took over
    ros2_paused_ = pc.ros2_pause;
  } else {
    ++counters_.commands_rejected;
    r.outcome = dds::Outcome::kRejected;
    r.reason_code = reason_code(reply.result.refusal);
    r.reason_text = std::string(refusal_name(reply.result.refusal)) + ": " +
                    dds::to_string(pc.kind) + " refused in state " +
                    safety::to_string(reply.state) + " (" +
                    safety::to_string(reply.result.refusal) + ")";
    spdlog::warn("DDS: command {} refused: {}", text::quoted(pc.request_id), r.reason_text);
  }
  send_reply(r, pc.requester);
}

void DdsBridge::take_trajectories(runtime::ControlLoop& loop) {
  const dds::IncomingOptions opts = incoming();
  const dds_return_t n = trajectory_reader_.take(
      [&](const dds::JointTrajectorySample& sample, const dds_sample_info_t& info) {
        ++counters_.trajectories_received;
        const auto requester = trajectory_writers_.of(info.publication_handle);
        auto r = dds::from_sample(sample, opts);
        if (!r) {
          ++counters_.trajectories_rejected;
          std::string id(sample.trajectory_id,
                         strnlen(sample.trajectory_id, sizeof sample.trajectory_id));
          if (id.size() >= sizeof sample.trajectory_id) id = "?";
          spdlog::warn("DDS: trajectory {} refused: {}", text::quoted(id),
                       text::printable(r.rejection().text));
          send_status(dds::rejected(id, r.rejection()), requester);
          return;
        }
        dds::TrajectoryRequest& req = r.value();
        if (refuse_duplicate(req.trajectory_id, requester, "trajectory")) return;
        submit_tracked(loop, req.trajectory_id, req.trajectory, info.publication_handle, requester,
                       "trajectory");
      },
      kMaxTakenPerCycle);
  if (n < 0) spdlog::warn("DDS: taking trajectories failed: {}", dds::retcode_text(n));
}

bool DdsBridge::refuse_duplicate(const std::string& client_id,
                                 const std::optional<dds::ParticipantKey>& requester,
                                 const char* what) {
  for (const auto& [id, t] : tracks_) {
    if (t.client_id != client_id) continue;
    ++counters_.trajectories_rejected;
    send_status(dds::rejected(client_id,
                              dds::Rejection{static_cast<std::uint16_t>(BridgeReason::kDuplicateId),
                                             std::string("duplicate_id: ") + what +
                                                 "_id: " + text::quoted(client_id) +
                                                 " is still in flight (daemon trajectory " +
                                                 std::to_string(id) + "); choose a new id"}),
                requester);
    return true;
  }
  return false;
}

void DdsBridge::submit_tracked(runtime::ControlLoop& loop, const std::string& client_id,
                               const trajectory::JointTrajectory& trajectory,
                               dds_instance_handle_t writer,
                               const std::optional<dds::ParticipantKey>& requester,
                               const char* what) {
  const trajectory::SubmitResult s = loop.submit(trajectory);
  if (!s.accepted) {
    ++counters_.trajectories_rejected;
    const std::string name = trajectory::to_string(s.violation.reason);
    const std::string text = s.text.rfind(name, 0) == 0 ? s.text : name + ": " + s.text;
    spdlog::warn("DDS: {} {} refused: {}", what, text::quoted(client_id), text::printable(text));
    send_status(
        dds::rejected(client_id, dds::Rejection{dds::reason_code(s.violation.reason), text}),
        requester);
    return;
  }
  Track t;
  t.client_id = client_id;
  t.writer = writer;
  t.requester = requester;
  t.duration_s = trajectory.points.empty() ? 0.0 : trajectory.points.back().time_from_start;
  tracks_[s.id] = t;
  held_for_.clear();
  ros2_paused_ = false;
  spdlog::info("DDS: {} {} accepted as {} ({} points, {:.3f} s)", what, text::quoted(client_id),
               s.id, trajectory.points.size(), t.duration_s);
  dds::Reply a;
  a.id = client_id;
  a.outcome = dds::Outcome::kAccepted;
  a.reason_text = "accepted as daemon trajectory " + std::to_string(s.id);
  a.stamp_realtime_ns = clock_ns(CLOCK_REALTIME);
  send_status(a, requester);
}

void DdsBridge::handle_move(runtime::ControlLoop& loop, const dds::JointMoveSample& sample,
                            dds_instance_handle_t writer,
                            const std::optional<dds::ParticipantKey>& requester) {
  auto r = dds::from_sample(sample, incoming());
  if (!r) {
    ++counters_.trajectories_rejected;
    std::string id(sample.move_id, strnlen(sample.move_id, sizeof sample.move_id));
    if (id.size() >= sizeof sample.move_id) id = "?";
    spdlog::warn("DDS: move {} refused: {}", text::quoted(id), text::printable(r.rejection().text));
    send_status(dds::rejected(id, r.rejection()), requester);
    return;
  }
  const dds::MoveRequest& req = r.value();
  if (refuse_duplicate(req.move_id, requester, "move")) return;
  // Planned from where a trajectory starting now is stitched from; the follower checks the
  // motion against every limit as it does any trajectory's.
  const trajectory::DesiredSnapshot& snap = loop.desired_snapshot();
  const trajectory::JointTrajectory t =
      stream::plan_move(req.goal, trajectory::stitch_origin(snap), loop.config().trajectory);
  submit_tracked(loop, req.move_id, t, writer, requester, "move");
}

void DdsBridge::take_moves(runtime::ControlLoop& loop) {
  const dds_return_t n = move_reader_.take(
      [&](const dds::JointMoveSample& sample, const dds_sample_info_t& info) {
        ++counters_.trajectories_received;
        handle_move(loop, sample, info.publication_handle,
                    move_writers_.of(info.publication_handle));
      },
      kMaxTakenPerCycle);
  if (n < 0) spdlog::warn("DDS: taking moves failed: {}", dds::retcode_text(n));
}

void DdsBridge::take_ros2_commands(runtime::ControlLoop& loop) {
  const dds_return_t n = ros2_->take_state_commands(
      [&](const ros2::StateCommandIn& in) {
        ++counters_.commands_received;
        note_ros2_requester(in.participant);
        const std::string id =
            ros2::request_id(ros2::kStateCommand, ros2_->next_request(ros2::kStateCommand));
        const auto parsed = ros2::parse_command(in.sample.string);
        if (!parsed) {
          ++counters_.commands_rejected;
          spdlog::warn("ROS 2: state_command {} refused: {}", id,
                       text::printable(parsed.rejection().text));
          send_reply(dds::rejected(id, parsed.rejection()), in.participant);
          return;
        }
        const ros2::CrtkCommand command = parsed.value();
        const safety::State state = loop.status().state;
        const ros2::CommandPlan plan = ros2::plan(command, state);
        spdlog::info("ROS 2: state_command {} '{}'", id, ros2::to_string(command));
        dds::Reply reply;
        reply.id = id;
        reply.stamp_realtime_ns = clock_ns(CLOCK_REALTIME);
        switch (plan.action) {
          case ros2::CommandAction::kNative:
            if (queued_commands_.size() >= kMaxQueuedCommands) {
              ++counters_.commands_rejected;
              send_reply(
                  dds::rejected(id,
                                dds::Rejection{static_cast<std::uint16_t>(BridgeReason::kQueueFull),
                                               "queue_full: " + std::to_string(kMaxQueuedCommands) +
                                                   " commands are waiting for the loop; retry"}),
                  in.participant);
              return;
            }
            queued_commands_.push_back(PendingCommand{id, plan.native, control::ControlMode::kPd,
                                                      in.participant,
                                                      command == ros2::CrtkCommand::kPause});
            return;
          case ros2::CommandAction::kSucceed:
            reply.outcome = dds::Outcome::kSucceeded;
            reply.progress = 1.0;
            reply.reason_text = plan.text;
            break;
          case ros2::CommandAction::kResume:
            if (state == safety::State::kEnabled || state == safety::State::kTracking) {
              const bool was_paused = ros2_paused_ || !held_for_.empty();
              ros2_paused_ = false;
              held_for_.clear();  // the operator took over
              reply.outcome = dds::Outcome::kSucceeded;
              reply.progress = 1.0;
              reply.reason_text = was_paused ? "resume: done, the arm holds its set point and "
                                               "takes the next motion command"
                                             : "resume: done, the arm was not paused";
            } else {
              ++counters_.commands_rejected;
              reply.outcome = dds::Outcome::kRejected;
              reply.reason_code = reason_code(safety::Refusal::kNotEnabled);
              reply.reason_text = std::string("not_enabled: resume refused in state ") +
                                  safety::to_string(state) + " (the arm is not enabled)";
            }
            break;
          case ros2::CommandAction::kRefuse:
            ++counters_.commands_rejected;
            reply.outcome = dds::Outcome::kRejected;
            reply.reason_code = static_cast<std::uint16_t>(ros2::Ros2Reason::kNotSupported);
            reply.reason_text = plan.text;
            break;
        }
        send_reply(reply, in.participant);
      },
      kMaxTakenPerCycle);
  if (n < 0) spdlog::warn("ROS 2: taking state commands failed: {}", dds::retcode_text(n));
}

void DdsBridge::take_ros2_streams(runtime::ControlLoop& loop) {
  dds::IncomingOptions opts = incoming();
  opts.now_monotonic_ns = clock_ns(CLOCK_MONOTONIC);
  struct Input {
    ros2::JointInput input;
    stream::StreamKind kind;
    const char* topic;
  };
  for (const Input& i :
       {Input{ros2::JointInput::kServo, stream::StreamKind::kServo, ros2::kServoJp},
        Input{ros2::JointInput::kInterpolate, stream::StreamKind::kInterpolate,
              ros2::kInterpolateJp}}) {
    const dds_return_t n = ros2_->take_joint_states(
        i.input,
        [&](const ros2::JointStateIn& in) {
          note_ros2_requester(in.participant);
          const std::string console = ros2::console_id(in.participant);
          const std::uint64_t seq = ros2_->next_sequence(i.input, in.participant);
          // A zero header.stamp is stamped with the writer's DDS source timestamp, not the
          // receipt: samples taken together in one service cycle would otherwise share one
          // instant and their steps look infinitely fast.
          const std::int64_t written =
              in.written_realtime_ns > 0 ? in.written_realtime_ns : clock_ns(CLOCK_REALTIME);
          std::optional<dds::Rejection> r =
              ros2::to_servo_sample(in.sample, config_.arm_id, console, seq, written, *ros2_servo_);
          if (r) {
            streams_->refuse_unmapped(console, seq, *r);
          } else {
            r = streams_->offer(loop, *ros2_servo_, i.kind, opts);
          }
          // A ROS node rarely reads StreamStatus: the refusal is answered on CommandReply too.
          if (r) send_reply(dds::rejected(ros2::request_id(i.topic, seq), *r), in.participant);
        },
        kMaxTakenPerCycle);
    if (n < 0) spdlog::warn("ROS 2: taking {} failed: {}", i.topic, dds::retcode_text(n));
  }
}

void DdsBridge::take_ros2_moves(runtime::ControlLoop& loop) {
  const dds_return_t n = ros2_->take_joint_states(
      ros2::JointInput::kMove,
      [&](const ros2::JointStateIn& in) {
        ++counters_.trajectories_received;
        note_ros2_requester(in.participant);
        const std::string id = ros2::request_id(ros2::kMoveJp, ros2_->next_request(ros2::kMoveJp));
        if (auto r = ros2::to_move_sample(in.sample, config_.arm_id, id, *ros2_move_)) {
          ++counters_.trajectories_rejected;
          spdlog::warn("ROS 2: move {} refused: {}", id, text::printable(r->text));
          send_status(dds::rejected(id, *r), in.participant);
          return;
        }
        handle_move(loop, *ros2_move_, in.writer, in.participant);
      },
      kMaxTakenPerCycle);
  if (n < 0) spdlog::warn("ROS 2: taking move_jp failed: {}", dds::retcode_text(n));
}

void DdsBridge::publish_ros2_state(runtime::ControlLoop& loop, bool force) {
  if (!ros2_) return;
  const runtime::StatusSnapshot& s = loop.status();
  // A pause lasts until the arm leaves ENABLED or something moves it again.
  if (s.state != safety::State::kEnabled || s.streaming) ros2_paused_ = false;
  const bool paused = ros2_paused_ || !held_for_.empty();
  ros2_->publish_state(ros2::operating_state(s, paused), clock_ns(CLOCK_REALTIME), force);
}

void DdsBridge::check_liveliness(runtime::ControlLoop& loop) {
  liveliness_scratch_.clear();
  liveliness_.drain(liveliness_scratch_);
  for (const dds::LivelinessEvent& ev : liveliness_scratch_) {
    // Only a writer whose lease ran out (crashed, unplugged) is lost; one deleted cleanly (a
    // client that exits after its trajectory was accepted) just leaves, which is not a loss.
    if (!ev.lost) continue;
    for (auto& [id, t] : tracks_) {
      if (t.lost || t.writer != ev.writer) continue;
      t.lost = true;
      if (id != active_id_ && loop.status().trajectory_id != id) continue;  // queued, not running
      on_publisher_lost(loop, t);
    }
  }
}

void DdsBridge::on_publisher_lost(runtime::ControlLoop& loop, Track& t) {
  ++counters_.liveliness_lost;
  const bool hold = config_.dds.on_client_lost == ClientLostPolicy::kHold;
  t.lost_text = "publisher_lost: the publisher of trajectory " + text::quoted(t.client_id) +
                " lost liveliness (no sign of life within its lease; client crashed or "
                "unplugged); " +
                (hold ? "holding position (dds.on_client_lost: hold)"
                      : "continuing (dds.on_client_lost: continue)");
  spdlog::warn("DDS: {}", t.lost_text);
  dds::Reply r;
  r.id = t.client_id;
  r.outcome = dds::Outcome::kAccepted;
  r.reason_code = static_cast<std::uint16_t>(BridgeReason::kPublisherLost);
  r.reason_text = t.lost_text;
  r.stamp_realtime_ns = clock_ns(CLOCK_REALTIME);
  send_status(r, t.requester);
  if (hold) {
    held_for_ = t.lost_text;
    // Ahead of every queued client command: the arm stops before anything queued is acted on.
    queued_commands_.push_front(
        PendingCommand{"", dds::CommandKind::kHold, control::ControlMode::kPd, std::nullopt});
    forward_commands(loop);
  }
}

void DdsBridge::on_telemetry(const runtime::TelemetryRecord& rec) {
  if (rec.trajectory_id != active_id_) {
    active_id_ = rec.trajectory_id;
    const auto it = tracks_.find(rec.trajectory_id);
    if (it != tracks_.end() && !it->second.started) {
      it->second.started = true;
      it->second.first_tick_ns = rec.time_ns;
      // The first tick that used it: ACCEPTED again, stamped with that tick's time.
      dds::Reply r;
      r.id = it->second.client_id;
      r.outcome = dds::Outcome::kAccepted;
      r.reason_text = "running since tick " + std::to_string(rec.tick);
      r.stamp_realtime_ns = rec.time_ns + realtime_offset_ns_;
      send_status(r, it->second.requester);
    }
  }
  (void)ticks_.publish(rec, realtime_offset_ns_);
  if (reliable_writer_ &&
      rec.tick % std::max<std::uint32_t>(1, config_.dds.telemetry_decimation) == 0) {
    dds::fill_telemetry(rec, realtime_offset_ns_, *reliable_sample_);
    (void)reliable_writer_->write(*reliable_sample_);
    dds::fill_setpoint(rec, realtime_offset_ns_, *reliable_setpoint_);
    (void)reliable_setpoint_writer_->write(*reliable_setpoint_);
  }
  last_record_tick_ = rec.tick;
  last_record_ns_ = rec.time_ns;
  if (ros2_ && rec.tick % std::max<std::uint32_t>(1, config_.dds.telemetry_decimation) == 0) {
    ros2_->publish_tick(rec, realtime_offset_ns_);
  }
}

void DdsBridge::on_outcome(runtime::ControlLoop& loop, const trajectory::Outcome& o) {
  const auto it = tracks_.find(o.id);
  if (it == tracks_.end()) return;  // submitted by another front end
  const Track t = it->second;
  tracks_.erase(it);
  dds::Reply r;
  r.id = t.client_id;
  r.outcome = to_outcome(o.kind);
  r.reason_code = dds::reason_code(o.violation.reason);
  r.reason_text = loop.describe(o);
  r.stamp_realtime_ns = clock_ns(CLOCK_REALTIME);
  if (o.kind == trajectory::OutcomeKind::kSucceeded) {
    r.progress = 1.0;
    ++counters_.trajectories_succeeded;
  } else {
    if (o.kind == trajectory::OutcomeKind::kAborted) ++counters_.trajectories_aborted;
    if (o.kind == trajectory::OutcomeKind::kRejected) {
      ++counters_.trajectories_rejected;
      // As every other refusal's text, this one (rejected at activation, by the RT side's
      // stitch) starts with the reason's stable name, so that clients can parse it.
      r.reason_text = std::string(trajectory::to_string(o.violation.reason)) + ": " + r.reason_text;
    }
    if (t.started && t.duration_s > 0) {
      r.progress = std::clamp(
          static_cast<double>(clock_ns(CLOCK_MONOTONIC) - t.first_tick_ns) * 1e-9 / t.duration_s,
          0.0, 1.0);
    }
  }
  if (t.lost && o.kind == trajectory::OutcomeKind::kAborted &&
      o.violation.reason == trajectory::Reason::kHeld) {
    r.reason_code = static_cast<std::uint16_t>(BridgeReason::kPublisherLost);
    r.reason_text = t.lost_text + "; " + r.reason_text;
  }
  send_status(r, t.requester);
  if (o.id == active_id_) active_id_ = 0;
  publish_status(loop, true);
}

void DdsBridge::publish_progress(std::int64_t now_mono_ns) {
  for (const auto& [id, t] : tracks_) {
    if (!t.started || t.duration_s <= 0) continue;
    dds::Reply r;
    r.id = t.client_id;
    r.outcome = dds::Outcome::kAccepted;
    r.progress = std::clamp(
        static_cast<double>(now_mono_ns - t.first_tick_ns) * 1e-9 / t.duration_s, 0.0, 1.0);
    if (t.lost) {
      r.reason_code = static_cast<std::uint16_t>(BridgeReason::kPublisherLost);
      r.reason_text = t.lost_text;
    }
    r.stamp_realtime_ns = clock_ns(CLOCK_REALTIME);
    send_status(r, t.requester);
  }
}

void DdsBridge::publish_status(runtime::ControlLoop& loop, bool force) {
  const runtime::StatusSnapshot& s = loop.status();
  dds::ArmState a;
  a.stamp_realtime_ns = clock_ns(CLOCK_REALTIME);
  a.state = to_state(s.state);
  if (!held_for_.empty() && s.state == safety::State::kEnabled)
    a.state = dds::SupervisorState::kHolding;
  if (!held_for_.empty() && s.state != safety::State::kEnabled &&
      s.state != safety::State::kTracking) {
    held_for_.clear();  // disabled, faulted or e-stopped since: that is what matters now
  }
  a.mode = s.mode;
  if (const auto it = tracks_.find(s.trajectory_id); s.trajectory_id != 0 && it != tracks_.end()) {
    a.active_trajectory_id = it->second.client_id;
  } else if (s.trajectory_id != 0) {
    a.active_trajectory_id = "#" + std::to_string(s.trajectory_id);
  }
  if (s.fault.code != safety::FaultCode::kNone) {
    dds::FaultInfo f;
    f.code = static_cast<std::uint32_t>(s.fault.code);
    if (s.fault.joint >= 0 && static_cast<std::size_t>(s.fault.joint) < loop.joint_names().size()) {
      f.joint = loop.joint_names()[static_cast<std::size_t>(s.fault.joint)];
    }
    f.text = loop.describe(s.fault);
    a.faults.push_back(std::move(f));
  }
  if (!held_for_.empty()) {
    a.faults.push_back(
        dds::FaultInfo{static_cast<std::uint32_t>(BridgeReason::kPublisherLost), "", held_for_});
  }
  a.period_ns = loop.period_ns();
  a.wakeup_latency = to_latency(s.wake_latency);
  a.compute_time = to_latency(s.compute);
  a.overruns = s.overruns;
  a.wakeup_latency_lifetime = to_latency(s.wake_latency_lifetime);
  a.compute_time_lifetime = to_latency(s.compute_lifetime);
  a.window_ns = s.window_ns;
  a.counters = counters_;
  a.counters.ticks = s.tick;
  a.counters.telemetry_dropped = s.telemetry_dropped;
  a.counters.samples_malformed = malformed_.count();
  const ReplyGateCounters& cr = reply_gate_->counters();
  const ReplyGateCounters& sc = status_gate_->counters();
  a.counters.replies_unmatched = cr.unmatched + sc.unmatched;
  a.counters.replies_unacknowledged = cr.unacknowledged + sc.unacknowledged;
  a.counters.replies_failed = cr.failed + sc.failed;
  const auto now = Clock::now();
  const bool changed = !last_state_ || !same(*last_state_, a);
  if (!force && !changed && now - last_status_ < seconds(config_.dds.status_period_s)) return;
  try {
    dds::to_sample(config_.arm_id, a, *arm_sample_);
    const dds_return_t rc = arm_writer_.write(*arm_sample_);
    if (rc < 0) spdlog::warn("DDS: ArmStatus not sent: {}", dds::retcode_text(rc));
  } catch (const std::exception& e) {
    spdlog::error("DDS: ArmStatus not sent: {}", e.what());
  }
  last_status_ = now;
  last_state_ = std::move(a);
}

void DdsBridge::on_stop(runtime::ControlLoop& loop) {
  // The loop has stopped and its outcomes were drained; anything still in flight will never get
  // one from the loop, so it gets its final outcome here (nothing accepted goes unanswered).
  for (const auto& [id, t] : tracks_) {
    dds::Reply r;
    r.id = t.client_id;
    r.outcome = dds::Outcome::kAborted;
    r.reason_code = dds::reason_code(trajectory::Reason::kStopped);
    r.reason_text = "stopped: the daemon stopped (trajectory " + std::to_string(id) + ")";
    r.stamp_realtime_ns = clock_ns(CLOCK_REALTIME);
    send_status(r, t.requester);
  }
  tracks_.clear();
  // Commands the loop will never execute still get their one reply.
  auto refuse = [this](const PendingCommand& c) {
    if (c.request_id.empty()) return;
    ++counters_.commands_rejected;
    send_reply(dds::rejected(c.request_id,
                             dds::Rejection{static_cast<std::uint16_t>(BridgeReason::kStopping),
                                            std::string("stopping: the daemon stopped before ") +
                                                dds::to_string(c.kind) + " was executed"}),
               c.requester);
  };
  for (const auto& [seq, c] : commands_) refuse(c);
  for (const auto& c : queued_estops_) refuse(c);
  for (const auto& c : queued_commands_) refuse(c);
  commands_.clear();
  queued_estops_.clear();
  queued_commands_.clear();
  // Whatever still waits goes out now (the process is about to leave the domain), given a
  // moment to be discovered and acknowledged.
  reply_gate_->finish(kReplyFinishWait);
  status_gate_->finish(kReplyFinishWait);
  publish_status(loop, true);
  publish_ros2_state(loop, true);
  // The weights the service saves next (the loop has stopped: nothing changes them any more).
  // Stamped with the last tick's time when the service drained that tick's record.
  const std::uint64_t tick = loop.ticks();
  const std::int64_t stamp = tick == last_record_tick_ && last_record_ns_ != 0
                                 ? last_record_ns_ + realtime_offset_ns_
                                 : clock_ns(CLOCK_REALTIME);
  write_digest(tick, stamp, control::weights_digest(loop.controller()),
               control::weight_count(loop.controller()), true);
  // The process leaves the domain right after: every matched reader gets it first (bounded).
  const dds_return_t rc = dds_wait_for_acks(digest_writer_.get(), kFinalDigestAckWait.count());
  if (rc != DDS_RETCODE_OK) {
    spdlog::warn(
        "DDS: the final WeightsDigest was not acknowledged by every reader within {} ms: {}",
        std::chrono::duration_cast<std::chrono::milliseconds>(kFinalDigestAckWait).count(),
        dds::retcode_text(rc));
  }
}

void DdsBridge::publish_digest(runtime::ControlLoop& loop) {
  const runtime::WeightsSnapshot& w = loop.weights_snapshot();
  if (w.count == 0 || (digest_tick_ && *digest_tick_ == w.tick)) return;
  const std::span<const double> weights(w.weights.data(), w.count);
  write_digest(w.tick, w.time_ns + realtime_offset_ns_, control::weights_digest(weights), w.count,
               false);
}

void DdsBridge::write_digest(std::uint64_t tick, std::int64_t stamp_realtime_ns, std::uint64_t hash,
                             std::size_t count, bool final_digest) {
  dds::WeightsDigestSample& d = *digest_sample_;
  d.stamp = dds::to_time(stamp_realtime_ns);
  d.tick = tick;
  d.hash = hash;
  d.weight_count = static_cast<std::uint32_t>(count);
  d.final_digest = final_digest;
  const dds_return_t rc = digest_writer_.write(d);
  if (rc < 0) spdlog::warn("DDS: WeightsDigest not sent: {}", dds::retcode_text(rc));
  digest_tick_ = tick;
}

}  // namespace trocar::bridge
