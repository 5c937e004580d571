#pragma once
/// @file
/// The per-tick setpoint and telemetry streams, from the control loop's tick records to DDS.
///
/// The RT thread never touches DDS: it writes a trocar::tick::TickRecord (trivially copyable,
/// fixed size) into a slot of a preallocated wait-free ring, skipping when full. The non-RT
/// side hands each record it pops to TickPublisher::publish() (or lets drain(ring) pop them), which
/// writes one JointSetpoint and one JointTelemetry sample straight from it (or for every
/// `decimation`-th tick); nothing copies the record into another type first. The samples are
/// preallocated, so publishing allocates nothing in trocar (Cyclone's serialisation may).

#include <chrono>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "trocar/dds/convert.hpp"
#include "trocar/dds/endpoint.hpp"
#include "trocar/tick/tick_record.hpp"

namespace trocar::dds {

// One bound of joints per arm: a tick record always fits the IDL's per-joint sequences, and the
// IDL never carries an arm the control loop could not serve.
static_assert(kMaxJoints == tick::kMaxJoints,
              "idl/trocar.idl kMaxJoints must equal trocar::tick::kMaxJoints");

/// Writes one record's per-joint values and stamps into a JointTelemetry sample whose arm id,
/// names and sequences are already set (as TickPublisher's own sample, or a second writer's);
/// joints beyond the sample's sequence length are left out. Allocates nothing.
/// @param realtime_minus_monotonic_ns CLOCK_REALTIME − CLOCK_MONOTONIC for the sample's stamp.
void fill_telemetry(const tick::TickRecord& record, std::int64_t realtime_minus_monotonic_ns,
                    JointTelemetrySample& sample) noexcept;

/// Writes one record's desired positions, velocities, accelerations and stamps into a
/// JointSetpoint sample whose arm id, names and sequences are already set (as fill_telemetry()
/// does for telemetry). Allocates nothing.
void fill_setpoint(const tick::TickRecord& record, std::int64_t realtime_minus_monotonic_ns,
                   JointSetpointSample& sample) noexcept;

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

  /// Publishes one record (subject to decimation), stamped CLOCK_REALTIME = record.time_ns +
  /// `realtime_minus_monotonic_ns`. Records with joint_count other than the joint names' count are
  /// counted as malformed and not sent.
  /// @return DDS_RETCODE_OK, or the first Cyclone error of the two writes.
  dds_return_t publish(
      const tick::TickRecord& record,
      std::int64_t realtime_minus_monotonic_ns = dds::realtime_minus_monotonic_ns()) noexcept;

  /// Pops and publishes up to `max` records from a ring (anything with
  /// bool try_pop(tick::TickRecord&)), stamped as publish() does.
  /// @return records popped.
  template <class Ring>
  requires requires(Ring& r, tick::TickRecord& t) {
    { r.try_pop(t) } -> std::convertible_to<bool>;
  }
  std::size_t drain(Ring& ring,
                    std::int64_t realtime_minus_monotonic_ns = dds::realtime_minus_monotonic_ns(),
                    std::size_t max = std::numeric_limits<std::size_t>::max()) noexcept {
    std::size_t n = 0;
    while (n < max && ring.try_pop(scratch_)) {
      (void)publish(scratch_, realtime_minus_monotonic_ns);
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
  tick::TickRecord scratch_{};
  std::uint64_t published_ = 0;
  std::uint64_t write_failures_ = 0;
  std::uint64_t malformed_ = 0;
};

}  // namespace trocar::dds
