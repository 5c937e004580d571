#include "trocar/ros2/ros2_profile.hpp"

#include <spdlog/spdlog.h>

#include <chrono>
#include <cstring>

namespace trocar::ros2 {
namespace {

// The daemon's writers never wait long for a slow ROS reader: keep-last overwrites its oldest
// sample instead (the service thread must not stall for one subscriber).
constexpr std::chrono::nanoseconds kWriteMaxBlocking = std::chrono::milliseconds(1);

}  // namespace

dds::Qos default_qos(std::chrono::nanoseconds max_blocking) {
  dds::Qos q;
  q.reliable(max_blocking).keep_last(kRosDefaultDepth).volatile_durability().xcdr1();
  return q;
}

dds::Qos tick_writer_qos(std::chrono::nanoseconds max_blocking) {
  dds::Qos q;
  q.reliable(max_blocking).keep_last(kTickWriterDepth).volatile_durability().xcdr1();
  return q;
}

dds::Qos latched_qos() {
  dds::Qos q;
  q.reliable(kWriteMaxBlocking).keep_last(1).transient_local().xcdr1();
  return q;
}

Ros2Profile::JointReader::JointReader(const dds::Participant& p, const std::string& name,
                                      const dds::Qos& qos)
    : topic(p, name), reader(p, topic, qos), writers(reader.get()) {}

Ros2Profile::Ros2Profile(const dds::Participant& participant, const Ros2Config& config,
                         std::string arm_id, const std::vector<std::string>& joint_names,
                         ToolPoseFn tool_pose, PassiveJoints passive)
    : arm_id_(std::move(arm_id)),
      namespace_(resolved_namespace(config, arm_id_)),
      frame_(resolved_base_frame(config, arm_id_)),
      tool_pose_(std::move(tool_pose)),
      measured_js_topic_(participant, dds_topic_name(namespace_, kMeasuredJs)),
      setpoint_js_topic_(participant, dds_topic_name(namespace_, kSetpointJs)),
      measured_cp_topic_(participant, dds_topic_name(namespace_, kMeasuredCp)),
      operating_state_topic_(participant, dds_topic_name(namespace_, kOperatingState)),
      state_command_topic_(participant, dds_topic_name(namespace_, kStateCommand)),
      measured_js_writer_(participant, measured_js_topic_, tick_writer_qos(kWriteMaxBlocking)),
      setpoint_js_writer_(participant, setpoint_js_topic_, tick_writer_qos(kWriteMaxBlocking)),
      measured_cp_writer_(participant, measured_cp_topic_, tick_writer_qos(kWriteMaxBlocking)),
      operating_state_writer_(participant, operating_state_topic_, latched_qos()),
      state_command_reader_(participant, state_command_topic_, default_qos(kWriteMaxBlocking)),
      state_command_writers_(state_command_reader_.get()),
      servo_(participant, dds_topic_name(namespace_, kServoJp), default_qos(kWriteMaxBlocking)),
      interpolate_(participant, dds_topic_name(namespace_, kInterpolateJp),
                   default_qos(kWriteMaxBlocking)),
      move_(participant, dds_topic_name(namespace_, kMoveJp), default_qos(kWriteMaxBlocking)),
      joint_count_(joint_names.size()),
      passive_(std::move(passive)),
      q_(joint_names.size() + passive_.names.size(), 0.0) {
  std::vector<std::string> measured_names = joint_names;
  measured_names.insert(measured_names.end(), passive_.names.begin(), passive_.names.end());
  prepare_joint_state(*measured_js_, frame_, measured_names);
  prepare_joint_state(*setpoint_js_, frame_, joint_names);
  measured_cp_->header.frame_id = dds_string_dup(frame_.c_str());
  operating_state_->header.frame_id = dds_string_dup("");
  operating_state_->state = dds_string_dup(to_string(CrtkState::kDisabled));
  spdlog::info(
      "ROS 2 / CRTK profile: namespace {} (DDS topics rt{}/...), frame {}, default partition{}{}",
      namespace_, namespace_, frame_, tool_pose_ ? "" : "; no tool model: no measured_cp",
      passive_.names.empty() ? std::string()
                             : "; " + std::to_string(passive_.names.size()) +
                                   " passive joints in measured_js and measured_cp (readings "
                                   "older than " +
                                   std::to_string(passive_.max_age_cycles) + " cycles not used)");
}

Ros2Profile::JointReader& Ros2Profile::reader(JointInput input) noexcept {
  switch (input) {
    case JointInput::kServo:
      return servo_;
    case JointInput::kInterpolate:
      return interpolate_;
    case JointInput::kMove:
      return move_;
  }
  return servo_;
}

void Ros2Profile::count(dds_return_t rc) noexcept {
  if (rc < 0) {
    ++write_failures_;
  } else {
    ++published_;
  }
}

void Ros2Profile::publish_tick(const tick::TickRecord& record,
                               std::int64_t realtime_minus_monotonic_ns) {
  // Not this loop's record.
  if (record.joint_count != joint_count_ || record.passive_count != passive_.names.size()) return;
  fill_joint_state(record, realtime_minus_monotonic_ns, JointStateKind::kMeasured, *measured_js_);
  const bool passive_fresh = fill_passive_state(record, passive_.max_age_cycles, *measured_js_);
  count(measured_js_writer_.write(*measured_js_));
  fill_joint_state(record, realtime_minus_monotonic_ns, JointStateKind::kSetpoint, *setpoint_js_);
  count(setpoint_js_writer_.write(*setpoint_js_));
  if (!tool_pose_) {
    log_drops(record);
    return;
  }
  if (!passive_fresh) {
    ++measured_cp_stale_;
    log_drops(record);
    return;
  }
  tool_joint_positions(record, q_);
  for (std::size_t k = 0; k < passive_.names.size(); ++k) {
    q_[joint_count_ + k] = record.passive[k].position;
  }
  Pose p;
  if (!tool_pose_(q_, p)) return;
  PoseStampedSample& s = *measured_cp_;
  s.header.stamp = measured_js_->header.stamp;
  s.pose.position.x = p.x;
  s.pose.position.y = p.y;
  s.pose.position.z = p.z;
  s.pose.orientation.x = p.qx;
  s.pose.orientation.y = p.qy;
  s.pose.orientation.z = p.qz;
  s.pose.orientation.w = p.qw;
  count(measured_cp_writer_.write(s));
  log_drops(record);
}

void Ros2Profile::log_drops(const tick::TickRecord& record) {
  if (write_failures_ == write_failures_logged_ &&
      measured_cp_stale_ == measured_cp_stale_logged_) {
    return;
  }
  const auto now = std::chrono::steady_clock::now();
  const bool first = write_failures_logged_ == 0 && measured_cp_stale_logged_ == 0;
  if (!first && now - last_drop_log_ < std::chrono::seconds(1)) return;
  last_drop_log_ = now;
  if (measured_cp_stale_ != measured_cp_stale_logged_) {
    std::string oldest;
    std::uint32_t age = 0;
    for (std::size_t k = 0; k < passive_.names.size(); ++k) {
      if (record.passive[k].age_cycles >= age) {
        age = record.passive[k].age_cycles;
        oldest = passive_.names[k];
      }
    }
    spdlog::warn(
        "ROS 2: measured_cp not published for {} tick(s) since the last line ({} in all): a "
        "passive joint's reading is older than {} cycles (now: '{}' {} cycles)",
        measured_cp_stale_ - measured_cp_stale_logged_, measured_cp_stale_, passive_.max_age_cycles,
        oldest, age);
    measured_cp_stale_logged_ = measured_cp_stale_;
  }
  if (write_failures_ != write_failures_logged_) {
    spdlog::warn("ROS 2: {} per-tick write(s) failed since the last line ({} in all)",
                 write_failures_ - write_failures_logged_, write_failures_);
    write_failures_logged_ = write_failures_;
  }
}

void Ros2Profile::publish_state(const OperatingState& state, std::int64_t stamp_realtime_ns,
                                bool force) {
  if (!force && last_state_ && *last_state_ == state) return;
  OperatingStateSample& s = *operating_state_;
  const trocar_v1_Time t = dds::to_time(stamp_realtime_ns);
  s.header.stamp.sec = t.sec;
  s.header.stamp.nanosec = t.nanosec;
  dds_free(s.state);
  s.state = dds_string_dup(to_string(state.state));
  s.is_homed = state.is_homed;
  s.is_busy = state.is_busy;
  const dds_return_t rc = operating_state_writer_.write(s);
  count(rc);
  if (rc < 0) {
    spdlog::warn("ROS 2: operating_state not written: {}", dds::retcode_text(rc));
    return;
  }
  last_state_ = state;
}

std::uint64_t Ros2Profile::next_sequence(JointInput input,
                                         const std::optional<dds::ParticipantKey>& participant) {
  return ++sequences_[{input, participant.value_or(dds::ParticipantKey{})}];
}

std::uint64_t Ros2Profile::next_request(const char* topic) { return ++requests_[topic]; }

}  // namespace trocar::ros2
