#include "trocar/dds/tick_publisher.hpp"

#include <algorithm>
#include <stdexcept>

namespace trocar::dds {

// JointTelemetry.link_source carries tick::LinkSource's values as octets.
static_assert(static_cast<int>(tick::LinkSource::kNone) == 0 &&
              static_cast<int>(tick::LinkSource::kMeasured) == 1 &&
              static_cast<int>(tick::LinkSource::kEstimated) == 2);

// The streams carry a drive state as the IDL's enum, cast from the HAL's: the values must agree.
static_assert(static_cast<int>(hal::DriveState::kUnknown) == trocar_v1_DRIVE_UNKNOWN &&
              static_cast<int>(hal::DriveState::kDisabled) == trocar_v1_DRIVE_DISABLED &&
              static_cast<int>(hal::DriveState::kEnabled) == trocar_v1_DRIVE_ENABLED &&
              static_cast<int>(hal::DriveState::kQuickStop) == trocar_v1_DRIVE_QUICK_STOP &&
              static_cast<int>(hal::DriveState::kFault) == trocar_v1_DRIVE_FAULT);

namespace {

// Gives every per-joint sequence of a sample its final length once, so publish() only overwrites.
template <class... Seq>
void preallocate(std::uint32_t n, Seq&... seqs) {
  (resize_sequence(seqs, n), ...);
}

void set_names(trocar_v1_JointNames& names, const std::vector<std::string>& joint_names) {
  resize_sequence(names, static_cast<std::uint32_t>(joint_names.size()));
  for (std::size_t j = 0; j < joint_names.size(); ++j) {
    if (joint_names[j].empty() || !set_string(names._buffer[j], joint_names[j])) {
      throw std::invalid_argument("TickPublisher: joint name '" + joint_names[j] +
                                  "' is empty or longer than " + std::to_string(kMaxNameLength));
    }
  }
}

}  // namespace

TickPublisher::TickPublisher(const Participant& participant, std::string arm_id,
                             const std::vector<std::string>& joint_names,
                             const TickPublisherOptions& options)
    : joint_count_(static_cast<std::uint32_t>(joint_names.size())),
      options_(options),
      setpoint_topic_(participant),
      telemetry_topic_(participant),
      setpoint_writer_(participant, setpoint_topic_, stream_qos(arm_id, options.deadline)),
      telemetry_writer_(participant, telemetry_topic_, stream_qos(arm_id, options.deadline)) {
  if (joint_names.size() > kMaxJoints) {
    throw std::invalid_argument("TickPublisher: " + std::to_string(joint_names.size()) +
                                " joints, at most " + std::to_string(kMaxJoints));
  }
  if (options.decimation == 0)
    throw std::invalid_argument("TickPublisher: decimation must be >= 1");
  if (arm_id.empty() || !set_string(setpoint_->arm_id, arm_id) ||
      !set_string(telemetry_->arm_id, arm_id)) {
    throw std::invalid_argument("TickPublisher: arm id '" + arm_id + "' is empty or longer than " +
                                std::to_string(kMaxArmIdLength));
  }
  set_names(setpoint_->name, joint_names);
  set_names(telemetry_->name, joint_names);
  JointSetpointSample& s = *setpoint_;
  preallocate(joint_count_, s.position, s.velocity, s.acceleration);
  JointTelemetrySample& t = *telemetry_;
  preallocate(joint_count_, t.position, t.velocity, t.effort, t.position_error, t.velocity_error,
              t.pd_torque, t.nn_torque, t.learning_rate_input, t.learning_rate_feedback,
              t.learning_rate_output, t.drive_state, t.link_position, t.link_source,
              t.max_abs_output_weight);
}

void fill_telemetry(const tick::TickRecord& record, std::int64_t realtime_minus_monotonic_ns,
                    JointTelemetrySample& t) noexcept {
  t.tick = record.tick;
  t.stamp = to_time(record.time_ns + realtime_minus_monotonic_ns);
  t.monotonic_ns = record.time_ns;
  t.stream_sequence_number = record.stream_sequence;
  const std::uint32_t n = std::min(record.joint_count, t.position._length);
  for (std::uint32_t j = 0; j < n; ++j) {
    const tick::JointTick& in = record.joints[j];
    t.position._buffer[j] = in.position;
    t.velocity._buffer[j] = in.velocity;
    t.effort._buffer[j] = in.effort;
    t.position_error._buffer[j] = in.error;
    t.velocity_error._buffer[j] = in.velocity_error;
    t.pd_torque._buffer[j] = in.pd_torque;
    t.nn_torque._buffer[j] = in.nn_torque;
    t.learning_rate_input._buffer[j] = in.delta1;
    t.learning_rate_feedback._buffer[j] = in.delta2;
    t.learning_rate_output._buffer[j] = in.delta3;
    t.drive_state._buffer[j] = static_cast<trocar_v1_DriveState>(in.drive_state);
  }
  // The instrument-side fields: a sample that was not given them (their sequences empty) goes
  // out without them, as an older daemon's would.
  for (std::uint32_t j = 0; j < std::min(n, t.link_position._length); ++j) {
    t.link_position._buffer[j] = record.joints[j].link_position;
  }
  for (std::uint32_t j = 0; j < std::min(n, t.link_source._length); ++j) {
    t.link_source._buffer[j] = static_cast<std::uint8_t>(record.joints[j].link_source);
  }
  for (std::uint32_t j = 0; j < std::min(n, t.max_abs_output_weight._length); ++j) {
    t.max_abs_output_weight._buffer[j] = record.joints[j].max_abs_output_weight;
  }
}

void fill_setpoint(const tick::TickRecord& record, std::int64_t realtime_minus_monotonic_ns,
                   JointSetpointSample& s) noexcept {
  s.tick = record.tick;
  s.stamp = to_time(record.time_ns + realtime_minus_monotonic_ns);
  s.monotonic_ns = record.time_ns;
  const std::uint32_t n = std::min(
      {record.joint_count, s.position._length, s.velocity._length, s.acceleration._length});
  for (std::uint32_t j = 0; j < n; ++j) {
    const tick::JointTick& in = record.joints[j];
    s.position._buffer[j] = in.desired_position;
    s.velocity._buffer[j] = in.desired_velocity;
    s.acceleration._buffer[j] = in.desired_acceleration;
  }
}

dds_return_t TickPublisher::publish(const tick::TickRecord& record,
                                    std::int64_t realtime_minus_monotonic_ns) noexcept {
  if (record.joint_count != joint_count_) {
    ++malformed_;
    return DDS_RETCODE_BAD_PARAMETER;
  }
  if (record.tick % options_.decimation != 0) return DDS_RETCODE_OK;
  dds_return_t rc = DDS_RETCODE_OK;

  if (options_.setpoints) {
    fill_setpoint(record, realtime_minus_monotonic_ns, *setpoint_);
    rc = setpoint_writer_.write(*setpoint_);
    if (rc < 0) ++write_failures_;
  }

  fill_telemetry(record, realtime_minus_monotonic_ns, *telemetry_);
  const dds_return_t rc2 = telemetry_writer_.write(*telemetry_);
  if (rc2 < 0) ++write_failures_;
  if (rc >= 0 && rc2 >= 0) ++published_;
  return rc < 0 ? rc : rc2;
}

}  // namespace trocar::dds
