#pragma once
/// @file
/// A HAL bus of n rigid joints behind ideal drives: any width, almost no cost per joint.

#include <span>
#include <string>
#include <vector>

#include "trocar/hal/joint_bus.hpp"

namespace trocar::ideal_bus {

/// n rigid joints behind ideal drives (J = 0.03 kg·m² reflected, viscous 0.02 N·m·s/rad, 5 N·m
/// drive limit: the end-effector motors' figures), stepped by semi-implicit Euler once per
/// write. A drive not enabled holds its joint still (brake) with zero torque. Lets the loop serve
/// more joints than the simulated plant tracks (trocar-perf's wide arms, the loop's joint-bound
/// tests) without the plant's cost in the measurement.
class IdealBus final : public hal::JointBus {
 public:
  /// @param names      the joints, in the loop's order
  /// @param period_s   the step of each write [s], > 0
  /// @param positions  start positions, one per joint (empty: all at 0)
  /// @throws std::invalid_argument on a period ≤ 0 or a positions/names size mismatch
  IdealBus(std::vector<std::string> names, double period_s, std::vector<double> positions = {});

  void configure() override {}
  void activate() override { active_ = true; }
  void deactivate() override { active_ = false; }
  void shutdown() override { active_ = false; }
  [[nodiscard]] const std::vector<std::string>& joint_names() const noexcept override {
    return names_;
  }
  /// RT-safe.
  hal::HalStatus read(std::span<hal::JointFeedback> feedback) noexcept override;
  /// Applies the drive requests, then steps each enabled joint one period. RT-safe.
  hal::HalStatus write(std::span<const hal::JointCommand> command) noexcept override;

 private:
  struct Joint {
    double position = 0.0, velocity = 0.0, torque = 0.0;
    hal::DriveState state = hal::DriveState::kDisabled;
  };
  std::vector<std::string> names_;
  double dt_;
  std::vector<Joint> joints_;
  bool active_ = false;
};

}  // namespace trocar::ideal_bus
