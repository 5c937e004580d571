#pragma once
/// @file
/// The plant's rigid model as the control core's DynamicsModel, for the computed-torque baseline
/// (eqs 2–3): the tracked joints free, every other joint fixed at its hold position, flexible
/// transmissions taken as rigid (θm = θ) with the rotor inertia added to D and the motor and
/// link friction added to F. With the joints locked and stiff transmissions this is the exact
/// model; otherwise it is what a careful engineer would identify.

#include <Eigen/Core>
#include <span>
#include <vector>

#include "trocar/control/dynamics_model.hpp"
#include "trocar/plant/config.hpp"
#include "trocar/plant/rigid_body_model.hpp"

namespace trocar::plant {

/// Options of the rigid-equivalent model.
struct ModelAdapterOptions {
  bool friction = true;       ///< include F̂ (viscous + smooth Coulomb + Stribeck, motor + link)
  bool rotor_inertia = true;  ///< add the reflected rotor inertia to D̂'s diagonal
  /// include the gearbox (motor-side) friction in F̂. With `rotor_inertia` and this false, the
  /// model is the link side alone: the torque a flexible joint's spring must carry.
  bool motor_friction = true;
};

/// The link-side model of the plant's tracked joints (no rotor, no gearbox friction): what
/// control::Controller::set_link_model() needs for deflection shaping.
inline ModelAdapterOptions link_side_model() {
  ModelAdapterOptions o;
  o.rotor_inertia = false;
  o.motor_friction = false;
  return o;
}

/// trocar::control::DynamicsModel over the plant's tracked joints (in scenario.tracked order).
class RigidModelAdapter final : public trocar::control::DynamicsModel {
 public:
  /// @throws PlantConfigError if the configuration is invalid.
  explicit RigidModelAdapter(const PlantConfig& config, const ModelAdapterOptions& options = {});

  [[nodiscard]] int dof() const noexcept override { return model_.dof(); }
  /// τ = D̂(θ)θ̈ + B̂(θ,θ̇)θ̇ + F̂(θ̇) + Ĝ(θ). RT-safe (spans of any other size: τ untouched).
  void inverse_dynamics(std::span<const double> q, std::span<const double> qd,
                        std::span<const double> qdd, std::span<double> tau) noexcept override;

  [[nodiscard]] const RigidBodyModel& model() const noexcept { return model_; }

 private:
  RigidBodyModel model_;
  RigidBodyData data_;
  std::vector<int> order_;  // model joint index of each tracked joint
  std::vector<double> rotor_;
  std::vector<FrictionConfig> link_friction_, motor_friction_;
  ModelAdapterOptions options_;
  Eigen::VectorXd q_, qd_, qdd_, tau_;
};

}  // namespace trocar::plant
