#pragma once
/// @file
/// The joint a drive emulator moves. An interface so that the project's plant (trocar::plant) can
/// be plugged in later; InertiaFrictionJoint is the simple default.

namespace trocar::sim_drive {

/// One joint driven by a motor torque. Called from the emulator's loop, once per SYNC.
class JointModel {
 public:
  virtual ~JointModel() = default;
  /// Advances by dt [s] with the motor torque held [N·m].
  virtual void step(double torque, double dt) noexcept = 0;
  /// The holding brake is engaged (power stage off): the joint stops where it is.
  virtual void brake() noexcept = 0;
  [[nodiscard]] virtual double position() const noexcept = 0;  ///< [rad]
  [[nodiscard]] virtual double velocity() const noexcept = 0;  ///< [rad/s]
  /// The link side behind the transmission [rad], what a load-side encoder (0x60E4) reads; a
  /// rigid joint's link is where its motor is.
  [[nodiscard]] virtual double link_position() const noexcept { return position(); }
};

struct InertiaFrictionParams {
  double inertia = 0.01;           ///< J [kg·m²]
  double viscous = 0.05;           ///< b [N·m·s/rad]
  double coulomb = 0.02;           ///< fc [N·m]
  double coulomb_velocity = 0.01;  ///< v_c of the smooth Coulomb term [rad/s]
};

/// J·θ̈ = τ − b·θ̇ − fc·tanh(θ̇ / v_c), semi-implicit Euler in 10 substeps per step.
class InertiaFrictionJoint final : public JointModel {
 public:
  explicit InertiaFrictionJoint(const InertiaFrictionParams& params = {}) noexcept : p_(params) {}
  void step(double torque, double dt) noexcept override;
  void brake() noexcept override { v_ = 0.0; }
  [[nodiscard]] double position() const noexcept override { return q_; }
  [[nodiscard]] double velocity() const noexcept override { return v_; }
  void set_state(double q, double v) noexcept {
    q_ = q;
    v_ = v;
  }

 private:
  InertiaFrictionParams p_;
  double q_ = 0.0;
  double v_ = 0.0;
};

}  // namespace trocar::sim_drive
