#pragma once
/// @file
/// What the ROS 2 / CRTK profile means, as pure functions: trocard's states as CRTK operating
/// states, CRTK state commands as trocard's commands, sensor_msgs/JointState to and from the
/// native samples, and the ids a ROS sample (which has none) is given. The bridge does the I/O.
///
/// Incoming JointStates are converted into the native JointServo / JointMove samples and then go
/// through exactly the native checks (trocar::dds::from_sample, the stream gate, the follower):
/// the conversion refuses only what a native sample cannot hold (a name longer than
/// kMaxNameLength, more than kMaxJoints values), with the native wire codes 101 / 104.
///
/// Non-RT (allocates), except fill_joint_state() / fill_pose() on preallocated samples.

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "trocar/dds/convert.hpp"
#include "trocar/dds/matching.hpp"
#include "trocar/ros2/ros2_topics.hpp"
#include "trocar/runtime/control_loop.hpp"
#include "trocar/tick/tick_record.hpp"

namespace trocar::ros2 {

/// Reason codes the profile adds to the table of idl/README.md.
enum class Ros2Reason : std::uint16_t {
  kUnknownCommand = 110,  ///< a state_command string that is not one of CRTK's six.
  kNotSupported = 111,    ///< a CRTK command trocard has no counterpart for (unhome).
};

/// CRTK's operating states (crtk_msgs/OperatingState.state).
enum class CrtkState : std::uint8_t { kDisabled, kEnabled, kPaused, kFault };
/// "DISABLED", "ENABLED", "PAUSED", "FAULT".
const char* to_string(CrtkState state) noexcept;

/// crtk_msgs/OperatingState content.
struct OperatingState {
  CrtkState state = CrtkState::kDisabled;
  bool is_homed = true;
  bool is_busy = false;
  friend bool operator==(const OperatingState&, const OperatingState&) = default;
};

/// trocard's state as CRTK's: DISABLED ← disabled; ENABLED ← enabled or tracking; PAUSED ←
/// enabled and `paused` (a CRTK pause not resumed, or the hold after a lost publisher); FAULT ←
/// fault or e-stop. is_homed is always true (trocard's joint positions are absolute from the first
/// feedback: it has no homing step); is_busy: a trajectory, a move or a stream drives the arm.
[[nodiscard]] OperatingState operating_state(const runtime::StatusSnapshot& status,
                                             bool paused) noexcept;

/// CRTK's state commands (crtk_msgs/StringStamped.string on state_command).
enum class CrtkCommand : std::uint8_t { kEnable, kDisable, kPause, kResume, kHome, kUnhome };
/// "enable", "disable", "pause", "resume", "home", "unhome".
const char* to_string(CrtkCommand command) noexcept;
/// The command a state_command string names (exactly, lower case), or the refusal (110
/// unknown_command naming the string, printable).
[[nodiscard]] dds::Result<CrtkCommand> parse_command(const char* text);

/// What trocard does for a CRTK command (see idl/README.md, ROS 2 / CRTK profile).
enum class CommandAction : std::uint8_t {
  kNative,   ///< send `native` to the supervisor (its reply is the answer)
  kSucceed,  ///< nothing to do: answered SUCCEEDED at once
  kResume,   ///< end the pause (SUCCEEDED if the arm is enabled, else not_enabled)
  kRefuse,   ///< no counterpart: refused (111 not_supported)
};
struct CommandPlan {
  CommandAction action = CommandAction::kRefuse;
  dds::CommandKind native = dds::CommandKind::kHold;
  std::string text;  ///< for kSucceed / kRefuse: the reply's reason text
};
/// enable → ENABLE; disable → DISABLE; pause → HOLD; resume → ends the pause; home → ENABLE when
/// disabled (a CRTK client homes to power the arm), nothing when the arm is already enabled (is
/// homed); unhome → refused (not_supported).
[[nodiscard]] CommandPlan plan(CrtkCommand command, safety::State state);

/// @name Ids of ROS samples (which carry none).
/// @{
/// "ros2/<topic>/<n>" (topic: state_command, move_jp, servo_jp, interpolate_jp).
[[nodiscard]] std::string request_id(std::string_view topic, std::uint64_t n);
/// "ros2/<32 lower-case hex digits of the writer's participant GUID>", or "ros2/unknown" when the
/// writer already left. One ROS participant is one console.
[[nodiscard]] std::string console_id(const std::optional<dds::ParticipantKey>& participant);
/// @}

/// Fills a native JointServo from a ROS JointState: arm_id, `console`, `sequence`, stamp (a zero
/// header.stamp, as `ros2 topic pub` sends, means "when it was written": `written_realtime_ns`, the
/// DDS source timestamp where the sample has one), names and values
/// as given. @return the refusal when the sample cannot be held natively (101 bad_string: a name
/// longer than kMaxNameLength; 104 bad_sequence: more than kMaxJoints names or values).
[[nodiscard]] std::optional<dds::Rejection> to_servo_sample(
    const JointStateSample& in, std::string_view arm_id, std::string_view console,
    std::uint64_t sequence, std::int64_t written_realtime_ns, dds::JointServoSample& out);
/// Fills a native JointMove from a ROS JointState's names and positions (its velocity and effort
/// are not used: a move plans its own motion). Refusals as to_servo_sample().
[[nodiscard]] std::optional<dds::Rejection> to_move_sample(const JointStateSample& in,
                                                           std::string_view arm_id,
                                                           std::string_view move_id,
                                                           dds::JointMoveSample& out);

/// Which JointState of a tick.
enum class JointStateKind : std::uint8_t {
  kMeasured,  ///< measured position, velocity, effort (the drive's torque), as JointTelemetry
  kSetpoint,  ///< desired position, velocity, and the commanded torque as effort
};
/// Prepares a JointState for `names` (frame, names, value buffers), so that fill_joint_state()
/// does not allocate.
void prepare_joint_state(JointStateSample& out, std::string_view frame,
                         const std::vector<std::string>& names);
/// One tick's JointState: header.stamp = the tick's time on CLOCK_REALTIME (as JointTelemetry's
/// stamp), values of `kind`. Precondition: prepared for record.joint_count joints. No allocation.
void fill_joint_state(const tick::TickRecord& record, std::int64_t realtime_minus_monotonic_ns,
                      JointStateKind kind, JointStateSample& out) noexcept;
/// The passive joints of a tick into a measured JointState prepared for record.joint_count +
/// record.passive_count names, after the loop's joints: position = the reading, NaN when its age
/// is above `max_age_cycles`; velocity and effort NaN (an encoder measures neither).
/// @return true when every reading is within max_age_cycles (none: true). No allocation.
bool fill_passive_state(const tick::TickRecord& record, std::uint32_t max_age_cycles,
                        JointStateSample& out) noexcept;
/// The joint positions the tool tip is computed from: the link side where the tick has it
/// (link_source ≠ none), else the motor side. `q` must hold record.joint_count values.
void tool_joint_positions(const tick::TickRecord& record, std::span<double> q) noexcept;

/// A pose: position [m] and unit quaternion (x, y, z, w).
struct Pose {
  double x = 0, y = 0, z = 0;
  double qx = 0, qy = 0, qz = 0, qw = 1;
};

}  // namespace trocar::ros2
