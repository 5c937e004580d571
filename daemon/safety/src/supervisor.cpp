#include "trocar/safety/supervisor.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace trocar::safety {
namespace {

// Smoothstep 3s² − 2s³: C¹ fade with zero slope at both ends, peak slope 1.5.
double smoothstep(double s) noexcept {
  const double x = std::clamp(s, 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}

}  // namespace

Supervisor::Supervisor(const SupervisorConfig& config)
    : config_((validate(config), config)),
      n_(config.joints.size()),
      mode_(config.initial_mode),
      measured_(n_, 0.0),
      feedback_(n_),
      following_cycles_(n_, 0),
      nn_tripped_(n_, 0),
      link_cycles_(n_, 0),
      blend_offset_(n_, 0.0),
      last_torque_(n_, 0.0),
      saturations_(n_, 0),
      events_(config.event_capacity) {}

// ---------------------------------------------------------------- internals

void Supervisor::enter(State next) noexcept {
  if (next == state_) return;
  SupervisorEvent e;
  e.kind = SupervisorEvent::Kind::kStateChange;
  e.cycle = cycle_;
  e.from = state_;
  e.to = next;
  events_.try_push(e);
  state_ = next;
  if (!torque_on()) {
    blend_armed_ = false;
    blend_remaining_ = 0;
  }
}

void Supervisor::trip(FaultCode code, int joint, double value, double limit) noexcept {
  if (!torque_on()) return;  // faults latch from torque-on states only; first one wins
  fault_ = FaultInfo{code, joint, value, limit, cycle_};
  SupervisorEvent e;
  e.kind = SupervisorEvent::Kind::kFault;
  e.cycle = cycle_;
  e.from = state_;
  e.to = State::kFault;
  e.fault = fault_;
  events_.try_push(e);
  enter(State::kFault);
  pending_actions_ |= kActionStopTrajectory;
  tripped_now_ = true;
}

void Supervisor::warn(WarningCode code, int joint, double value, double limit) noexcept {
  ++warnings_;
  SupervisorEvent e;
  e.kind = SupervisorEvent::Kind::kWarning;
  e.cycle = cycle_;
  e.from = e.to = state_;
  e.warning = code;
  e.joint = joint;
  e.value = value;
  e.limit = limit;
  events_.try_push(e);
}

void Supervisor::check_link_consistency(std::span<const double> link_torque) noexcept {
  // A joint with a link-side encoder: θm − θl is the transmission's deflection, which the link
  // torque explains (τ/K; 0 on a rigid joint). What it does not explain, held for longer than the
  // window, is an encoder that lies (an offset, slipped counts) or a transmission that broke, and
  // the motor-side loop cannot see either. The window lets the transmission's own transients and
  // a momentarily wrong torque prediction pass.
  const double tolerance = config_.link_consistency_tolerance;
  for (std::size_t j = 0; j < n_ && torque_on(); ++j) {
    const hal::JointFeedback& fb = feedback_[j];
    if (!fb.has_link_position || !std::isfinite(link_torque[j])) {
      link_cycles_[j] = 0;
      continue;
    }
    const double k = config_.joints[j].stiffness;
    const double expected = k > 0.0 ? link_torque[j] / k : 0.0;
    const double deflection = fb.position - fb.link_position;
    if (!(std::abs(deflection - expected) <= tolerance)) {
      if (++link_cycles_[j] > config_.link_consistency_cycles) {
        trip(FaultCode::kLinkConsistency, static_cast<int>(j), deflection, tolerance);
        fault_.expected = expected;
      }
    } else {
      link_cycles_[j] = 0;
    }
  }
}

CommandResult Supervisor::refuse(Command command, Refusal refusal) noexcept {
  SupervisorEvent e;
  e.kind = SupervisorEvent::Kind::kRefusal;
  e.cycle = cycle_;
  e.from = e.to = state_;
  e.command = command;
  e.refusal = refusal;
  events_.try_push(e);
  return CommandResult{false, refusal};
}

Refusal Supervisor::enable_readiness() const noexcept {
  if (!have_feedback_) return Refusal::kNoFeedback;
  for (std::size_t j = 0; j < n_; ++j) {
    const hal::JointFeedback& fb = feedback_[j];
    if (fb.state == hal::DriveState::kFault) return Refusal::kDriveFault;
    if (!std::isfinite(fb.position) || !std::isfinite(fb.velocity)) {
      return Refusal::kFeedbackInvalid;
    }
    if (fb.age_cycles > config_.max_feedback_age_cycles) return Refusal::kFeedbackStale;
    const JointSafetyConfig& jc = config_.joints[j];
    if (fb.position < jc.min_position || fb.position > jc.max_position) {
      return Refusal::kOutsideHardLimits;
    }
  }
  if (hal_failures_ > config_.max_feedback_age_cycles) return Refusal::kFeedbackStale;
  return Refusal::kNone;
}

// ---------------------------------------------------------------- commands

CommandResult Supervisor::command(Command command, control::ControlMode mode) noexcept {
  const auto latched = [&]() -> Refusal {
    if (state_ == State::kFault) return Refusal::kFaultLatched;
    if (state_ == State::kEstop) return Refusal::kEstopLatched;
    return Refusal::kNone;
  };
  switch (command) {
    case Command::kEstop:
      // Never refused; repeating it does not restart the quick stop.
      if (state_ != State::kEstop) {
        enter(State::kEstop);
        estop_cycles_ = 0;
        pending_actions_ |= kActionStopTrajectory;
      }
      return CommandResult{true, Refusal::kNone};

    case Command::kEnable: {
      if (torque_on()) return refuse(command, Refusal::kAlreadyEnabled);
      if (const Refusal r = latched(); r != Refusal::kNone) return refuse(command, r);
      if (const Refusal r = enable_readiness(); r != Refusal::kNone) return refuse(command, r);
      enter(State::kEnabled);
      enable_cycles_ = 0;
      drives_enabled_ = false;
      reset_cycles_left_ = 0;
      std::fill(following_cycles_.begin(), following_cycles_.end(), 0u);
      std::fill(link_cycles_.begin(), link_cycles_.end(), 0u);
      w3_bound_mask_ = 0;
      std::fill(last_torque_.begin(), last_torque_.end(), 0.0);
      pending_actions_ |= kActionResetReference;
      return CommandResult{true, Refusal::kNone};
    }

    case Command::kDisable:
      if (torque_on()) {
        enter(State::kDisabled);
        pending_actions_ |= kActionStopTrajectory;
        return CommandResult{true, Refusal::kNone};
      }
      if (const Refusal r = latched(); r != Refusal::kNone) return refuse(command, r);
      return refuse(command, Refusal::kAlreadyDisabled);

    case Command::kReset:
      if (state_ == State::kFault) {
        fault_ = FaultInfo{};
        enter(State::kDisabled);
        reset_cycles_left_ = config_.fault_reset_cycles;
        return CommandResult{true, Refusal::kNone};
      }
      if (state_ == State::kEstop) {
        if (estop_cycles_ < config_.quick_stop_cycles) {
          return refuse(command, Refusal::kQuickStopInProgress);
        }
        // The reset acknowledges everything latched, also a fault from before the e-stop
        //: a disabled arm never reports a stale fault.
        fault_ = FaultInfo{};
        enter(State::kDisabled);
        reset_cycles_left_ = config_.fault_reset_cycles;
        return CommandResult{true, Refusal::kNone};
      }
      // Disabled, but a drive reports a fault or is not ready (e.g. its fault came back after an
      // earlier reset, or its node was not back yet then): a reset must reach it, or only a
      // restart of the daemon would clear it.
      if (state_ == State::kDisabled && have_feedback_) {
        for (std::size_t j = 0; j < n_; ++j) {
          const hal::JointFeedback& fb = feedback_[j];
          if (fb.state == hal::DriveState::kFault || fb.state == hal::DriveState::kUnknown ||
              fb.age_cycles > config_.max_feedback_age_cycles) {
            reset_cycles_left_ = config_.fault_reset_cycles;
            return CommandResult{true, Refusal::kNone};
          }
        }
      }
      return refuse(command, Refusal::kNothingToReset);

    case Command::kHold:
    case Command::kCancel:
      if (torque_on()) {
        pending_actions_ |=
            command == Command::kHold ? kActionHoldTrajectory : kActionCancelTrajectory;
        return CommandResult{true, Refusal::kNone};
      }
      if (const Refusal r = latched(); r != Refusal::kNone) return refuse(command, r);
      return refuse(command, Refusal::kNotEnabled);

    case Command::kSetMode:
      if (static_cast<unsigned>(mode) >
          static_cast<unsigned>(control::ControlMode::kComputedTorque)) {
        return refuse(command, Refusal::kInvalidMode);
      }
      if (blending()) return refuse(command, Refusal::kModeSwitchInProgress);
      if (mode == mode_) return refuse(command, Refusal::kAlreadyInMode);
      mode_ = mode;
      pending_actions_ |= kActionModeChanged;
      blend_armed_ = torque_on();
      return CommandResult{true, Refusal::kNone};
  }
  return refuse(command, Refusal::kInvalidCommand);
}

// ---------------------------------------------------------------- cycle

CycleResult Supervisor::begin_cycle(const CycleInput& input) noexcept {
  ++cycle_;
  tripped_now_ = false;
  CycleResult result;

  if (input.overrun) {
    ++overruns_in_row_;
    ++overruns_total_;
    warn(WarningCode::kOverrun, -1);
  } else {
    overruns_in_row_ = 0;
  }
  const bool read_ok =
      input.hal_status == hal::HalStatus::kOk || input.hal_status == hal::HalStatus::kStale;
  hal_failures_ = read_ok ? 0 : hal_failures_ + 1;

  if (input.feedback.size() != n_) {
    trip(FaultCode::kSizeMismatch, -1, static_cast<double>(input.feedback.size()),
         static_cast<double>(n_));
  } else if (read_ok) {
    have_feedback_ = true;
    for (std::size_t j = 0; j < n_; ++j) {
      feedback_[j] = input.feedback[j];
      measured_[j] = input.feedback[j].position;
    }
  }

  if (torque_on()) {
    const auto max_age = config_.max_feedback_age_cycles;
    bool all_enabled = true;
    for (std::size_t j = 0; j < n_ && torque_on(); ++j) {
      const hal::JointFeedback& fb = feedback_[j];
      const JointSafetyConfig& jc = config_.joints[j];
      const int joint = static_cast<int>(j);
      if (fb.state == hal::DriveState::kFault) {
        trip(FaultCode::kDriveFault, joint, fb.fault_code, 0.0);
      } else if (!std::isfinite(fb.position) || !std::isfinite(fb.velocity)) {
        trip(FaultCode::kNonFiniteFeedback, joint, fb.position, 0.0);
      } else if (fb.age_cycles > max_age) {
        trip(FaultCode::kStaleFeedback, joint, fb.age_cycles, max_age);
      } else if (fb.position < jc.min_position) {
        trip(FaultCode::kHardLimit, joint, fb.position, jc.min_position);
      } else if (fb.position > jc.max_position) {
        trip(FaultCode::kHardLimit, joint, fb.position, jc.max_position);
      } else if (drives_enabled_ && fb.state != hal::DriveState::kEnabled) {
        trip(FaultCode::kDriveDisabled, joint, static_cast<double>(fb.state), 0.0);
      }
      if (fb.state != hal::DriveState::kEnabled) all_enabled = false;
    }
    if (hal_failures_ > max_age) {
      trip(FaultCode::kStaleFeedback, -1, hal_failures_, max_age);
    }
    if (torque_on() && !drives_enabled_) {
      if (all_enabled) {
        drives_enabled_ = true;
      } else if (++enable_cycles_ > config_.enable_timeout_cycles) {
        int first = -1;
        for (std::size_t j = 0; j < n_ && first < 0; ++j) {
          if (feedback_[j].state != hal::DriveState::kEnabled) first = static_cast<int>(j);
        }
        trip(FaultCode::kEnableTimeout, first, enable_cycles_, config_.enable_timeout_cycles);
      }
    }
    if (overruns_in_row_ >= config_.max_consecutive_overruns) {
      trip(FaultCode::kOverruns, -1, overruns_in_row_, config_.max_consecutive_overruns);
    }
  } else if (state_ == State::kEstop && estop_cycles_ < UINT32_MAX) {
    ++estop_cycles_;
  }

  result.state = state_;
  result.actions = pending_actions_;
  pending_actions_ = kActionNone;
  result.fault_tripped = tripped_now_;
  return result;
}

CycleResult Supervisor::end_cycle(const ControlInput& input,
                                  std::span<hal::JointCommand> out) noexcept {
  tripped_now_ = false;
  CycleResult result;
  const bool sizes_ok = input.desired_position.size() == n_ && input.torque.size() == n_ &&
                        (input.nn_fallback.empty() || input.nn_fallback.size() == n_) &&
                        (input.output_weight.empty() || input.output_weight.size() == n_) &&
                        (input.link_torque.empty() || input.link_torque.size() == n_) &&
                        out.size() == n_;
  if (!sizes_ok) {
    trip(FaultCode::kSizeMismatch, -1, static_cast<double>(out.size()), static_cast<double>(n_));
    for (hal::JointCommand& c : out) c = hal::JointCommand{0.0, hal::DriveRequest::kDisable};
    result.state = state_;
    result.actions = pending_actions_;
    pending_actions_ = kActionNone;
    result.fault_tripped = tripped_now_;
    return result;
  }

  if (torque_on() && drives_enabled_) {
    for (std::size_t j = 0; j < n_ && torque_on(); ++j) {
      const double window = config_.joints[j].following_error_window;
      const double error = std::abs(input.desired_position[j] - measured_[j]);
      if (error > window) {
        if (++following_cycles_[j] > config_.following_error_timeout_cycles) {
          trip(FaultCode::kFollowingError, static_cast<int>(j), error, window);
        }
      } else {
        following_cycles_[j] = 0;
      }
    }
    if (!input.link_torque.empty()) check_link_consistency(input.link_torque);
  }
  for (std::size_t j = 0; j < n_ && torque_on(); ++j) {
    if (!std::isfinite(input.torque[j])) {
      trip(FaultCode::kNonFiniteCommand, static_cast<int>(j), input.torque[j], 0.0);
    }
  }
  for (std::size_t j = 0; j < n_; ++j) {
    const std::uint8_t tripped = input.nn_fallback.empty() ? 0 : input.nn_fallback[j];
    if (tripped && !nn_tripped_[j]) {
      if (config_.nn_guard_is_fault && torque_on()) {
        trip(FaultCode::kNnGuard, static_cast<int>(j), 1.0, 0.0);
      } else {
        warn(WarningCode::kNnFallback, static_cast<int>(j));
      }
    }
    nn_tripped_[j] = tripped;
  }
  if (torque_on() && !input.output_weight.empty()) {
    // Theorem 1 assumes |ω3| < 1; the projection onto the box keeps it there online, and a joint
    // held at the box is reported once per enable (latched), so it never floods the event ring.
    for (std::size_t j = 0; j < n_ && j < 32; ++j) {  // one bit per joint of the mask
      const double bound = config_.joints[j].output_weight_bound;
      const std::uint32_t bit = 1u << j;
      if (bound > 0.0 && (w3_bound_mask_ & bit) == 0 && input.output_weight[j] >= bound) {
        w3_bound_mask_ |= bit;
        warn(WarningCode::kOutputWeightBound, static_cast<int>(j), input.output_weight[j], bound);
      }
    }
  }

  if (state_ == State::kEnabled && input.trajectory_active) enter(State::kTracking);
  if (state_ == State::kTracking && !input.trajectory_active) enter(State::kEnabled);

  if (torque_on()) {
    if (blend_armed_) {
      // Bumpless transfer: Δ makes this cycle's output equal the last one.
      for (std::size_t j = 0; j < n_; ++j) blend_offset_[j] = last_torque_[j] - input.torque[j];
      blend_remaining_ = config_.mode_blend_cycles;
      blend_armed_ = false;
    }
    double weight = 0.0;
    if (blend_remaining_ > 0) {
      const auto total = static_cast<double>(config_.mode_blend_cycles);
      weight = 1.0 - smoothstep((total - static_cast<double>(blend_remaining_)) / total);
      --blend_remaining_;
    }
    for (std::size_t j = 0; j < n_; ++j) {
      double torque = input.torque[j] + weight * blend_offset_[j];
      // Torque limits are applied last, after every other stage.
      const double limit = config_.joints[j].max_torque;
      if (std::abs(torque) > limit) {
        torque = std::copysign(limit, torque);
        ++saturations_[j];
        ++saturation_total_;
        ++result.saturated_joints;
      }
      last_torque_[j] = torque;
      out[j] = hal::JointCommand{torque, hal::DriveRequest::kEnable};
    }
  } else {
    hal::DriveRequest request = hal::DriveRequest::kDisable;
    if (state_ == State::kDisabled && reset_cycles_left_ > 0) {
      request = hal::DriveRequest::kFaultReset;
      --reset_cycles_left_;
    } else if (state_ == State::kEstop && estop_cycles_ <= config_.quick_stop_cycles) {
      request = hal::DriveRequest::kQuickStop;
    }
    for (std::size_t j = 0; j < n_; ++j) {
      last_torque_[j] = 0.0;
      out[j] = hal::JointCommand{0.0, request};
    }
  }

  result.state = state_;
  result.actions = pending_actions_;
  pending_actions_ = kActionNone;
  result.fault_tripped = tripped_now_;
  return result;
}

// ---------------------------------------------------------------- text

std::string Supervisor::describe(const FaultInfo& f) const {
  std::string joint;
  if (f.joint >= 0 && static_cast<std::size_t>(f.joint) < n_) {
    joint = "joint '" + config_.joints[static_cast<std::size_t>(f.joint)].name + "': ";
  }
  const std::string head = std::string(to_string(f.code)) + ": " + joint;
  const auto cycles = [](double v) { return std::to_string(static_cast<long long>(v)); };
  switch (f.code) {
    case FaultCode::kNone:
      return "no fault";
    case FaultCode::kHardLimit: {
      const JointSafetyConfig& jc = config_.joints[static_cast<std::size_t>(f.joint)];
      return head + "position " + base::format_value(f.value) + " outside the hard limits [" +
             base::format_value(jc.min_position) + ", " + base::format_value(jc.max_position) + "]";
    }
    case FaultCode::kFollowingError:
      return head + "following error " + base::format_value(f.value) + " beyond the window " +
             base::format_value(f.limit) + " for more than " +
             std::to_string(config_.following_error_timeout_cycles) + " cycles";
    case FaultCode::kStaleFeedback:
      return f.joint >= 0
                 ? head + "sample age " + cycles(f.value) + " cycles > " + cycles(f.limit)
                 : head + cycles(f.value) + " failed HAL reads in a row > " + cycles(f.limit);
    case FaultCode::kDriveFault: {
      char code[16];
      std::snprintf(code, sizeof(code), "0x%04X", static_cast<unsigned>(f.value));
      return head + "drive reports a fault (error code " + code + ")";
    }
    case FaultCode::kDriveDisabled:
      return head + "drive left operation enabled (now " +
             hal::to_string(static_cast<hal::DriveState>(static_cast<int>(f.value))) + ")";
    case FaultCode::kEnableTimeout:
      return head + "drive not enabled within " + cycles(f.limit) + " cycles";
    case FaultCode::kNonFiniteFeedback:
      return head + "position or velocity not finite";
    case FaultCode::kNonFiniteCommand:
      return head + "controller torque not finite";
    case FaultCode::kNnGuard:
      return head + "network tripped (nn_guard_is_fault is set)";
    case FaultCode::kOverruns:
      return head + cycles(f.value) + " consecutive overruns (limit " + cycles(f.limit) + ")";
    case FaultCode::kSizeMismatch:
      return head + "spans of " + cycles(f.value) + " entries, expected " + cycles(f.limit);
    case FaultCode::kLinkConsistency:
      return head + "deflection θm − θl " + base::format_value(f.value) +
             " rad but the link torque explains " + base::format_value(f.expected) +
             " rad (difference beyond " + base::format_value(f.limit) + " for more than " +
             std::to_string(config_.link_consistency_cycles) + " cycles)";
  }
  return head + "invalid fault code";
}

std::string Supervisor::describe(const SupervisorEvent& e) const {
  const std::string at = "cycle " + std::to_string(e.cycle) + ": ";
  switch (e.kind) {
    case SupervisorEvent::Kind::kStateChange:
      return at + "state " + to_string(e.from) + " → " + to_string(e.to);
    case SupervisorEvent::Kind::kFault:
      return at + "fault " + describe(e.fault);
    case SupervisorEvent::Kind::kWarning: {
      std::string text = at + "warning " + to_string(e.warning);
      if (e.joint >= 0 && static_cast<std::size_t>(e.joint) < n_) {
        text += ": joint '" + config_.joints[static_cast<std::size_t>(e.joint)].name + "'";
        if (e.warning == WarningCode::kOutputWeightBound) {
          text += ": max |ω3| " + base::format_value(e.value) + " reached its bound " +
                  base::format_value(e.limit) + " (Theorem 1's |ω3| < 1 held by projection)";
        } else {
          text += " falls back to PD";
        }
      }
      return text;
    }
    case SupervisorEvent::Kind::kRefusal:
      return at + "command " + to_string(e.command) + " refused in state " + to_string(e.from) +
             ": " + to_string(e.refusal);
  }
  return at + "invalid event";
}

const char* to_string(State state) noexcept {
  switch (state) {
    case State::kDisabled:
      return "disabled";
    case State::kEnabled:
      return "enabled";
    case State::kTracking:
      return "tracking";
    case State::kFault:
      return "fault";
    case State::kEstop:
      return "estop";
  }
  return "invalid";
}

const char* to_string(Command command) noexcept {
  switch (command) {
    case Command::kEnable:
      return "enable";
    case Command::kDisable:
      return "disable";
    case Command::kEstop:
      return "estop";
    case Command::kReset:
      return "reset";
    case Command::kHold:
      return "hold";
    case Command::kCancel:
      return "cancel";
    case Command::kSetMode:
      return "set_mode";
  }
  return "invalid";
}

const char* to_string(Refusal refusal) noexcept {
  switch (refusal) {
    case Refusal::kNone:
      return "none";
    case Refusal::kAlreadyEnabled:
      return "already enabled";
    case Refusal::kAlreadyDisabled:
      return "already disabled";
    case Refusal::kNotEnabled:
      return "torque is not enabled";
    case Refusal::kFaultLatched:
      return "a fault is latched: reset first";
    case Refusal::kEstopLatched:
      return "the e-stop is latched: reset first";
    case Refusal::kNothingToReset:
      return "no fault or e-stop to reset";
    case Refusal::kQuickStopInProgress:
      return "the e-stop's quick stop is still running";
    case Refusal::kNoFeedback:
      return "no feedback read yet";
    case Refusal::kDriveFault:
      return "a drive reports a fault: reset first";
    case Refusal::kFeedbackStale:
      return "feedback is stale";
    case Refusal::kFeedbackInvalid:
      return "feedback is not finite";
    case Refusal::kOutsideHardLimits:
      return "a joint is outside its hard limits";
    case Refusal::kAlreadyInMode:
      return "already in that mode";
    case Refusal::kModeSwitchInProgress:
      return "a mode switch is still blending";
    case Refusal::kInvalidMode:
      return "not a mode";
    case Refusal::kInvalidCommand:
      return "not a command";
  }
  return "invalid";
}

const char* to_string(FaultCode code) noexcept {
  switch (code) {
    case FaultCode::kNone:
      return "none";
    case FaultCode::kHardLimit:
      return "hard_limit";
    case FaultCode::kFollowingError:
      return "following_error";
    case FaultCode::kStaleFeedback:
      return "stale_feedback";
    case FaultCode::kDriveFault:
      return "drive_fault";
    case FaultCode::kDriveDisabled:
      return "drive_disabled";
    case FaultCode::kEnableTimeout:
      return "enable_timeout";
    case FaultCode::kNonFiniteFeedback:
      return "non_finite_feedback";
    case FaultCode::kNonFiniteCommand:
      return "non_finite_command";
    case FaultCode::kNnGuard:
      return "nn_guard";
    case FaultCode::kOverruns:
      return "overruns";
    case FaultCode::kSizeMismatch:
      return "size_mismatch";
    case FaultCode::kLinkConsistency:
      return "link_consistency";
  }
  return "invalid";
}

const char* to_string(WarningCode code) noexcept {
  switch (code) {
    case WarningCode::kNone:
      return "none";
    case WarningCode::kNnFallback:
      return "nn_fallback";
    case WarningCode::kOverrun:
      return "overrun";
    case WarningCode::kOutputWeightBound:
      return "output_weight_bound";
  }
  return "invalid";
}

}  // namespace trocar::safety
