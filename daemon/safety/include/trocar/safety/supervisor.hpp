#pragma once
/// @file
/// The safety supervisor of the control daemon: a state machine over all joints, the operator's
/// commands, every fault source, the bumpless mode switch and the torque limits applied last.
///
/// States: disabled (torque off) → enabled (holding) ⇄ tracking (a trajectory is active);
/// fault (latched, torque off; `reset` → disabled, then `enable`); estop (drives' quick stop for
/// quick_stop_cycles, then torque off; latched, `reset` once the quick stop is over). A new
/// Supervisor always starts disabled.
///
/// Per tick, on the control thread: read HAL → begin_cycle() (feedback faults, queued actions) →
/// sample the trajectory → controller → end_cycle() (following error, command faults, blend,
/// torque limits, drive requests) → write HAL. command() is called on the control thread too
/// (the runtime carries operator commands over a ring, see CommandRecord). All of them are RT-safe:
/// no allocation, lock, log, exception or clock; time is counted in cycles.
///
/// Mode switch without a torque step (bumpless transfer): with torque on, set_mode takes effect at
/// once (the runtime switches the controller on the kActionModeChanged action), and the supervisor
/// adds Δ = τ_last(old law) − τ_first(new law), captured at the first end_cycle() after the switch,
/// to the new law's torque, fading it out with a smoothstep over mode_blend_cycles. The output is
/// continuous at the switch and its rate is bounded by 1.5·|Δ|/mode_blend_cycles per cycle. With
/// torque off the switch is immediate.

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "trocar/hal/joint_bus.hpp"
#include "trocar/rt/spsc_ring.hpp"
#include "trocar/safety/config.hpp"

