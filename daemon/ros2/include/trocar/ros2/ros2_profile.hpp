#pragma once
/// @file
/// The ROS 2 / CRTK profile's readers and writers on the bridge's participant: ROS 2's names
/// (rt/<namespace>/<name>, the rosidl type names of idl/ros2.idl), the default partition and
/// ROS 2's default QoS (operating_state latched), XCDR1. The bridge (trocar::bridge::DdsBridge)
/// drives it from its service thread: it publishes what on_telemetry() gets and routes what is
/// taken here through the native command, stream and move paths. Non-RT.

#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "trocar/dds/endpoint.hpp"
#include "trocar/dds/matching.hpp"
#include "trocar/dds/participant.hpp"
#include "trocar/ros2/ros2_config.hpp"
#include "trocar/ros2/ros2_mapping.hpp"
#include "trocar/ros2/ros2_topics.hpp"

namespace trocar::ros2 {

/// The tool tip's pose for the joint positions `q`, in the base frame: the loop's joints (loop
/// order; link side where known), then the bus's passive joints (PassiveJoints::names order; their
/// encoder readings) when the profile has any. @return false when there is none. Called on the
/// service thread once per published tick: it must not block and should not allocate.
using ToolPoseFn = std::function<bool(std::span<const double> q, Pose& out)>;

/// The passive joints (measured only: hal::JointBus::passive_joint_names()) the loop's records
/// carry (tick::TickRecord::passive), and how old a reading may be.
struct PassiveJoints {
  std::vector<std::string> names;  ///< the loop's passive_joint_names(); empty: none
  /// A reading older than this many cycles is not used: measured_js gives NaN as its position and
  /// measured_cp is not published for that tick (counted: measured_cp_stale()). The daemon uses
  /// the supervisor's bound on the drives' feedback (safety.max_feedback_age_cycles).
  std::uint32_t max_age_cycles = 0;
};

/// The JointState inputs.
enum class JointInput : std::uint8_t { kServo, kInterpolate, kMove };

/// One ROS JointState taken, with who sent it.
struct JointStateIn {
  const JointStateSample& sample;
  std::optional<dds::ParticipantKey> participant;  ///< nullopt: the writer already left
  dds_instance_handle_t writer = 0;
  /// When the writer wrote it (DDS source timestamp, the writer's CLOCK_REALTIME) [ns]; 0 if
  /// the sample carries none.
  std::int64_t written_realtime_ns = 0;
};

/// One state_command taken.
struct StateCommandIn {
  const StringStampedSample& sample;
  std::optional<dds::ParticipantKey> participant;
};

class Ros2Profile {
 public:
  /// Creates every topic, reader and writer. `tool_pose` empty: no measured_cp. `passive`: the
  /// passive joints measured_js lists after the loop's joints and measured_cp's `q` ends with.
  /// @throws trocar::dds::Error
  Ros2Profile(const dds::Participant& participant, const Ros2Config& config, std::string arm_id,
              const std::vector<std::string>& joint_names, ToolPoseFn tool_pose,
              PassiveJoints passive = {});
  Ros2Profile(const Ros2Profile&) = delete;
  Ros2Profile& operator=(const Ros2Profile&) = delete;

  [[nodiscard]] const std::string& ros_namespace() const noexcept { return namespace_; }
  [[nodiscard]] const std::string& base_frame() const noexcept { return frame_; }

  /// Publishes one tick's measured_js, setpoint_js and (with a tool pose) measured_cp. Never
  /// throws; a failed write is counted. A record of another joint or passive-joint count than
  /// this profile's is not this loop's: nothing is published.
  ///
  /// measured_js: the loop's joints, then the passive joints (names in that order). Every array
  /// has one entry per name, as sensor_msgs/JointState asks when a field is given at all: a
  /// passive joint's velocity and effort are NaN (an encoder only, no drive), its position NaN
  /// too when its reading is older than PassiveJoints::max_age_cycles. setpoint_js: the loop's
  /// joints only (nothing drives a passive joint). measured_cp: from every joint's measured
  /// angle; not published while a passive reading is too old (measured_cp_stale()).
  void publish_tick(const tick::TickRecord& record, std::int64_t realtime_minus_monotonic_ns);
  /// Publishes operating_state if it differs from the last one published (or `force`).
  void publish_state(const OperatingState& state, std::int64_t stamp_realtime_ns, bool force);

