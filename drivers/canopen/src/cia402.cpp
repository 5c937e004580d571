#include "trocar/canopen/cia402.hpp"

namespace trocar::canopen {

const char* to_string(State state) noexcept {
  switch (state) {
    case State::kNotReadyToSwitchOn:
      return "not ready to switch on";
    case State::kSwitchOnDisabled:
      return "switch on disabled";
    case State::kReadyToSwitchOn:
      return "ready to switch on";
    case State::kSwitchedOn:
      return "switched on";
    case State::kOperationEnabled:
      return "operation enabled";
    case State::kQuickStopActive:
      return "quick stop active";
    case State::kFaultReactionActive:
      return "fault reaction active";
    case State::kFault:
      return "fault";
    case State::kInvalid:
      return "invalid statusword";
  }
  return "invalid";
}

State decode_statusword(std::uint16_t s) noexcept {
  // CiA 402 Table "state coding": x = don't care; bit 4 (voltage enabled) ignored throughout.
  if ((s & 0x4F) == 0x00) return State::kNotReadyToSwitchOn;   // x0xx 0000
  if ((s & 0x4F) == 0x40) return State::kSwitchOnDisabled;     // x1xx 0000
  if ((s & 0x6F) == 0x21) return State::kReadyToSwitchOn;      // x01x 0001
  if ((s & 0x6F) == 0x23) return State::kSwitchedOn;           // x01x 0011
  if ((s & 0x6F) == 0x27) return State::kOperationEnabled;     // x01x 0111
  if ((s & 0x6F) == 0x07) return State::kQuickStopActive;      // x00x 0111
  if ((s & 0x4F) == 0x0F) return State::kFaultReactionActive;  // x0xx 1111
  if ((s & 0x4F) == 0x08) return State::kFault;                // x0xx 1000
  return State::kInvalid;
}

std::uint16_t state_bits(State state) noexcept {
  switch (state) {
    case State::kNotReadyToSwitchOn:
      return 0x0000;
    case State::kSwitchOnDisabled:
      return 0x0040;
    case State::kReadyToSwitchOn:
      return 0x0021;
    case State::kSwitchedOn:
      return 0x0023;
    case State::kOperationEnabled:
      return 0x0027;
    case State::kQuickStopActive:
      return 0x0007;
    case State::kFaultReactionActive:
      return 0x000F;
    case State::kFault:
      return 0x0008;
    case State::kInvalid:
      break;
  }
  return 0x0048;  // fault + switch on disabled: matches no state.
}

hal::DriveState to_drive_state(State state) noexcept {
  switch (state) {
    case State::kNotReadyToSwitchOn:
    case State::kSwitchOnDisabled:
    case State::kReadyToSwitchOn:
    case State::kSwitchedOn:
      return hal::DriveState::kDisabled;
    case State::kOperationEnabled:
      return hal::DriveState::kEnabled;
    case State::kQuickStopActive:
      return hal::DriveState::kQuickStop;
    case State::kFaultReactionActive:
    case State::kFault:
      return hal::DriveState::kFault;
    case State::kInvalid:
      break;
  }
  return hal::DriveState::kUnknown;
}

Command decode_controlword(std::uint16_t c) noexcept {
  // CiA 402 Table "command coding", checked in priority order.
  if ((c & 0x02) == 0) return Command::kDisableVoltage;  // xxxx xx0x
  if ((c & 0x06) == 0x02) return Command::kQuickStop;    // xxxx x01x
  if ((c & 0x07) == 0x06) return Command::kShutdown;     // xxxx x110
  if ((c & 0x0F) == 0x07) return Command::kSwitchOn;     // xxxx 0111
  return Command::kEnableOperation;                      // xxxx 1111
}

std::uint16_t Sequencer::next(hal::DriveRequest request, State state) noexcept {
  std::uint16_t out = cw::kDisableVoltage;
  switch (request) {
    case hal::DriveRequest::kDisable:
      out = cw::kDisableVoltage;
      break;
    case hal::DriveRequest::kQuickStop:
      out = cw::kQuickStop;
      break;
    case hal::DriveRequest::kFaultReset:
      // Bit 7 must rise: after a cycle with it set, drop it for one cycle, then raise it again.
      if (state == State::kFault || state == State::kFaultReactionActive) {
        out = (last_ & cw::kFaultReset) != 0 ? cw::kDisableVoltage : cw::kFaultReset;
      }
      break;
    case hal::DriveRequest::kEnable:
      switch (state) {
        case State::kSwitchOnDisabled:
          out = cw::kShutdown;
          break;
        case State::kReadyToSwitchOn:
          out = cw::kSwitchOn;
          break;
        case State::kSwitchedOn:
        case State::kOperationEnabled:
          out = cw::kEnableOperation;
          break;
        // Quick stop is left through switch on disabled; a fault needs an explicit reset.
        default:
          out = cw::kDisableVoltage;
          break;
      }
      break;
  }
  last_ = out;
  return out;
}

void DriveStateMachine::power_up() noexcept {
  if (state_ == State::kNotReadyToSwitchOn) state_ = State::kSwitchOnDisabled;
}

bool DriveStateMachine::apply_controlword(std::uint16_t c) noexcept {
  const State before = state_;
  const bool reset_edge = (c & cw::kFaultReset) != 0 && (last_controlword_ & cw::kFaultReset) == 0;
  last_controlword_ = c;
  if (state_ == State::kFault) {
    if (reset_edge) {  // transition 15
      state_ = State::kSwitchOnDisabled;
      error_code_ = 0;
    }
    return state_ != before;
  }
  if (state_ == State::kNotReadyToSwitchOn || state_ == State::kFaultReactionActive) return false;
  if ((c & cw::kFaultReset) != 0) return false;  // bit 7 set outside Fault: no device command.
  const Command command = decode_controlword(c);
  switch (state_) {
    case State::kSwitchOnDisabled:
      if (command == Command::kShutdown) state_ = State::kReadyToSwitchOn;  // 2
      break;
    case State::kReadyToSwitchOn:
      if (command == Command::kSwitchOn || command == Command::kEnableOperation) {
        state_ = State::kSwitchedOn;  // 3 (enable operation then needs one more step: 4)
      } else if (command == Command::kDisableVoltage || command == Command::kQuickStop) {
        state_ = State::kSwitchOnDisabled;  // 7
      }
      break;
    case State::kSwitchedOn:
      if (command == Command::kEnableOperation) {
        state_ = State::kOperationEnabled;  // 4
      } else if (command == Command::kShutdown) {
        state_ = State::kReadyToSwitchOn;  // 6
      } else if (command == Command::kDisableVoltage || command == Command::kQuickStop) {
        state_ = State::kSwitchOnDisabled;  // 10
      }
      break;
    case State::kOperationEnabled:
      if (command == Command::kSwitchOn) {
        state_ = State::kSwitchedOn;  // 5
      } else if (command == Command::kShutdown) {
        state_ = State::kReadyToSwitchOn;  // 8
      } else if (command == Command::kDisableVoltage) {
        state_ = State::kSwitchOnDisabled;  // 9
      } else if (command == Command::kQuickStop) {
        state_ =
            quick_stop_option_ == 0 ? State::kSwitchOnDisabled : State::kQuickStopActive;  // 11
      }
      break;
    case State::kQuickStopActive:
      if (command == Command::kDisableVoltage) {
        state_ = State::kSwitchOnDisabled;  // 12
      } else if (command == Command::kEnableOperation && quick_stop_option_ >= 5) {
        state_ = State::kOperationEnabled;  // 16
      }
      break;
    default:
      break;
  }
  return state_ != before;
}

void DriveStateMachine::raise_fault(std::uint16_t error_code) noexcept {
  if (state_ == State::kFault || state_ == State::kFaultReactionActive) return;
  error_code_ = error_code;
  state_ = State::kFaultReactionActive;  // 13
}

void DriveStateMachine::complete_fault_reaction() noexcept {
  if (state_ == State::kFaultReactionActive) state_ = State::kFault;  // 14
}

void DriveStateMachine::quick_stop() noexcept {
  switch (state_) {
    case State::kOperationEnabled:
      state_ = quick_stop_option_ == 0 ? State::kSwitchOnDisabled : State::kQuickStopActive;
      break;
    case State::kReadyToSwitchOn:
    case State::kSwitchedOn:
      state_ = State::kSwitchOnDisabled;
      break;
    default:
      break;
  }
}

void DriveStateMachine::disable_voltage() noexcept {
  switch (state_) {
    case State::kReadyToSwitchOn:
    case State::kSwitchedOn:
    case State::kOperationEnabled:
    case State::kQuickStopActive:
      state_ = State::kSwitchOnDisabled;
      break;
    default:
      break;
  }
}

void DriveStateMachine::complete_quick_stop() noexcept {
  if (state_ == State::kQuickStopActive && quick_stop_option_ < 5) {
    state_ = State::kSwitchOnDisabled;  // 12 (automatic after the ramp)
  }
}

std::uint16_t DriveStateMachine::statusword() const noexcept {
  std::uint16_t s = static_cast<std::uint16_t>(state_bits(state_) | sw::kRemote);
  switch (state_) {
    case State::kReadyToSwitchOn:
    case State::kSwitchedOn:
    case State::kQuickStopActive:
    case State::kFaultReactionActive:
      s |= sw::kVoltageEnabled;
      break;
    case State::kOperationEnabled:
      s |= sw::kVoltageEnabled | sw::kFollowsCommand;
      break;
    default:
      break;
  }
  return s;
}

}  // namespace trocar::canopen
