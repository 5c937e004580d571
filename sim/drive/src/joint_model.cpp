#include "trocar/sim_drive/joint_model.hpp"

#include <cmath>

namespace trocar::sim_drive {

void InertiaFrictionJoint::step(double torque, double dt) noexcept {
  constexpr int kSubsteps = 10;
  const double h = dt / kSubsteps;
  for (int i = 0; i < kSubsteps; ++i) {
    const double friction = p_.viscous * v_ + p_.coulomb * std::tanh(v_ / p_.coulomb_velocity);
    v_ += h * (torque - friction) / p_.inertia;
    q_ += h * v_;
  }
}

}  // namespace trocar::sim_drive
