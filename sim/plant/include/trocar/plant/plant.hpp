#pragma once
/// @file
/// The simulated laparoscopic arm: Table 1 rigid-body dynamics (eq 1) with friction F, the
/// disturbances u_d, Spong flexible transmissions (eqs 6–9) on the configured joints, actuator
/// saturation under a zero-order hold, quantised (optionally noisy) motor-side encoders, and RK4
/// integration with substeps. Active joints that are not tracked are locked or held by their own
/// PD loops at the scenario pose; passive joints (η = 0) are locked, or free bodies on their
/// brakes' compliance with joint-side encoders (ScenarioConfig::passive).
///
/// Construction allocates everything; step() is RT-safe (no allocation, lock, log or exception).

#include <Eigen/Core>
#include <cstdint>
#include <random>
#include <span>
#include <vector>

#include "trocar/plant/config.hpp"
#include "trocar/plant/rigid_body_model.hpp"

namespace trocar::plant {

/// Result of one Plant::step().
enum class PlantStatus : std::uint8_t {
  kOk = 0,
  kSaturated,       ///< at least one torque hit its limit this step (state advanced normally)
  kSizeMismatch,    ///< the command span does not have tracked_count() entries; nothing done
  kNumericalFault,  ///< non-finite command or state, or singular inertia; state not advanced
};

/// Per-free-joint simulation parameters, resolved from the configuration.
struct FreeJoint {
  int number = 0;         ///< Table 1 joint number (1-based)
  int tracked = -1;       ///< index in the command span, or −1
  int flexible = -1;      ///< index among the flexible joints, or −1
  bool held = false;      ///< PD-held (pd hold mode)
  int passive = -1;       ///< index among the free passive joints (braked), or −1
  BrakeConfig brake;      ///< passive joints: the brake's compliance about hold.position
  double armature = 0.0;  ///< motor inertia added to D on a rigid joint
  double torque_limit = 0.0;
  double resolution = 0.0;  ///< encoder count size
  FrictionConfig link_friction;
  FrictionConfig motor_friction;
  double stiffness = 0.0, damping = 0.0, motor_inertia = 0.0;  // flexible joints
  HoldConfig hold;
  double hold_gravity = 0.0;  ///< gravity feed-forward of the hold loop
};

/// The simulated plant.
class Plant {
 public:
  /// Builds the models and all workspaces. @throws PlantConfigError if the config is invalid.
  explicit Plant(const PlantConfig& config);

  /// Back to the scenario pose at rest, time 0, tracked joints at their hold positions, flexible
  /// joints at static equilibrium; reseeds the noise. RT-safe.
  void reset() noexcept;

  /// Like reset(), with tracked joint i's link at `positions[i]` (static equilibrium, at rest).
  /// Ignored if the size is not tracked_count(). RT-safe.
  void reset(std::span<const double> positions) noexcept;

  /// Advances one control period with the tracked joints' torques `torque` held constant
  /// (zero-order hold) after saturation, in `substeps` RK4 steps; then samples the sensors.
  /// RT-safe.
  PlantStatus step(std::span<const double> torque) noexcept;

  [[nodiscard]] int tracked_count() const noexcept { return static_cast<int>(tracked_.size()); }
  /// Table 1 numbers of the tracked joints, in command order.
  [[nodiscard]] const std::vector<int>& tracked_joints() const noexcept { return tracked_numbers_; }

  /// Encoder reading of tracked joint i: motor side (link side on a rigid joint), quantised.
  [[nodiscard]] double measured_position(int i) const noexcept;
  /// Backward difference of successive encoder readings.
  [[nodiscard]] double measured_velocity(int i) const noexcept;
  /// True motor-side angle (link angle on a rigid joint) and velocity of tracked joint i.
  [[nodiscard]] double motor_position(int i) const noexcept;
  [[nodiscard]] double motor_velocity(int i) const noexcept;
  /// True link-side angle (what the instrument does) and velocity of tracked joint i.
  [[nodiscard]] double link_position(int i) const noexcept;
  [[nodiscard]] double link_velocity(int i) const noexcept;
  /// Torque applied during the last step (after saturation).
  [[nodiscard]] double applied_torque(int i) const noexcept;