namespace trocar::safety {

enum class State : std::uint8_t { kDisabled = 0, kEnabled, kTracking, kFault, kEstop };

enum class Command : std::uint8_t {
  kEnable = 0,
  kDisable,
  kEstop,
  kReset,
  kHold,
  kCancel,
  kSetMode,
};

/// Why a command was refused.
enum class Refusal : std::uint8_t {
  kNone = 0,
  kAlreadyEnabled,        ///< enable while enabled/tracking.
  kAlreadyDisabled,       ///< disable while disabled.
  kNotEnabled,            ///< hold/cancel with torque off.
  kFaultLatched,          ///< the fault must be reset first.
  kEstopLatched,          ///< the e-stop must be reset first.
  kNothingToReset,        ///< reset without a fault, e-stop, faulted or not-ready drive.
  kQuickStopInProgress,   ///< reset during the e-stop's quick stop.
  kNoFeedback,            ///< enable before any feedback was read.
  kDriveFault,            ///< enable while a drive reports a fault (reset it first).
  kFeedbackStale,         ///< enable with stale feedback.
  kFeedbackInvalid,       ///< enable with non-finite feedback.
  kOutsideHardLimits,     ///< enable with a joint outside its hard limits.
  kAlreadyInMode,         ///< set_mode to the current mode.
  kModeSwitchInProgress,  ///< set_mode while a blend runs.
  kInvalidMode,           ///< set_mode with a value that is not a ControlMode.
  kInvalidCommand,        ///< not a Command.
};

/// Every fault source.
enum class FaultCode : std::uint8_t {
  kNone = 0,
  kHardLimit,          ///< position outside the hard limits.
  kFollowingError,     ///< |desired − measured| beyond the window for longer than the timeout.
  kStaleFeedback,      ///< sample age (or failed reads in a row) above max_feedback_age_cycles.
  kDriveFault,         ///< the HAL reports a drive in fault (value = drive error code).
  kDriveDisabled,      ///< a drive left operation enabled while torque was on.
  kEnableTimeout,      ///< drives not enabled within enable_timeout_cycles.
  kNonFiniteFeedback,  ///< NaN/inf position or velocity.
  kNonFiniteCommand,   ///< NaN/inf torque from the controller.
  kNnGuard,            ///< a network tripped and nn_guard_is_fault is set.
  kOverruns,           ///< max_consecutive_overruns overruns in a row.
  kSizeMismatch,       ///< spans of the wrong size (an integration error).
  /// θm − θl differs from τ/K by more than link_consistency_tolerance for longer than
  /// link_consistency_cycles (value = measured deflection, expected = τ/K).
  kLinkConsistency,
};

/// Warnings (not latched, reported as events and counted).
enum class WarningCode : std::uint8_t {
  kNone = 0,
  kNnFallback,  ///< a joint's network tripped; that joint runs PD.
  kOverrun,     ///< one cycle overran.
  /// A joint's max |ω3| reached its output_weight_bound (value, limit): Theorem 1's premise is
  /// held by the projection. Latched per joint until the next enable.
  kOutputWeightBound,
};

/// Actions the runtime must take after begin_cycle()/end_cycle() (bitmask).
enum Action : std::uint32_t {
  kActionNone = 0,
  kActionResetReference = 1u << 0,    ///< set the desired state to the measured one (on enable).
  kActionHoldTrajectory = 1u << 1,    ///< abort the trajectory with "held" and hold.
  kActionCancelTrajectory = 1u << 2,  ///< cancel the trajectory and hold.
  kActionStopTrajectory = 1u << 3,    ///< abort the trajectory with "stopped" (torque going off).
  kActionModeChanged = 1u << 4,       ///< switch the controller to mode().
};

/// The latched fault: what, where, how much.
struct FaultInfo {
  FaultCode code = FaultCode::kNone;
  int joint = -1;           ///< joint index or -1.
  double value = 0.0;       ///< offending value (position, error, age, code, …).
  double limit = 0.0;       ///< the bound it broke.
  std::uint64_t cycle = 0;  ///< cycle of the trip.
  double expected = 0.0;    ///< what `value` was compared with (link consistency: τ/K).
};

/// What command() says.
struct CommandResult {
  bool accepted = false;
  Refusal refusal = Refusal::kNone;
};

/// A command as the runtime carries it non-RT → RT (plain data for an rt::SpscRing).
struct CommandRecord {
  std::uint64_t sequence = 0;
  Command command = Command::kEnable;
  control::ControlMode mode = control::ControlMode::kPd;  ///< for kSetMode.
};

/// The answer RT → non-RT (plain data for an rt::SpscRing).
struct CommandReply {
  std::uint64_t sequence = 0;
  CommandResult result;
  State state = State::kDisabled;  ///< state after the command.
};

/// Something for the non-RT side to log (plain data).
struct SupervisorEvent {
  enum class Kind : std::uint8_t { kStateChange, kFault, kWarning, kRefusal };
  Kind kind = Kind::kStateChange;
  std::uint64_t cycle = 0;
  State from = State::kDisabled;
  State to = State::kDisabled;
  FaultInfo fault;                           ///< kFault.
  WarningCode warning = WarningCode::kNone;  ///< kWarning.
  int joint = -1;                            ///< kWarning.
  double value = 0.0;                        ///< kWarning: the value that warned (|ω3|).
  double limit = 0.0;                        ///< kWarning: its bound.
  Command command = Command::kEnable;        ///< kRefusal.
  Refusal refusal = Refusal::kNone;          ///< kRefusal.
};

/// Input of begin_cycle(): this cycle's HAL read.
struct CycleInput {
  std::span<const hal::JointFeedback> feedback;
  hal::HalStatus hal_status = hal::HalStatus::kOk;
  bool overrun = false;  ///< the previous cycle overran its period.
};

/// Input of end_cycle(): what the trajectory and the controller produced.
struct ControlInput {
  std::span<const double> desired_position;   ///< one per joint.
  std::span<const double> torque;             ///< one per joint, before limits.
  std::span<const std::uint8_t> nn_fallback;  ///< one per joint (1: tripped), or empty.
  bool trajectory_active = false;
  /// Max |ω3| of each joint's network, or empty (no check).
  std::span<const double> output_weight = {};
  /// The link torque each joint's transmission carries (the controller's prediction), for the
  /// link-consistency check; or empty (no check). A non-finite entry: no prediction, that joint
  /// is not checked.
  std::span<const double> link_torque = {};
};

/// Result of begin_cycle() / end_cycle().
struct CycleResult {
  State state = State::kDisabled;
  std::uint32_t actions = kActionNone;
  bool fault_tripped = false;  ///< a fault latched in this call (see fault()).
  int saturated_joints = 0;    ///< end_cycle: joints whose torque was clamped this cycle.
};

/// The supervisor. Preallocates everything at construction.
class Supervisor {
 public:
  /// @throws base::ConfigError if the config is invalid.
  explicit Supervisor(const SupervisorConfig& config);
  Supervisor(const Supervisor&) = delete;
  Supervisor& operator=(const Supervisor&) = delete;

  /// Applies an operator command; refused with a reason when invalid in this state. Actions it
  /// causes are reported by the next begin_cycle(). RT-safe.
  CommandResult command(Command command,
                        control::ControlMode mode = control::ControlMode::kPd) noexcept;

  /// Checks this cycle's feedback (drive faults, staleness, non-finite values, hard limits, enable
  /// timeout, overruns) and reports pending actions. RT-safe.
  CycleResult begin_cycle(const CycleInput& input) noexcept;

