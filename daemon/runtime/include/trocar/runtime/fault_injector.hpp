#pragma once
/// @file
/// Faults injected into the control loop's own tick (the fault matrix's network and loop-timing
/// rows, the soak's stall). The loop calls an installed injector once per tick; trocard installs
/// none, so the shipped loop carries no test hook beyond one null check per tick. The injectors
/// live with the tests (tests/assets/runtime).

namespace trocar::control {
class Controller;
}

namespace trocar::runtime {

class FaultInjector {
 public:
  virtual ~FaultInjector() = default;
  /// Once per tick on the RT thread, after the HAL read and the trajectory sample and before the
  /// controller's step (so a poisoned weight or training signal is used by that very step, and a
  /// stall holds the torque of the previous tick). RT-safe: must not allocate, lock, log or throw.
  virtual void on_tick(control::Controller& controller) noexcept = 0;
};

}  // namespace trocar::runtime
