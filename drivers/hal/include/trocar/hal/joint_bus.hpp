#pragma once
/// @file
/// The hardware abstraction layer: a bus of joints (motor drives) behind one interface, backed by
/// the in-process simulated plant (drivers/sim) or CANopen CiA 402 drives over SocketCAN
/// (drivers/canopen).
///
/// The API is split as ros2_control's hardware_interface: lifecycle calls may throw and log; the
/// RT calls read()/write() return a small status enum and never allocate, lock, log or block.

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace trocar::hal {

/// State of one drive, as the daemon needs it (CiA 402 states folded to what matters).
enum class DriveState : std::uint8_t {
  kUnknown = 0,  ///< no feedback yet (never heard from the drive).
  kDisabled,     ///< power stage off (CiA 402: switch on disabled / ready / switched on).
  kEnabled,      ///< torque follows commands (CiA 402: operation enabled).
  kQuickStop,    ///< quick stop active.
  kFault,        ///< fault or fault reaction active; needs a fault reset.
};

/// What the master asks of one drive this cycle.
enum class DriveRequest : std::uint8_t {
  kDisable = 0,  ///< power stage off (brake holds the joint).
  kEnable,       ///< run through the state machine to operation enabled and follow torque.
  kQuickStop,    ///< decelerate with the drive's own quick-stop ramp, then hold/disable.
  kFaultReset,   ///< rising edge of fault reset; the drive returns to disabled.
};

/// Feedback of one joint for this cycle.
struct JointFeedback {
  double position = 0.0;  ///< motor-side joint position [rad] (or [m] for a prismatic joint).
  double velocity = 0.0;  ///< [rad/s] or [m/s].
  double effort = 0.0;    ///< actual torque [N·m] (or force [N]).
  DriveState state = DriveState::kUnknown;
  std::uint32_t age_cycles = 0;  ///< cycles since this sample was produced (0: fresh this cycle).
  std::uint16_t fault_code = 0;  ///< drive error code (CiA 301 EMCY / 0x603F), 0 if none.
  /// The drive has a link-side (load) encoder behind the transmission and link_position is its
  /// reading of this cycle; false: link_position is meaningless (motor sensing only).
  bool has_link_position = false;
  double link_position = 0.0;  ///< link-side joint position [rad], when has_link_position.
};

/// Feedback of one passive joint (η = 0 in Table 1: no motor, a brake and a joint-side encoder)
/// for this cycle. The loop does not drive it; it needs its angle for the kinematics of the whole
/// chain (the tool tip), and so must see how old that angle is.
struct PassiveFeedback {
  double position = 0.0;  ///< joint-side encoder reading [rad] (or [m] for a prismatic joint).
  /// Cycles since this reading was produced (0: fresh this cycle; never produced: cycles since
  /// activate()). The position is the last one received, however old: judge it by this age.
  std::uint32_t age_cycles = 0;
};

/// Command to one joint for this cycle.
struct JointCommand {
  double torque = 0.0;  ///< target torque [N·m] (force [N] for a prismatic joint).
  DriveRequest request = DriveRequest::kDisable;
  /// Target position for drives in cyclic synchronous position mode (CSP): the trajectory's
  /// desired position. Ignored in torque mode (CST, the daemon's default).
  double position = 0.0;
};

/// Result of an RT call.
enum class HalStatus : std::uint8_t {
  kOk = 0,
  kStale,      ///< at least one joint's feedback is not fresh (see age_cycles).
  kNotActive,  ///< read/write before activate() or after deactivate().
  kBusError,   ///< transport problem (bus-off, send queue full, ...); counted by the backend.
  /// Span sizes differ from joint_count() (read_passive(): passive_joint_count()); nothing done.
  kSizeMismatch,
};

/// Something a backend did on its own that the operator must hear of, handed by the RT thread to
/// the service's journal (ControlLoop::poll_bus_event()): a CANopen node's re-configuration after
/// it rebooted, stopped or went silent, refused (the wrong kind, make or model of device answered)
/// or failed (an SDO abort or timeout), and its completion. A backend keeps a few in a fixed ring;
/// what it could not keep is counted in the next one's `dropped_before`, never lost silently.
struct BusEvent {
  enum class Kind : std::uint8_t {
    kNodeRefused,  ///< the node answered `value` at `object`: not the device configured.
    kNodeReconfigurationFailed,  ///< an SDO abort (`abort_code`) or a timeout (0) at `object`.
    kNodeReconfigured,           ///< configured and started again, after `failures` failed tries.
  };
  Kind kind = Kind::kNodeReconfigured;
  bool passive = false;  ///< `joint` indexes passive_joint_names(), else joint_names().
  int joint = -1;
  std::uint8_t node_id = 0;
  std::uint16_t object = 0;          ///< object index of the step that failed (CiA 301).
  std::uint8_t subindex = 0;         ///< its sub-index.
  std::uint32_t abort_code = 0;      ///< kNodeReconfigurationFailed: 0 = no answer in time.
  std::uint32_t value = 0;           ///< kNodeRefused: what the node answered (masked).
  std::uint32_t expected = 0;        ///< kNodeRefused: what the config asks for.
  std::uint64_t failures = 0;        ///< kNodeReconfigured: attempts that failed before it.
  std::uint32_t dropped_before = 0;  ///< events the backend could not keep before this one.
};

const char* to_string(DriveState state) noexcept;
const char* to_string(HalStatus status) noexcept;
/// One journal line for `event` (not RT: builds a string). `joint` is the name of the joint it
/// names.
std::string describe(const BusEvent& event, const std::string& joint);

/// A bus of joints. One instance serves one arm; called from one RT thread.
class JointBus {
 public:
  virtual ~JointBus() = default;
  JointBus() = default;
  JointBus(const JointBus&) = delete;
  JointBus& operator=(const JointBus&) = delete;

  // --- lifecycle (non-RT: may throw std::runtime_error with a clear message, may log) ---
  /// Opens the transport, checks the joints exist and are configured as expected.
  virtual void configure() = 0;
  /// Starts cyclic exchange; afterwards read()/write() may be called every period.
  virtual void activate() = 0;
  /// Stops cyclic exchange with drives disabled.
  virtual void deactivate() = 0;
  /// Releases the transport. Safe to call more than once.
  virtual void shutdown() = 0;

  /// Names of the joints, in the order of every span below.
  [[nodiscard]] virtual const std::vector<std::string>& joint_names() const noexcept = 0;
  [[nodiscard]] int joint_count() const noexcept { return static_cast<int>(joint_names().size()); }

  /// Names of the passive joints the bus measures (encoders only: no command, not in the spans of
  /// read()/write()), in the order of read_passive()'s span. Default: none.
  [[nodiscard]] virtual const std::vector<std::string>& passive_joint_names() const noexcept;
  [[nodiscard]] int passive_joint_count() const noexcept {
    return static_cast<int>(passive_joint_names().size());
  }

  // --- RT (never allocate, lock, log, throw or block) ---
  /// Says which cycle the read() and write() that follow belong to: its time on the loop's
  /// period grid [ns, CLOCK_MONOTONIC] (the deadline it was scheduled for, not when it woke),
  /// a whole number of periods after the previous cycle's; more than one period means the loop
  /// missed the periods between (an overrun). The loop calls it first in every tick. Drives on a
  /// real bus keep their own time (they act on SYNC) and need nothing of it; the simulated bus
  /// steps its plant over the missed periods here, under the torque the drives held. Default:
  /// nothing. RT-safe.
  virtual void begin_cycle(std::int64_t cycle_ns) noexcept;
  /// Reads this cycle's feedback of every joint. RT-safe.
  virtual HalStatus read(std::span<JointFeedback> feedback) noexcept = 0;
  /// Sends this cycle's command to every joint. RT-safe.
  virtual HalStatus write(std::span<const JointCommand> command) noexcept = 0;
  /// Reads this cycle's passive-joint feedback, after read() of the same cycle (a backend may
  /// count its cycles in read()). kOk: every reading fresh; kStale: at least one is not (see
  /// age_cycles); kSizeMismatch: feedback.size() ≠ passive_joint_count(), nothing written;
  /// kNotActive as read(). Default (no passive joints): kOk for an empty span. RT-safe.
  virtual HalStatus read_passive(std::span<PassiveFeedback> feedback) noexcept;
  /// The oldest event not yet taken, into `out` (false: none). The loop takes every one after
  /// read(). Default: a backend that has none. RT-safe.
  virtual bool poll_event(BusEvent& out) noexcept;
};

}  // namespace trocar::hal
