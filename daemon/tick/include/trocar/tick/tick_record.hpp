#pragma once
/// @file
/// One control tick as plain data: what the control loop computed and measured in one period.
///
/// The RT thread writes one TickRecord per tick straight into a slot of a preallocated wait-free
/// ring (trocar::rt::SpscRing<TickRecord>::try_push_with); the non-RT service thread pops it,
/// hands it to its clients, and the DDS publisher writes the JointSetpoint and JointTelemetry
/// samples straight from it. It is the one type of a tick in the daemon, so its joint bound,
/// kMaxJoints, is the one bound of joints per arm: the IDL's `kMaxJoints` equals it (a
/// static_assert in trocar/dds/tick_publisher.hpp).

#include <array>
#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "trocar/hal/joint_bus.hpp"
#include "trocar/safety/config.hpp"
#include "trocar/safety/supervisor.hpp"

namespace trocar::tick {

/// Most joints of one arm: one control loop serves at most this many, and every per-joint sequence
/// of the DDS interface is bounded by it (the Table 1 arm has 11).
inline constexpr std::size_t kMaxJoints = 16;

/// Most passive joints (measured only, hal::JointBus::passive_joint_names()) of one arm: one
/// control loop reads at most this many (the Table 1 arm has 3, joints 4-6).
inline constexpr std::size_t kMaxPassiveJoints = 8;

/// Where JointTick::link_position comes from.
enum class LinkSource : std::uint8_t {
  kNone = 0,      ///< no link-side position this tick: link_position is 0 and meaningless
  kMeasured = 1,  ///< a link-side encoder (hal::JointFeedback::has_link_position)
  /// The motor position less the deflection the controller's shaping predicted (motor sensing
  /// only): θm − δ̂. Only as good as the predicted link torque and the configured stiffness.
  kEstimated = 2,
};

/// One joint at one tick (plain data).
struct JointTick {
  double desired_position = 0.0;      ///< θd [rad] (or [m])
  double desired_velocity = 0.0;      ///< θ̇d
  double desired_acceleration = 0.0;  ///< θ̈d
  double position = 0.0;              ///< measured θ (motor side)
  double velocity = 0.0;              ///< measured θ̇
  double effort = 0.0;                ///< the drive's actual torque [N·m] (or force [N])
  double error = 0.0;                 ///< e = θd − θ
  double velocity_error = 0.0;        ///< ė = θ̇d − θ̇
  double pd_torque = 0.0;             ///< kp·e + kd·ė
  double nn_torque = 0.0;             ///< N, the network's output
  double torque = 0.0;                ///< commanded, after the supervisor (limits, blend)
  double delta1 = 0.0;                ///< effective learning rate δ1 (input weights) this tick
  double delta2 = 0.0;                ///< effective δ2 (feedback weights)
  double delta3 = 0.0;                ///< effective δ3 (output weights)
  std::uint32_t flags = 0;            ///< control::JointFlag bits
  hal::DriveState drive_state = hal::DriveState::kUnknown;
  LinkSource link_source = LinkSource::kNone;  ///< whether link_position is known, and how
  double link_position = 0.0;  ///< link-side θl [rad] (the instrument), when link_source ≠ kNone
  /// max_j |ω(3)_j| of the joint's network after this tick: Theorem 1 assumes it below 1.
  double max_abs_output_weight = 0.0;
};

/// One passive joint at one tick: its encoder reading as the loop read it right after the
/// drives' feedback (hal::JointBus::read_passive()).
struct PassiveTick {
  double position = 0.0;  ///< joint-side θ [rad] (or [m]); the last reading, however old
  /// Cycles since the reading was produced (hal::PassiveFeedback::age_cycles); UINT32_MAX when
  /// this tick's read failed (no reading to judge: treat as stale).
  std::uint32_t age_cycles = 0;
};

/// One tick of one arm (plain data, fixed size: RT → non-RT through a ring).
struct TickRecord {
  std::uint64_t tick = 0;
  std::int64_t time_ns = 0;          ///< CLOCK_MONOTONIC deadline of the tick (woke this + latency)
  std::int64_t wake_latency_ns = 0;  ///< wake-up − deadline
  std::int64_t compute_ns = 0;       ///< duration of the previous tick's work
  safety::State state = safety::State::kDisabled;
  control::ControlMode mode = control::ControlMode::kPd;
  std::uint64_t trajectory_id = 0;  ///< active trajectory, 0 if none
  /// Sequence number of the console's stream sample this tick followed, 0 if no stream drove it.
  std::uint64_t stream_sequence = 0;
  std::uint32_t joint_count = 0;  ///< joints used in `joints` (≤ kMaxJoints)
  std::array<JointTick, kMaxJoints> joints{};
  /// Passive joints used in `passive` (the loop's passive_joint_names(), in that order; 0 when
  /// the bus measures none).
  std::uint32_t passive_count = 0;
  std::array<PassiveTick, kMaxPassiveJoints> passive{};
};
static_assert(std::is_trivially_copyable_v<TickRecord>, "TickRecord travels through an SpscRing");

}  // namespace trocar::tick
