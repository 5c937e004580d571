#include "trocar/ideal_bus/ideal_bus.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace trocar::ideal_bus {

IdealBus::IdealBus(std::vector<std::string> names, double period_s, std::vector<double> positions)
    : names_(std::move(names)), dt_(period_s), joints_(names_.size()) {
  if (!(std::isfinite(period_s) && period_s > 0.0)) {
    throw std::invalid_argument("IdealBus: period " + std::to_string(period_s) +
                                " s, must be finite and > 0");
  }
  if (!positions.empty() && positions.size() != names_.size()) {
    throw std::invalid_argument("IdealBus: " + std::to_string(positions.size()) +
                                " start positions for " + std::to_string(names_.size()) +
                                " joints");
  }
  for (std::size_t j = 0; j < positions.size(); ++j) joints_[j].position = positions[j];
}

hal::HalStatus IdealBus::read(std::span<hal::JointFeedback> feedback) noexcept {
  if (!active_) return hal::HalStatus::kNotActive;
  if (feedback.size() != joints_.size()) return hal::HalStatus::kSizeMismatch;
  for (std::size_t j = 0; j < joints_.size(); ++j) {
    feedback[j] = hal::JointFeedback{};
    feedback[j].position = joints_[j].position;
    feedback[j].velocity = joints_[j].velocity;
    feedback[j].effort = joints_[j].torque;
    feedback[j].state = joints_[j].state;
  }
  return hal::HalStatus::kOk;
}

hal::HalStatus IdealBus::write(std::span<const hal::JointCommand> command) noexcept {
  if (!active_) return hal::HalStatus::kNotActive;
  if (command.size() != joints_.size()) return hal::HalStatus::kSizeMismatch;
  constexpr double kInertia = 0.03, kViscous = 0.02, kTorqueLimit = 5.0;
  for (std::size_t j = 0; j < joints_.size(); ++j) {
    Joint& s = joints_[j];
    switch (command[j].request) {
      case hal::DriveRequest::kEnable:
        s.state = hal::DriveState::kEnabled;
        break;
      case hal::DriveRequest::kDisable:
      case hal::DriveRequest::kFaultReset:
        s.state = hal::DriveState::kDisabled;
        break;
      case hal::DriveRequest::kQuickStop:
        s.state = hal::DriveState::kQuickStop;
        break;
    }
    if (s.state == hal::DriveState::kEnabled) {
      s.torque = std::clamp(command[j].torque, -kTorqueLimit, kTorqueLimit);
      s.velocity += dt_ * (s.torque - kViscous * s.velocity) / kInertia;  // semi-implicit Euler
      s.position += dt_ * s.velocity;
    } else {
      s.torque = 0.0;
      s.velocity = 0.0;
    }
  }
  return hal::HalStatus::kOk;
}

}  // namespace trocar::ideal_bus
