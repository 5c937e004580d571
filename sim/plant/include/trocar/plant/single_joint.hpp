#pragma once
/// @file
/// A single rigid revolute joint: the simple plant of the control core's tests and demo.
///   J·θ̈ + b·θ̇ + fc·tanh(θ̇/v_c) + m·g·l·sin θ = U
/// integrated with RK4 and substeps under a zero-order hold of U.

#include <cmath>

namespace trocar::plant {

/// Parameters of SingleJointPlant (defaults: a small laparoscopic wrist joint).
struct SingleJointParams {
  double inertia = 0.01;           ///< J [kg·m²]
  double viscous = 0.05;           ///< b [N·m·s/rad]
  double coulomb = 0.1;            ///< fc [N·m]
  double coulomb_velocity = 0.02;  ///< v_c of the smooth Coulomb model [rad/s]
  double gravity_torque = 0.5;     ///< m·g·l [N·m]
  double torque_limit = 20.0;      ///< actuator saturation [N·m]
};

/// One joint stepped with RK4 (U held constant over a control period).
class SingleJointPlant {
 public:
  explicit SingleJointPlant(const SingleJointParams& params = {}) noexcept : p_(params) {}

  /// Advances one control period dt with torque u held (zero-order hold), in `substeps` RK4
  /// steps. RT-safe.
  void step(double u, double dt, int substeps = 10) noexcept {
    const double tau = std::fmax(-p_.torque_limit, std::fmin(p_.torque_limit, u));
    const double h = dt / substeps;
    for (int i = 0; i < substeps; ++i) {
      const double q = q_, v = v_;
      const double a1 = accel(q, v, tau);
      const double a2 = accel(q + 0.5 * h * v, v + 0.5 * h * a1, tau);
      const double a3 = accel(q + 0.5 * h * (v + 0.5 * h * a1), v + 0.5 * h * a2, tau);
      const double a4 = accel(q + h * (v + 0.5 * h * a2), v + h * a3, tau);
      q_ = q + h * v + h * h / 6.0 * (a1 + a2 + a3);
      v_ = v + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
    }
  }

  /// Inverse dynamics of the same model (the exact model for computed torque). RT-safe.
  [[nodiscard]] double inverse_dynamics(double q, double v, double a) const noexcept {
    return p_.inertia * a + p_.viscous * v + p_.coulomb * std::tanh(v / p_.coulomb_velocity) +
           p_.gravity_torque * std::sin(q);
  }

  void set_state(double q, double v) noexcept {
    q_ = q;
    v_ = v;
  }
  [[nodiscard]] double position() const noexcept { return q_; }
  [[nodiscard]] double velocity() const noexcept { return v_; }
  [[nodiscard]] const SingleJointParams& params() const noexcept { return p_; }

 private:
  [[nodiscard]] double accel(double q, double v, double tau) const noexcept {
    return (tau - (inverse_dynamics(q, v, 0.0))) / p_.inertia;
  }

  SingleJointParams p_;
  double q_ = 0.0;
  double v_ = 0.0;
};

}  // namespace trocar::plant
