#pragma once
/// @file
/// A surgeon's console streaming set points, in CRTK's vocabulary: `servo` (each sample applied at
/// the next control tick), `interpolate` (a lower-rate or jittery stream the daemon smooths at the
/// control rate, a stated delay behind) and `move` (one goal; see move.hpp). This header holds
/// what both sides share: the configuration, the sample as the RT side takes it, and the reasons
/// a sample or a stream is refused or ends.
///
/// Who checks what: the non-RT StreamGate (gate.hpp) checks every sample on its own and against
/// the previous one of its stream (joints, finite, soft limits, age, sequence, velocity and
/// acceleration of the step) and owns the console ownership; the RT StreamFollower (follower.hpp)
/// checks what only the tick knows (the first sample of a stream is within the capture tolerance
/// of the set point the arm follows at that tick; the arm is enabled) and ends a stream that went
/// quiet for longer than its deadline.

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>

#include "trocar/tick/tick_record.hpp"
#include "trocar/trajectory/limits.hpp"

namespace trocar::stream {

/// Joints of one sample at most (the loop's bound).
inline constexpr std::size_t kMaxJoints = tick::kMaxJoints;
/// servo carries a sample's acceleration over at most this many control periods after its stamp
/// (then a quiet stream coasts at constant velocity); the gate's stoppability check assumes it.
inline constexpr double kAccelerationPeriods = 5.0;

/// CRTK's two streaming commands.
enum class StreamKind : std::uint8_t {
  kServo = 0,        ///< servo_jp: applied at the next tick, extrapolated with its velocity.
  kInterpolate = 1,  ///< interpolate_jp: smoothed at the control rate, interpolate_delay_s late.
};
const char* to_string(StreamKind kind) noexcept;

/// Why a sample was refused or a stream ended. The codes continue the table of idl/README.md
/// (trajectory reasons 1–99 are used unchanged for non_finite, size_mismatch, position_limit,
/// unknown_joint and duplicate_joint).
enum class StreamReason : std::uint16_t {
  kNone = 0,
  kNotOwner = 120,          ///< another console owns the arm's stream.
  kStale = 121,             ///< the sample's stamp is older than max_age_s (or ahead of now).
  kOutOfSequence = 122,     ///< sequence_number not above the console's last one.
  kVelocityStep = 123,      ///< the step from the previous sample needs more than max_velocity.
  kAccelerationStep = 124,  ///< ... or more than max_acceleration.
  kCapture = 125,           ///< a stream's first sample is not within capture_tolerance.
  kWrongJoints = 126,       ///< the names are not exactly the arm's joints.
  kNotEnabled = 127,        ///< the arm's torque is off (disabled, fault, e-stop).
  kPreempted = 128,         ///< a trajectory or a move took over (the stream ended).
  kDeadline = 129,          ///< the stream went quiet for longer than deadline_s: the arm held.
  kQueueFull = 130,         ///< the ring to the RT side was full (the service thread is late).
  kHeld = 131,              ///< the operator's hold, cancel or a stop ended the stream.
  kStreamEnded = 132,       ///< a sample of a stream that has already ended; start a new one.
  kReplaced = 133,          ///< the owner switched servo ↔ interpolate (a new stream began).
  /// A servo stream\'s first sample\'s velocity (given, or 0) differs from the set point\'s by more
  /// than one tick at max_acceleration (a console streaming on through a hold, a moving hand).
  kVelocityCapture = 134,
};
/// Short stable name ("not_owner", …).
const char* to_string(StreamReason reason) noexcept;
[[nodiscard]] constexpr std::uint16_t reason_code(StreamReason r) noexcept {
  return static_cast<std::uint16_t>(r);
}

/// Configuration of streaming (the daemon's `stream` section). Plain struct with defaults.
struct StreamConfig {
  /// A stream quiet (no sample received) for longer than this ends: the arm holds, decelerating
  /// within max_acceleration, at the first tick after it [s]. At least 2 control periods.
  double deadline_s = 0.02;
  /// A sample whose stamp is older than this when the daemon takes it is refused (stale) [s]. The
  /// stamp is the console's CLOCK_REALTIME: the console and the daemon need one clock (the same
  /// host, or PTP-synchronised hosts).
  double max_age_s = 0.05;
  /// A stamp this far ahead of the daemon's clock is refused too (a clock mix-up) [s].
  double max_lead_s = 0.005;
  /// A stream's first sample must be within this of the set point the arm follows [rad] or [m]:
  /// a stream never makes the set point jump. Each joint uses at most its max_velocity · period
  /// (one tick's step at its limit).
  double capture_tolerance = 0.002;
  /// interpolate: the stream is played back this long after its stamps [s], so a sample late by
  /// up to delay − its spacing still arrives before it is needed.
  double interpolate_delay_s = 0.006;
  /// interpolate: bandwidth of the third-order filter that makes θd, θ̇d, θ̈d continuous [Hz],
  /// in (0, 200]. It tracks the piecewise reference with its slope as feed-forward, so it adds
  /// no lag on a ramp; it integrates in steps of at most 0.25/ω whatever the period.
  double interpolate_bandwidth_hz = 30.0;
  /// Samples in flight from the service thread to the RT thread (power of two).
  std::size_t ring = 64;
};

/// Checks the section against the loop it serves (`period_s`, the joints' limits).
/// @throws base::ConfigError naming the key and the value, e.g.
/// "stream.deadline_s: 0.001 must be in [2 · period_s, 1] = [0.002, 1]".
void validate(const StreamConfig& config, double period_s,
              const trajectory::TrajectoryLimits& limits, const std::string& path = "stream");

/// One accepted sample as the RT side takes it: plain data of fixed size, the joints in the
/// loop's order.
struct StreamSample {
  StreamKind kind = StreamKind::kServo;
  /// The stream it belongs to (the gate numbers a console's streams from 1; a new number is a
  /// new stream, which must pass the capture check).
  std::uint32_t stream = 0;
  std::uint64_t sequence = 0;
  std::int64_t stamp_ns = 0;     ///< the console's sampling instant on CLOCK_MONOTONIC.
  std::int64_t received_ns = 0;  ///< when the daemon took it, CLOCK_MONOTONIC.
  bool has_velocity = false;
  bool has_effort = false;
  std::array<double, kMaxJoints> position{};
  std::array<double, kMaxJoints> velocity{};  ///< θ̇d feed-forward (has_velocity).
  std::array<double, kMaxJoints> effort{};    ///< torque feed-forward (has_effort).
  /// servo: θ̈d at the stamp, from the velocities of this sample and the one before (0 for a
  /// stream's first); the gate fills it (and, without velocities given, velocity too: the step's,
  /// corrected from the step's middle to its end).
  std::array<double, kMaxJoints> acceleration{};
};

/// What the RT side reports back (RT → non-RT, plain data).
struct StreamEvent {
  enum class Kind : std::uint8_t {
    kStarted,  ///< a stream's first sample passed the capture check; the stream drives the arm.
    kRefused,  ///< a sample refused at the tick (capture, not enabled, stream ended).
    kEnded,    ///< the stream ended (deadline, preempted, held, replaced).
  };
  Kind kind = Kind::kStarted;
  StreamKind stream_kind = StreamKind::kServo;
  std::uint32_t stream = 0;
  std::uint64_t sequence = 0;  ///< the sample's (kEnded: the last one the stream applied).
  StreamReason reason = StreamReason::kNone;
  int joint = -1;            ///< loop index of the offending joint, or -1.
  double value = 0.0;        ///< e.g. the distance to the set point.
  double limit = 0.0;        ///< e.g. the capture tolerance.
  std::int64_t time_ns = 0;  ///< the tick.
  /// kEnded: when the stream's last sample was taken (CLOCK_MONOTONIC).
  std::int64_t last_received_ns = 0;
};

}  // namespace trocar::stream