  /// Passive joints simulated as free bodies (ScenarioConfig::passive kBraked; none when locked).
  [[nodiscard]] int passive_count() const noexcept { return static_cast<int>(passive_.size()); }
  /// Table 1 numbers of the free passive joints, in increasing order.
  [[nodiscard]] const std::vector<int>& passive_joints() const noexcept { return passive_numbers_; }
  /// Joint-side encoder reading of free passive joint k (quantised, noisy like the others).
  [[nodiscard]] double passive_measured_position(int k) const noexcept;
  /// True angle and velocity of free passive joint k.
  [[nodiscard]] double passive_position(int k) const noexcept;
  [[nodiscard]] double passive_velocity(int k) const noexcept;

  [[nodiscard]] double time() const noexcept { return time_; }
  [[nodiscard]] double control_period() const noexcept {
    return config_.integration.control_period;
  }
  [[nodiscard]] int substeps() const noexcept { return substeps_; }

  /// Total mechanical energy: kinetic (links + rotors) + gravity + transmission springs. RT-safe.
  [[nodiscard]] double energy() noexcept;
  /// End-frame pose in the world at the current state. RT-safe.
  [[nodiscard]] Eigen::Isometry3d end_effector_pose() noexcept;

  /// The rigid model actually simulated (free joints only; locked joints folded/fixed).
  [[nodiscard]] const RigidBodyModel& model() const noexcept { return model_; }
  [[nodiscard]] const PlantConfig& config() const noexcept { return config_; }
  [[nodiscard]] const std::vector<FreeJoint>& free_joints() const noexcept { return free_; }

  /// Full state [q, q̇, θm, θ̇m] (free joints, then flexible joints' motors).
  [[nodiscard]] const Eigen::VectorXd& state() const noexcept { return x_; }
  /// Replaces the state (tests); sensors are re-sampled with zero velocity. Ignored on a size
  /// mismatch. RT-safe.
  void set_state(const Eigen::Ref<const Eigen::VectorXd>& x) noexcept;

 private:
  bool derivative(double t, const Eigen::VectorXd& x, Eigen::VectorXd& dx) noexcept;
  void sample_sensors(bool first) noexcept;
  void settle(std::span<const double> positions) noexcept;
  double sensor_value(std::size_t i) const noexcept;

  struct Disturbance {
    DisturbanceConfig config;
    int free_index = -1;  // sinusoid: the joint it acts on
    double omega = 0.0;   // sinusoid: 2π·frequency
  };

  PlantConfig config_;
  RigidBodyModel model_;
  std::vector<Disturbance> disturbances_;
  mutable RigidBodyData data_;
  std::vector<FreeJoint> free_;
  std::vector<int> tracked_;  // free index of each tracked joint
  std::vector<int> tracked_numbers_;
  std::vector<int> flexible_;  // free index of each flexible joint
  std::vector<int> passive_;   // free index of each free passive joint
  std::vector<int> passive_numbers_;
  int nf_ = 0;  // free joints
  int nm_ = 0;  // flexible joints (motor states)
  int substeps_ = 10;
  double time_ = 0.0;
  std::uint64_t steps_ = 0;
  bool has_contact_ = false;
  bool has_payload_ = false;

  Eigen::VectorXd x_, k1_, k2_, k3_, k4_, xt_;
  Eigen::VectorXd u_;  // applied torque per free joint (ZOH)
  Eigen::VectorXd tau_, qdd_, armature_;
  Eigen::Matrix<double, 3, Eigen::Dynamic> jac_;
  Eigen::VectorXd meas_pos_, meas_prev_, meas_vel_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
};

}  // namespace trocar::plant
