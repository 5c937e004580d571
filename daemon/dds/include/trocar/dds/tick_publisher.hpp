#pragma once
/// @file
/// The per-tick setpoint and telemetry streams, from the RT thread's plain records to DDS.
///
/// The RT thread never touches DDS: it fills a TickRecord (trivially copyable, fixed size) and
/// try_push()es it into a preallocated wait-free ring (trocar::rt::SpscRing<TickRecord>), skipping
/// when full. A non-RT publisher thread calls TickPublisher::drain(ring), which pops every record
/// and writes one JointSetpoint and one JointTelemetry sample for it (or for every
/// `decimation`-th tick). The samples are preallocated, so draining allocates nothing in trocar
/// (Cyclone's serialisation may).

#include <array>
#include <chrono>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <type_traits>
#include <vector>

#include "trocar/dds/convert.hpp"
#include "trocar/dds/endpoint.hpp"

namespace trocar::dds {

/// One joint at one tick.
struct JointTick {
  double desired_position = 0.0;        ///< θd
  double desired_velocity = 0.0;        ///< θ̇d
  double desired_acceleration = 0.0;    ///< θ̈d
  double position = 0.0;                ///< measured θ
  double velocity = 0.0;                ///< measured θ̇
  double effort = 0.0;                  ///< measured torque/force
  double position_error = 0.0;          ///< e = θd − θ
  double velocity_error = 0.0;          ///< ė
  double pd_torque = 0.0;               ///< kp·e + kd·ė
  double nn_torque = 0.0;               ///< N
  double learning_rate_input = 0.0;     ///< effective δ1
  double learning_rate_feedback = 0.0;  ///< effective δ2
  double learning_rate_output = 0.0;    ///< δ3
  DriveState drive_state = DriveState::kUnknown;
};

/// Everything the streams carry about one tick. Filled by the RT thread.
struct TickRecord {
  std::uint64_t tick = 0;
  std::int64_t monotonic_ns = 0;  ///< CLOCK_MONOTONIC of the tick.
  std::int64_t realtime_ns = 0;   ///< CLOCK_REALTIME of the tick.
  std::uint32_t joint_count = 0;  ///< joints used in `joints` (≤ kMaxJoints).
  std::array<JointTick, kMaxJoints> joints{};
};
static_assert(std::is_trivially_copyable_v<TickRecord>, "TickRecord travels through an SpscRing");

struct TickPublisherOptions {
  std::chrono::nanoseconds deadline = kDefaultStreamDeadline;  ///< offered deadline.
  std::uint32_t decimation = 1;  ///< publish ticks with tick % decimation == 0 (≥ 1).
  bool setpoints = true;         ///< also publish JointSetpoint.
};

/// Writes JointSetpoint and JointTelemetry for one arm. Use from one non-RT thread.
class TickPublisher {
 public:
  /// @throws std::invalid_argument on more than kMaxJoints joints, an overlong name or arm id, or
  /// decimation 0; trocar::dds::Error if Cyclone refuses an entity.
  TickPublisher(const Participant& participant, std::string arm_id,
                const std::vector<std::string>& joint_names,
                const TickPublisherOptions& options = {});

  /// Publishes one record (subject to decimation). Records with joint_count other than the joint
  /// names' count are counted as malformed and not sent.
  /// @return DDS_RETCODE_OK, or the first Cyclone error of the two writes.
  dds_return_t publish(const TickRecord& record) noexcept;

  /// Pops and publishes up to `max` records from a ring (anything with bool try_pop(TickRecord&)).
  /// @return records popped.
  template <class Ring>
  requires requires(Ring& r, TickRecord& t) {
    { r.try_pop(t) } -> std::convertible_to<bool>;
  }
  std::size_t drain(Ring& ring,
                    std::size_t max = std::numeric_limits<std::size_t>::max()) noexcept {
    std::size_t n = 0;
    while (n < max && ring.try_pop(scratch_)) {
      (void)publish(scratch_);
      ++n;
    }
    return n;
  }

  [[nodiscard]] std::uint64_t published() const noexcept { return published_; }
  [[nodiscard]] std::uint64_t write_failures() const noexcept { return write_failures_; }
  [[nodiscard]] std::uint64_t malformed() const noexcept { return malformed_; }

  [[nodiscard]] Writer<JointTelemetrySample>& telemetry_writer() noexcept {
    return telemetry_writer_;
  }
  [[nodiscard]] Writer<JointSetpointSample>& setpoint_writer() noexcept { return setpoint_writer_; }

 private:
  std::uint32_t joint_count_;
  TickPublisherOptions options_;
  Topic<JointSetpointSample> setpoint_topic_;
  Topic<JointTelemetrySample> telemetry_topic_;
  Writer<JointSetpointSample> setpoint_writer_;
  Writer<JointTelemetrySample> telemetry_writer_;
  Sample<JointSetpointSample> setpoint_;
  Sample<JointTelemetrySample> telemetry_;
  TickRecord scratch_{};
  std::uint64_t published_ = 0;
  std::uint64_t write_failures_ = 0;
  std::uint64_t malformed_ = 0;
};

}  // namespace trocar::dds
