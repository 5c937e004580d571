#pragma once
/// @file
/// CiA 402 (IEC 61800-7-201) drive state machine: statusword (0x6041) decoding, controlword
/// (0x6040) commands, the master-side sequencer that walks a drive to the requested state, and the
/// drive-side state machine (used by the drive emulator). All RT-safe.

#include <cstdint>

#include "trocar/hal/joint_bus.hpp"

namespace trocar::canopen {

/// CiA 402 object indices used by trocar.
namespace od {
inline constexpr std::uint16_t kDeviceType = 0x1000;
inline constexpr std::uint16_t kErrorRegister = 0x1001;
inline constexpr std::uint16_t kCommunicationCyclePeriod = 0x1006;
inline constexpr std::uint16_t kConsumerHeartbeatTime = 0x1016;
inline constexpr std::uint16_t kProducerHeartbeatTime = 0x1017;
/// Identity object (CiA 301): sub 1 vendor id, 2 product code, 3 revision, 4 serial number.
inline constexpr std::uint16_t kIdentity = 0x1018;
inline constexpr std::uint16_t kRpdoCommunication = 0x1400;  ///< + PDO number - 1.
inline constexpr std::uint16_t kRpdoMapping = 0x1600;
inline constexpr std::uint16_t kTpdoCommunication = 0x1800;
inline constexpr std::uint16_t kTpdoMapping = 0x1A00;
inline constexpr std::uint16_t kAbortConnectionOption = 0x6007;
inline constexpr std::uint16_t kErrorCode = 0x603F;
inline constexpr std::uint16_t kControlword = 0x6040;
inline constexpr std::uint16_t kStatusword = 0x6041;
inline constexpr std::uint16_t kQuickStopOption = 0x605A;
inline constexpr std::uint16_t kModesOfOperation = 0x6060;
inline constexpr std::uint16_t kModesOfOperationDisplay = 0x6061;
inline constexpr std::uint16_t kPositionActual = 0x6064;
inline constexpr std::uint16_t kVelocityActual = 0x606C;
inline constexpr std::uint16_t kTargetTorque = 0x6071;
inline constexpr std::uint16_t kMaxTorque = 0x6072;
inline constexpr std::uint16_t kRatedTorque = 0x6076;
inline constexpr std::uint16_t kTorqueActual = 0x6077;
inline constexpr std::uint16_t kTargetPosition = 0x607A;
/// ARRAY: sub 0 the highest sub-index (UNSIGNED8), sub 1.. the additional encoders' positions
/// (INTEGER32, TPDO-mappable), e.g. a load-side encoder behind the transmission.
inline constexpr std::uint16_t kAdditionalPositionActual = 0x60E4;
/// 0x1000 low word of a CiA 402 device.
inline constexpr std::uint32_t kDeviceProfile402 = 402;
}  // namespace od

/// Modes of operation (0x6060).
enum class OperationMode : std::int8_t {
  kCyclicSynchronousPosition = 8,
  kCyclicSynchronousTorque = 10,
};

/// Drive states (CiA 402 Figure "state machine"), plus kInvalid for statuswords matching none.
enum class State : std::uint8_t {
  kNotReadyToSwitchOn,
  kSwitchOnDisabled,
  kReadyToSwitchOn,
  kSwitchedOn,
  kOperationEnabled,
  kQuickStopActive,
  kFaultReactionActive,
  kFault,
  kInvalid,
};
[[nodiscard]] const char* to_string(State state) noexcept;

/// Statusword bits.
namespace sw {
inline constexpr std::uint16_t kReadyToSwitchOn = 1U << 0;
inline constexpr std::uint16_t kSwitchedOn = 1U << 1;
inline constexpr std::uint16_t kOperationEnabled = 1U << 2;
inline constexpr std::uint16_t kFault = 1U << 3;
inline constexpr std::uint16_t kVoltageEnabled = 1U << 4;
inline constexpr std::uint16_t kQuickStop = 1U << 5;  ///< 0: quick stop active.
inline constexpr std::uint16_t kSwitchOnDisabled = 1U << 6;
inline constexpr std::uint16_t kWarning = 1U << 7;
inline constexpr std::uint16_t kRemote = 1U << 9;
inline constexpr std::uint16_t kTargetReached = 1U << 10;
inline constexpr std::uint16_t kInternalLimit = 1U << 11;
/// CSP/CST: the drive follows the command value.
inline constexpr std::uint16_t kFollowsCommand = 1U << 12;
}  // namespace sw

/// Controlword commands (CiA 402 Table "device control commands"; bits 0..3 and 7).
namespace cw {
inline constexpr std::uint16_t kDisableVoltage = 0x0000;
inline constexpr std::uint16_t kQuickStop = 0x0002;
inline constexpr std::uint16_t kShutdown = 0x0006;
inline constexpr std::uint16_t kSwitchOn = 0x0007;  ///< also "disable operation".
inline constexpr std::uint16_t kEnableOperation = 0x000F;
inline constexpr std::uint16_t kFaultReset = 0x0080;  ///< acts on the rising edge of bit 7.
}  // namespace cw

/// The state encoded by a statusword (bits 0,1,2,3,5,6; voltage-enabled and the rest ignored).
[[nodiscard]] State decode_statusword(std::uint16_t statusword) noexcept;
/// The canonical statusword bits of a state (what a drive shows), without bit 4 / 9 / 12.
[[nodiscard]] std::uint16_t state_bits(State state) noexcept;
/// HAL view of a CiA 402 state.
[[nodiscard]] hal::DriveState to_drive_state(State state) noexcept;

/// The command a controlword carries, as the drive interprets it (bit 7 edge handled apart).
enum class Command : std::uint8_t {
  kDisableVoltage,
  kQuickStop,
  kShutdown,
  kSwitchOn,         ///< also "disable operation" from operation enabled.
  kEnableOperation,  ///< "switch on + enable operation".
};
[[nodiscard]] Command decode_controlword(std::uint16_t controlword) noexcept;

/// Master side: the controlword that moves a drive one step towards the HAL request, given the
/// last decoded state. Fault reset is produced as a rising edge of bit 7 (0x00 then 0x80,
/// repeated while the drive stays in Fault). One per drive; RT-safe.
class Sequencer {
 public:
  [[nodiscard]] std::uint16_t next(hal::DriveRequest request, State state) noexcept;
  [[nodiscard]] std::uint16_t last() const noexcept { return last_; }
  void reset() noexcept { last_ = cw::kDisableVoltage; }

