#pragma once
/// @file
/// Validated conversions between the IDL samples and the daemon's own types.
///
/// Incoming samples (from any client, so untrusted) are checked for everything the wire format
/// allows but the daemon cannot use: unterminated, empty or overlong strings, sequence lengths
/// beyond the IDL bounds or inconsistent with the joint names, non-finite values, malformed times,
/// unknown enum values and another arm's id. A malformed sample is refused with a reason code and
/// a text naming the field and the value; it never crashes. What is left to the daemon's own
/// validation (trocar::trajectory limits) is semantic: known joints, duplicates, limits, times.
///
/// All functions are non-RT (they allocate).

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include "trocar/control/config.hpp"
#include "trocar/dds/endpoint.hpp"
#include "trocar/dds/topics.hpp"
#include "trocar/stream/gate.hpp"
#include "trocar/stream/move.hpp"
#include "trocar/trajectory/trajectory.hpp"

namespace trocar::dds {

/// Reason codes of refusals found on the wire, beyond trocar::trajectory::Reason (whose values
/// 0–99 are used unchanged where they fit: kNoJoints, kEmpty, kTooManyPoints, kSizeMismatch,
/// kNonFinite). The whole code table is in idl/README.md.
enum class WireReason : std::uint16_t {
  kWrongArm = 100,     ///< arm_id is not this daemon's arm.
  kBadString = 101,    ///< a string is empty where required, unterminated or holds bad bytes.
  kUnknownEnum = 102,  ///< an enum value outside the IDL's enumerators.
  kBadTime = 103,      ///< nanosec ≥ 1e9, a negative instant, or a start too far ahead.
  kBadSequence = 104,  ///< a sequence longer than its IDL bound, or with no buffer.
};

/// Short stable name of a wire reason ("wrong_arm", …).
const char* to_string(WireReason reason) noexcept;

/// Why a sample was refused: reason code (CommandReply/TrajectoryStatus reason_code) and text.
struct Rejection {
  std::uint16_t code = 0;
  std::string text;  ///< "<stable name>: <field>: <what is wrong>", e.g.
                     ///< "size_mismatch: points[2].velocities: 2 values for 3 joint names".
};

[[nodiscard]] constexpr std::uint16_t reason_code(trajectory::Reason r) noexcept {
  return static_cast<std::uint16_t>(r);
}
[[nodiscard]] constexpr std::uint16_t reason_code(WireReason r) noexcept {
  return static_cast<std::uint16_t>(r);
}

/// A converted value or the rejection.
template <class T>
class Result {
 public:
  Result(T value) : v_(std::move(value)) {}                  // NOLINT(google-explicit-constructor)
  Result(Rejection rejection) : v_(std::move(rejection)) {}  // NOLINT(google-explicit-constructor)
  [[nodiscard]] bool ok() const noexcept { return v_.index() == 0; }
  [[nodiscard]] explicit operator bool() const noexcept { return ok(); }
  /// Precondition: ok().
  [[nodiscard]] T& value() & { return std::get<0>(v_); }
  [[nodiscard]] const T& value() const& { return std::get<0>(v_); }
  [[nodiscard]] T&& value() && { return std::get<0>(std::move(v_)); }
  /// Precondition: !ok().
  [[nodiscard]] const Rejection& rejection() const { return std::get<1>(v_); }

