#include "trocar/sim_bus/sim_bus.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "trocar/plant/plant.hpp"

namespace trocar::sim_bus {

using hal::DriveRequest;
using hal::DriveState;
using hal::HalStatus;

SimBus::SimBus(SimBusConfig config) : config_(std::move(config)) {
  plant_ = std::make_unique<plant::Plant>(config_.plant);
  const auto& tracked = plant_->tracked_joints();
  if (config_.joint_names.empty()) {
    for (int n : tracked) names_.push_back("joint_" + std::to_string(n));
  } else {
    if (config_.joint_names.size() != tracked.size()) {
      throw std::runtime_error(
          "hal.sim.joint_names: " + std::to_string(config_.joint_names.size()) + " names for " +
          std::to_string(tracked.size()) + " tracked plant joints");
    }
    names_ = config_.joint_names;
  }
  if (!config_.initial_positions.empty() && config_.initial_positions.size() != tracked.size()) {
    throw std::runtime_error(
        "hal.sim.initial_positions: " + std::to_string(config_.initial_positions.size()) +
        " values for " + std::to_string(tracked.size()) + " tracked joints");
  }
  const double res = config_.link_encoder_resolution;
  if (!std::isfinite(res) || res < 0.0) {
    char value[32];
    std::snprintf(value, sizeof value, "%g", res);
    throw std::runtime_error(std::string("hal.sim.link_encoder_resolution: ") + value +
                             " must be a finite number >= 0 (0: no link encoder)");
  }
  link_encoder_.assign(tracked.size(), 0);
  for (const plant::FreeJoint& f : plant_->free_joints()) {
    if (f.tracked >= 0 && f.flexible >= 0 && res > 0.0) {
      link_encoder_[static_cast<std::size_t>(f.tracked)] = 1;
    }
  }
  if (config_.brakes.empty()) {
    brakes_.assign(tracked.size(), BrakeModel{config_.brake_stiffness, config_.brake_damping,
                                              config_.brake_torque_limit});
  } else if (config_.brakes.size() != tracked.size()) {
    throw std::runtime_error("hal.sim.brakes: " + std::to_string(config_.brakes.size()) +
                             " brakes for " + std::to_string(tracked.size()) + " tracked joints");
  } else {
    brakes_ = config_.brakes;
  }
  for (int n : plant_->passive_joints()) passive_names_.push_back("joint_" + std::to_string(n));
  drives_.resize(tracked.size());
  inject_ = std::make_unique<Injection[]>(tracked.size());
  torque_.assign(tracked.size(), 0.0);
}

SimBus::~SimBus() = default;

double SimBus::period() const noexcept { return plant_->control_period(); }

void SimBus::configure() {
  if (config_.initial_positions.empty()) {
    plant_->reset();
  } else {
    plant_->reset(config_.initial_positions);
  }
  for (std::size_t i = 0; i < drives_.size(); ++i) {
    drives_[i] = Drive{};
    drives_[i].brake_position = plant_->link_position(static_cast<int>(i));
    drives_[i].brake_latched = true;
  }
  configured_ = true;
}

void SimBus::activate() {
  if (!configured_) throw std::runtime_error("sim bus: activate() before configure()");
  last_cycle_ns_ = 0;
  plant_fault_ = false;
  active_ = true;
}

void SimBus::deactivate() {
  for (auto& d : drives_) d.state = DriveState::kDisabled;
  active_ = false;
}

void SimBus::shutdown() {
  active_ = false;
  configured_ = false;
}

HalStatus SimBus::read(std::span<hal::JointFeedback> feedback) noexcept {
  if (!active_) return HalStatus::kNotActive;
  if (feedback.size() != drives_.size()) return HalStatus::kSizeMismatch;
  HalStatus status = HalStatus::kOk;
  for (std::size_t i = 0; i < drives_.size(); ++i) {
    Drive& d = drives_[i];
    Injection& inj = inject_[i];
    const std::uint16_t fault = inj.fault.exchange(0, std::memory_order_relaxed);
    if (fault != 0) {
      d.state = DriveState::kFault;
      d.fault_code = fault;
    }
    const int j = static_cast<int>(i);
    const std::uint32_t stale = inj.stale.load(std::memory_order_relaxed);
    if (stale > 0) {
      inj.stale.store(stale - 1, std::memory_order_relaxed);
      hal::JointFeedback f = d.last;
      f.age_cycles += 1;
      d.last = f;
      feedback[i] = f;
      status = HalStatus::kStale;
      continue;
    }
    hal::JointFeedback f;
    f.position = plant_->measured_position(j) + inj.offset.load(std::memory_order_relaxed);
    f.velocity = plant_->measured_velocity(j);
    f.effort = plant_->applied_torque(j);
    f.state = d.state;
    f.age_cycles = 0;
    f.fault_code = d.fault_code;
    if (link_encoder_[i] != 0) {
      const double res = config_.link_encoder_resolution;
      f.has_link_position = true;
      f.link_position = res * std::round(plant_->link_position(j) / res);
    }
    d.last = f;
    feedback[i] = f;
  }
  return status;
}

HalStatus SimBus::write(std::span<const hal::JointCommand> command) noexcept {
  if (!active_) return HalStatus::kNotActive;
  if (command.size() != drives_.size()) return HalStatus::kSizeMismatch;
  for (std::size_t i = 0; i < drives_.size(); ++i) {
    Drive& d = drives_[i];
    const hal::JointCommand& c = command[i];
    const int j = static_cast<int>(i);
    // The drive's state machine, folded: requests act on edges, a fault latches until reset.
    switch (c.request) {
      case DriveRequest::kEnable:
        if (d.state == DriveState::kDisabled) d.state = DriveState::kEnabled;
        break;
      case DriveRequest::kDisable:
        if (d.state == DriveState::kEnabled || d.state == DriveState::kQuickStop) {
          d.state = DriveState::kDisabled;
        }
        break;
      case DriveRequest::kQuickStop:
        if (d.state == DriveState::kEnabled) d.state = DriveState::kQuickStop;
        break;
      case DriveRequest::kFaultReset:
        if (d.state == DriveState::kFault && d.last_request != DriveRequest::kFaultReset) {
          d.state = DriveState::kDisabled;
          d.fault_code = 0;
        }
        break;
    }
    d.last_request = c.request;
    if (d.state == DriveState::kEnabled) {
      d.brake_latched = false;
      torque_[i] = std::isfinite(c.torque) ? c.torque : 0.0;
    } else {
      // Brake (disabled, quick stop, fault): engage where the joint is now.
      if (!d.brake_latched) {
        d.brake_position = plant_->link_position(j);
        d.brake_latched = true;
      }
      torque_[i] = brake_torque(i);
    }
  }
  // One period per write, on the loop's grid: the periods it missed were stepped by
  // begin_cycle(), under the torque held over them.
  const bool fault = plant_fault_ || plant_->step(torque_) == plant::PlantStatus::kNumericalFault;
  plant_fault_ = false;
  return fault ? HalStatus::kBusError : HalStatus::kOk;
}

void SimBus::begin_cycle(std::int64_t cycle_ns) noexcept {
  if (!active_ || !config_.real_time) return;
  const auto period_ns = static_cast<std::int64_t>(plant_->control_period() * 1e9);
  const std::int64_t last = last_cycle_ns_;
  last_cycle_ns_ = cycle_ns;
  if (last == 0 || period_ns <= 0 || cycle_ns <= last) return;
  // The last cycle's write stepped the plant to the end of its period; every further period to
  // this cycle was missed, and the drives held their torque over it. Stepped here, before this
  // cycle reads the plant: its feedback is then the state at its own grid time, as its telemetry
  // stamp says. (The plant stepped by the wall clock at each write instead: a tick late by more
  // than half a period stepped two periods under one stamp, which the stiffness fit read as
  // physics, and the plant ran a period ahead of the loop from then on.)
  const std::int64_t missed = (cycle_ns - last + period_ns / 2) / period_ns - 1;
  if (missed <= 0) return;
  const std::int64_t held = std::min<std::int64_t>(missed, kMaxCatchUpPeriods - 1);
  // A gap beyond the cap (a stalled host): the periods beyond it are dropped, and counted.
  dropped_periods_ += static_cast<std::uint64_t>(missed - held);
  catch_up_steps_ += static_cast<std::uint64_t>(held);
  for (std::int64_t k = 0; k < held && !plant_fault_; ++k) {
    for (std::size_t i = 0; i < drives_.size(); ++i) {
      // An enabled drive holds its last torque; a brake acts on where the joint has moved to.
      if (drives_[i].state != DriveState::kEnabled) torque_[i] = brake_torque(i);
    }
    plant_fault_ = plant_->step(torque_) == plant::PlantStatus::kNumericalFault;
  }
}

double SimBus::brake_torque(std::size_t i) const noexcept {
  const int j = static_cast<int>(i);
  const BrakeModel& b = brakes_[i];
  const double t = b.stiffness * (drives_[i].brake_position - plant_->link_position(j)) -
                   b.damping * plant_->link_velocity(j);
  return std::clamp(t, -b.torque_limit, b.torque_limit);
}

bool SimBus::read_passive(std::span<double> positions) const noexcept {
  if (positions.size() != passive_names_.size()) return false;
  for (std::size_t k = 0; k < positions.size(); ++k) {
    positions[k] = plant_->passive_measured_position(static_cast<int>(k));
  }
  return true;
}

HalStatus SimBus::read_passive(std::span<hal::PassiveFeedback> feedback) noexcept {
  if (!active_) return HalStatus::kNotActive;
  if (feedback.size() != passive_names_.size()) return HalStatus::kSizeMismatch;
  for (std::size_t k = 0; k < feedback.size(); ++k) {
    // The plant steps in write(): its encoders are as fresh as the tracked joints' feedback.
    feedback[k] = {plant_->passive_measured_position(static_cast<int>(k)), 0};
  }
  return HalStatus::kOk;
}

void SimBus::inject_drive_fault(int joint, std::uint16_t code) noexcept {
  if (joint >= 0 && static_cast<std::size_t>(joint) < drives_.size()) {
    inject_[static_cast<std::size_t>(joint)].fault.store(code == 0 ? 0xFF00 : code);
  }
}

void SimBus::inject_stale_feedback(int joint, std::uint32_t cycles) noexcept {
  if (joint >= 0 && static_cast<std::size_t>(joint) < drives_.size()) {
    inject_[static_cast<std::size_t>(joint)].stale.store(cycles);
  }
}

void SimBus::inject_encoder_offset(int joint, double offset) noexcept {
  if (joint >= 0 && static_cast<std::size_t>(joint) < drives_.size()) {
    inject_[static_cast<std::size_t>(joint)].offset.store(offset);
  }
}

}  // namespace trocar::sim_bus