 private:
  std::uint16_t last_ = cw::kDisableVoltage;
};

/// Drive side: the CiA 402 state machine of one axis, as a drive runs it. RT-safe.
class DriveStateMachine {
 public:
  /// Quick stop option code (0x605A): 0 disable drive function at once; 1..3 stop on a ramp, then
  /// switch on disabled; 5..7 stop on a ramp and stay in quick stop active.
  void set_quick_stop_option(std::int16_t option) noexcept { quick_stop_option_ = option; }
  [[nodiscard]] std::int16_t quick_stop_option() const noexcept { return quick_stop_option_; }

  /// Completes power-up: Not ready to switch on → Switch on disabled (transitions 0, 1).
  void power_up() noexcept;
  /// Applies a controlword (transitions 2..12, 15, 16). Returns true if the state changed.
  bool apply_controlword(std::uint16_t controlword) noexcept;
  /// A fault occurred (transition 13): → Fault reaction active, unless already faulted.
  void raise_fault(std::uint16_t error_code) noexcept;
  /// The fault reaction finished (transition 14): → Fault.
  void complete_fault_reaction() noexcept;
  /// Internal quick stop request (e.g. abort connection option 3): acts as the quick stop command.
  void quick_stop() noexcept;
  /// Internal "disable voltage" (abort connection option 2): → Switch on disabled.
  void disable_voltage() noexcept;
  /// The quick-stop ramp has stopped the axis: → Switch on disabled for options 0..4.
  void complete_quick_stop() noexcept;

  [[nodiscard]] State state() const noexcept { return state_; }
  /// Statusword with voltage enabled, remote and "follows command" bits as a drive sets them.
  [[nodiscard]] std::uint16_t statusword() const noexcept;
  /// 0x603F: the error code of the active fault (0 once reset).
  [[nodiscard]] std::uint16_t error_code() const noexcept { return error_code_; }
  /// True when the power stage drives the motor (operation enabled or quick stop active).
  [[nodiscard]] bool power_stage_on() const noexcept {
    return state_ == State::kOperationEnabled || state_ == State::kQuickStopActive;
  }

 private:
  State state_ = State::kNotReadyToSwitchOn;
  std::uint16_t last_controlword_ = 0;
  std::uint16_t error_code_ = 0;
  std::int16_t quick_stop_option_ = 2;
};

}  // namespace trocar::canopen
