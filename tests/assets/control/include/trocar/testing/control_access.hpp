#pragma once
/// @file
/// What tests reach inside the control core for: weights poisoned on purpose and a poisoned
/// training signal. Friends of Drnn and Controller, defined only here, so none of it is in the
/// daemon's code.

#include "trocar/control/controller.hpp"
#include "trocar/control/drnn.hpp"

namespace trocar::control::test_access {

struct DrnnAccess {
  /// The network's weights and state, writable: the network's cached max |ω(3)| is dropped, so
  /// whatever the caller writes is what the next step sees. RT-safe.
  static DrnnState& state(Drnn& network) noexcept {
    network.w3_max_valid_ = false;
    return network.state_;
  }
};

struct ControllerAccess {
  /// From the next step on, `joint`'s network learns from ε·`gain` instead of ε (the applied PD
  /// torque stays the true one); 1 restores normal learning; an invalid joint is ignored. RT-safe.
  static void poison_training(Controller& controller, int joint, double gain) noexcept {
    if (joint >= 0 && joint < controller.joint_count()) {
      controller.training_gain_[static_cast<std::size_t>(joint)] = gain;
    }
  }
};

}  // namespace trocar::control::test_access