  /// Takes up to `max` state_command samples: fn(const StateCommandIn&).
  template <class Fn>
  dds_return_t take_state_commands(Fn&& fn, std::size_t max) {
    return state_command_reader_.take(
        [&](const StringStampedSample& s, const dds_sample_info_t& info) {
          fn(StateCommandIn{s, state_command_writers_.of(info.publication_handle)});
        },
        max);
  }
  /// Takes up to `max` JointStates of `input`: fn(const JointStateIn&).
  template <class Fn>
  dds_return_t take_joint_states(JointInput input, Fn&& fn, std::size_t max) {
    JointReader& r = reader(input);
    return r.reader.take(
        [&](const JointStateSample& s, const dds_sample_info_t& info) {
          fn(JointStateIn{s, r.writers.of(info.publication_handle), info.publication_handle,
                          info.source_timestamp > 0 ? info.source_timestamp : 0});
        },
        max);
  }

  /// The next sequence number of a stream sample from `participant` on `input`: 1, 2, … in
  /// receipt order, per participant and topic (ROS samples have none).
  [[nodiscard]] std::uint64_t next_sequence(JointInput input,
                                            const std::optional<dds::ParticipantKey>& participant);
  /// The next request number of `topic` (state_command, move_jp): 1, 2, … per daemon run.
  [[nodiscard]] std::uint64_t next_request(const char* topic);

  /// The stream readers, for the bridge's waitset (a sample wakes the service thread).
  [[nodiscard]] dds_entity_t servo_reader() const noexcept { return servo_.reader.get(); }
  [[nodiscard]] dds_entity_t interpolate_reader() const noexcept {
    return interpolate_.reader.get();
  }

  [[nodiscard]] std::uint64_t published() const noexcept { return published_; }
  [[nodiscard]] std::uint64_t write_failures() const noexcept { return write_failures_; }
  /// Ticks whose measured_cp was not published because a passive joint's reading was older than
  /// PassiveJoints::max_age_cycles (a pose from an old set-up angle would be silently wrong).
  [[nodiscard]] std::uint64_t measured_cp_stale() const noexcept { return measured_cp_stale_; }

  /// The topic name (ROS 2 form, "/arm0/measured_js") of `name`.
  [[nodiscard]] std::string ros_topic(const char* name) const { return namespace_ + "/" + name; }

 private:
  struct JointReader {
    JointReader(const dds::Participant& p, const std::string& name, const dds::Qos& qos);
    dds::Topic<JointStateSample> topic;
    dds::Reader<JointStateSample> reader;
    dds::WriterParticipants writers;
  };
  JointReader& reader(JointInput input) noexcept;
  void count(dds_return_t rc) noexcept;
  /// Journals new write failures and suppressed measured_cp ticks (rate-limited). Non-RT.
  void log_drops(const tick::TickRecord& record);

  std::string arm_id_;
  std::string namespace_;
  std::string frame_;
  ToolPoseFn tool_pose_;
  dds::Topic<JointStateSample> measured_js_topic_;
  dds::Topic<JointStateSample> setpoint_js_topic_;
  dds::Topic<PoseStampedSample> measured_cp_topic_;
  dds::Topic<OperatingStateSample> operating_state_topic_;
  dds::Topic<StringStampedSample> state_command_topic_;
  dds::Writer<JointStateSample> measured_js_writer_;
  dds::Writer<JointStateSample> setpoint_js_writer_;
  dds::Writer<PoseStampedSample> measured_cp_writer_;
  dds::Writer<OperatingStateSample> operating_state_writer_;
  dds::Reader<StringStampedSample> state_command_reader_;
  dds::WriterParticipants state_command_writers_;
  JointReader servo_;
  JointReader interpolate_;
  JointReader move_;

  dds::Sample<JointStateSample> measured_js_;
  dds::Sample<JointStateSample> setpoint_js_;
  dds::Sample<PoseStampedSample> measured_cp_;
  dds::Sample<OperatingStateSample> operating_state_;
  std::size_t joint_count_ = 0;  // the loop's joints
  PassiveJoints passive_;
  std::vector<double> q_;  // the tool tip's joint positions (loop's, then passive), preallocated
  std::optional<OperatingState> last_state_;
  std::map<std::pair<JointInput, dds::ParticipantKey>, std::uint64_t> sequences_;
  std::map<std::string, std::uint64_t> requests_;
  std::uint64_t published_ = 0;
  std::uint64_t write_failures_ = 0;
  std::uint64_t measured_cp_stale_ = 0;
  // The journal's view of the two counters: one line at the first, then at most one a second
  // with what happened since (a stale encoder at 1 kHz must not flood it).
  std::uint64_t write_failures_logged_ = 0;
  std::uint64_t measured_cp_stale_logged_ = 0;
  std::chrono::steady_clock::time_point last_drop_log_{};
};

}  // namespace trocar::ros2