  /// Checks following error, command finiteness and NN guards, blends a mode switch, applies the
  /// torque limits (last) and writes one HAL command per joint. RT-safe.
  CycleResult end_cycle(const ControlInput& input, std::span<hal::JointCommand> out) noexcept;

  [[nodiscard]] State state() const noexcept { return state_; }
  [[nodiscard]] control::ControlMode mode() const noexcept { return mode_; }
  [[nodiscard]] bool blending() const noexcept { return blend_remaining_ > 0 || blend_armed_; }
  [[nodiscard]] const FaultInfo& fault() const noexcept { return fault_; }
  [[nodiscard]] std::uint64_t cycle() const noexcept { return cycle_; }
  /// Cycles in which joint j's torque was clamped, since construction.
  [[nodiscard]] std::uint64_t saturation_count(std::size_t j) const noexcept {
    return saturations_[j];
  }
  [[nodiscard]] std::uint64_t saturation_total() const noexcept { return saturation_total_; }
  [[nodiscard]] std::uint64_t warning_count() const noexcept { return warnings_; }
  [[nodiscard]] std::uint64_t overrun_count() const noexcept { return overruns_total_; }
  /// Bit j: joint j's |ω3| reached its bound since the last enable (latched warning).
  [[nodiscard]] std::uint32_t output_weight_bound_mask() const noexcept { return w3_bound_mask_; }
  [[nodiscard]] const SupervisorConfig& config() const noexcept { return config_; }

  /// Next event for the log (non-RT side, one thread). @return false if none.
  bool poll_event(SupervisorEvent& out) noexcept { return events_.try_pop(out); }
  /// Events dropped because the ring was full.
  [[nodiscard]] std::uint64_t events_dropped() const noexcept { return events_.dropped(); }

  /// Text of a fault, e.g. "hard_limit: joint 'j3': position 2.1 outside the hard limits
  /// [-2, 2]". Non-RT.
  [[nodiscard]] std::string describe(const FaultInfo& fault) const;
  /// Text of an event. Non-RT.
  [[nodiscard]] std::string describe(const SupervisorEvent& event) const;

 private:
  void enter(State next) noexcept;
  void trip(FaultCode code, int joint, double value, double limit) noexcept;
  void warn(WarningCode code, int joint, double value = 0.0, double limit = 0.0) noexcept;
  void check_link_consistency(std::span<const double> link_torque) noexcept;
  CommandResult refuse(Command command, Refusal refusal) noexcept;
  [[nodiscard]] bool torque_on() const noexcept {
    return state_ == State::kEnabled || state_ == State::kTracking;
  }
  [[nodiscard]] Refusal enable_readiness() const noexcept;

  SupervisorConfig config_;
  std::size_t n_;
  State state_ = State::kDisabled;
  control::ControlMode mode_;
  FaultInfo fault_;
  std::uint64_t cycle_ = 0;
  std::uint32_t pending_actions_ = kActionNone;
  bool tripped_now_ = false;

  // Last feedback (copied in begin_cycle for end_cycle and enable checks).
  bool have_feedback_ = false;
  std::vector<double> measured_;
  std::vector<hal::JointFeedback> feedback_;

  std::uint32_t enable_cycles_ = 0;
  bool drives_enabled_ = false;
  std::uint32_t estop_cycles_ = 0;
  std::uint32_t reset_cycles_left_ = 0;
  std::uint32_t hal_failures_ = 0;
  std::uint32_t overruns_in_row_ = 0;
  std::uint64_t overruns_total_ = 0;
  std::vector<std::uint32_t> following_cycles_;
  std::vector<std::uint8_t> nn_tripped_;
  std::vector<std::uint32_t> link_cycles_;  // cycles in a row beyond the link tolerance
  std::uint32_t w3_bound_mask_ = 0;

  // Bumpless transfer.
  bool blend_armed_ = false;  // capture Δ at the next end_cycle
  std::uint32_t blend_remaining_ = 0;
  std::vector<double> blend_offset_;
  std::vector<double> last_torque_;  // output before limits of the previous cycle

  std::vector<std::uint64_t> saturations_;
  std::uint64_t saturation_total_ = 0;
  std::uint64_t warnings_ = 0;

  rt::SpscRing<SupervisorEvent> events_;
};

const char* to_string(State state) noexcept;
const char* to_string(Command command) noexcept;
const char* to_string(Refusal refusal) noexcept;
const char* to_string(FaultCode code) noexcept;
const char* to_string(WarningCode code) noexcept;

}  // namespace trocar::safety