 private:
  std::variant<T, Rejection> v_;
};

/// @name Times. IDL Time is CLOCK_REALTIME (ROS 2 builtin_interfaces); the daemon runs on
/// CLOCK_MONOTONIC.
/// @{
[[nodiscard]] trocar_v1_Time to_time(std::int64_t realtime_ns) noexcept;
[[nodiscard]] std::int64_t to_ns(const trocar_v1_Time& t) noexcept;
[[nodiscard]] trocar_v1_Duration to_duration_sample(double seconds) noexcept;
/// CLOCK_REALTIME − CLOCK_MONOTONIC now [ns]: monotonic = realtime − this.
[[nodiscard]] std::int64_t realtime_minus_monotonic_ns() noexcept;
/// @}

// ---------------------------------------------------------------------------------------------
// Incoming (daemon side)

/// Context of the checks on an incoming sample.
struct IncomingOptions {
  std::string arm_id;  ///< this daemon's arm; samples for another arm are refused (kWrongArm).
  /// Maps an absolute start time to CLOCK_MONOTONIC (realtime_minus_monotonic_ns() at receipt).
  std::int64_t realtime_minus_monotonic_ns = 0;
  /// START_AT later than this after now is refused (kBadTime): almost always a clock mix-up.
  double max_start_lead_s = 3600.0;
  /// "Now" on CLOCK_REALTIME [ns] for that check; 0: read the clock.
  std::int64_t now_realtime_ns = 0;
  /// "Now" on CLOCK_MONOTONIC [ns], a streamed sample's receipt; 0: read the clock.
  std::int64_t now_monotonic_ns = 0;
};

/// A trajectory as the daemon takes it, with the id its status is reported under.
struct TrajectoryRequest {
  std::string trajectory_id;
  trajectory::JointTrajectory trajectory;
};

/// The commands of the IDL's CommandKind.
enum class CommandKind : std::uint8_t {
  kEnable,
  kDisable,
  kEstop,
  kReset,
  kHold,
  kCancel,
  kSetMode
};
const char* to_string(CommandKind kind) noexcept;

/// A command as the daemon takes it.
struct CommandRequest {
  std::string request_id;
  CommandKind kind = CommandKind::kHold;
  control::ControlMode mode = control::ControlMode::kPd;  ///< for kSetMode.
};

[[nodiscard]] Result<TrajectoryRequest> from_sample(const JointTrajectorySample& sample,
                                                    const IncomingOptions& options);
[[nodiscard]] Result<CommandRequest> from_sample(const CommandSample& sample,
                                                 const IncomingOptions& options);
/// A streamed sample (servo_jp or interpolate_jp, `kind`), its stamp mapped to CLOCK_MONOTONIC
/// with options.realtime_minus_monotonic_ns and `received_ns` set to `options.now_monotonic_ns`
/// (0: read the clock). The gate (trocar::stream::StreamGate) checks the rest.
[[nodiscard]] Result<stream::StreamInput> from_sample(const JointServoSample& sample,
                                                      stream::StreamKind kind,
                                                      const IncomingOptions& options);
/// A move's goal, with the id its TrajectoryStatus is reported under.
struct MoveRequest {
  std::string move_id;
  stream::MoveGoal goal;
};
[[nodiscard]] Result<MoveRequest> from_sample(const JointMoveSample& sample,
                                              const IncomingOptions& options);

/// StreamStatus content.
struct StreamState {
  std::int64_t stamp_realtime_ns = 0;
  bool active = false;
  stream::StreamKind kind = stream::StreamKind::kServo;
  std::string owner;
  std::uint64_t applied_sequence = 0;
  std::int64_t interpolate_delay_ns = 0;
  std::uint64_t received = 0, accepted = 0, refused = 0, skipped = 0;
  std::uint64_t started = 0, ended = 0, deadline_holds = 0;
  std::string last_console;
  std::uint64_t last_sequence = 0;
  std::uint16_t reason_code = 0;
  std::string reason_text;
};
void to_sample(std::string_view arm_id, const StreamState& state, StreamStatusSample& out);
/// Client side: reads a StreamStatus, refusing a malformed one.
[[nodiscard]] Result<StreamState> from_sample(const StreamStatusSample& sample);
/// Client side: builds a JointServo sample (stamp: `stamp_realtime_ns`).
/// @throws std::invalid_argument if something exceeds an IDL bound (names the field).
void to_sample(std::string_view arm_id, const stream::StreamInput& input,
               std::int64_t stamp_realtime_ns, JointServoSample& out);
/// Client side: builds a JointMove sample. @throws std::invalid_argument on an IDL bound.
void to_sample(std::string_view arm_id, const MoveRequest& request, JointMoveSample& out);

// ---------------------------------------------------------------------------------------------
// Outgoing (daemon side) and client-side builders

/// The IDL's Outcome.
enum class Outcome : std::uint8_t {
  kAccepted,
  kRejected,
  kSucceeded,
  kAborted,
  kReplaced,
  kCancelled
};
const char* to_string(Outcome outcome) noexcept;

/// A CommandReply or TrajectoryStatus.
struct Reply {
  std::string id;  ///< request_id or trajectory_id.
  Outcome outcome = Outcome::kAccepted;
  std::uint16_t reason_code = 0;
  std::string reason_text;  ///< truncated to kMaxTextLength.
  double progress = 0.0;
  std::int64_t stamp_realtime_ns = 0;
};

/// A rejection as a REJECTED reply.
[[nodiscard]] Reply rejected(std::string id, const Rejection& rejection, std::int64_t stamp_ns = 0);

/// The IDL's SupervisorState.
enum class SupervisorState : std::uint8_t {
  kDisabled,
  kEnabled,
  kTracking,
  kHolding,
  kFault,
  kEstop
};
const char* to_string(SupervisorState state) noexcept;

struct FaultInfo {
  std::uint32_t code = 0;
  std::string joint;
  std::string text;
};
struct LatencyInfo {
  std::uint64_t count = 0;
  std::int64_t p50_ns = 0, p99_ns = 0, p999_ns = 0, max_ns = 0;
};
/// ArmStatus content.
struct ArmState {
  std::int64_t stamp_realtime_ns = 0;
  SupervisorState state = SupervisorState::kDisabled;
  control::ControlMode mode = control::ControlMode::kPd;
  std::string active_trajectory_id;
  std::vector<FaultInfo> faults;  ///< the first kMaxFaults are sent.
  std::int64_t period_ns = 0;
  LatencyInfo wakeup_latency;  ///< over the last completed reporting window (idl: LoopTiming)
  LatencyInfo compute_time;    ///< over the last completed reporting window
  std::uint64_t overruns = 0;
  LatencyInfo wakeup_latency_lifetime;  ///< every tick from the start to that window's end
  LatencyInfo compute_time_lifetime;    ///< every tick from the start to that window's end
  std::int64_t window_ns = 0;           ///< length of that window; 0 until one has ended
  trocar_v1_ArmCounters counters{};
};

/// Strings are truncated to their bounds (outgoing texts are ours, a cut is better than nothing).
/// @throws std::invalid_argument if arm_id does not fit (a configuration error).
void to_sample(std::string_view arm_id, const Reply& reply, CommandReplySample& out);
void to_sample(std::string_view arm_id, const Reply& reply, TrajectoryStatusSample& out);
void to_sample(std::string_view arm_id, const ArmState& state, ArmStatusSample& out);

/// Client side: builds a JointTrajectory sample. The start instant (trajectory.start_time_ns,
/// CLOCK_MONOTONIC) is sent as CLOCK_REALTIME using `realtime_minus_monotonic_ns`.
/// @throws std::invalid_argument if something exceeds an IDL bound (names the field).
void to_sample(std::string_view arm_id, const TrajectoryRequest& request,
               JointTrajectorySample& out,
               std::int64_t realtime_minus_monotonic_ns = dds::realtime_minus_monotonic_ns());
/// Client side: builds a Command sample. @throws std::invalid_argument on an overlong string.
void to_sample(std::string_view arm_id, const CommandRequest& request, CommandSample& out);

/// Client side: reads a reply / status / arm status, refusing malformed ones like the daemon does.
[[nodiscard]] Result<Reply> from_sample(const CommandReplySample& sample);
[[nodiscard]] Result<Reply> from_sample(const TrajectoryStatusSample& sample);
[[nodiscard]] Result<ArmState> from_sample(const ArmStatusSample& sample);

/// IDL ↔ daemon enum mappings; std::nullopt for a value outside the IDL's enumerators.
[[nodiscard]] std::optional<control::ControlMode> to_control_mode(
    const trocar_v1_ControlMode& m) noexcept;
[[nodiscard]] trocar_v1_ControlMode to_idl(control::ControlMode m) noexcept;

}  // namespace trocar::dds
