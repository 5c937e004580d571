#pragma once
/// @file
/// The joint controller of trocar: per joint PD (eq 14 without N), PD + DRNN (eq 14) or computed
/// torque (eqs 2–3), built once from its configuration and stepped allocation-free.

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "trocar/control/config.hpp"
#include "trocar/control/drnn.hpp"
#include "trocar/control/dynamics_model.hpp"

namespace trocar::control {

namespace test_access {
struct ControllerAccess;
}

/// Desired state of one joint at this tick.
struct JointReference {
  double position = 0.0;
  double velocity = 0.0;
  double acceleration = 0.0;
  /// Third and fourth derivatives (0 if the source has none); deflection shaping uses them for
  /// the rate and acceleration of the predicted link torque.
  double jerk = 0.0;
  double snap = 0.0;
};

/// Measured state of one joint at this tick (the motor side of a flexible joint).
struct JointMeasurement {
  double position = 0.0;
  double velocity = 0.0;
  /// A link-side encoder's reading (flexible joints); it only trains the compliance of deflection
  /// shaping (TransmissionConfig::compliance_rate), the PD never uses it.
  bool has_link_position = false;
  double link_position = 0.0;
};

/// Per-joint flags of one step (bitmask in JointControl::flags).
enum JointFlag : std::uint32_t {
  kFlagNone = 0,
  kFlagNnFallback = 1u << 0,          ///< the network tripped (non-finite); this joint runs PD.
  kFlagInvalidMeasurement = 1u << 1,  ///< non-finite reference or measurement; torque is 0.
  kFlagNnClamped = 1u << 2,           ///< |N| hit output_limit this step.
  kFlagNoModel = 1u << 3,             ///< computed torque requested without a model; PD used.
  kFlagLearningHeld = 1u << 4,  ///< anti-windup cut the training signal (saturated drive or N).
};

/// What the controller computed for one joint.
struct JointControl {
  double torque = 0.0;        ///< U, the torque to apply (before the daemon's limits).
  double pd_torque = 0.0;     ///< kp·e + kd·ė (also ε, the training signal).
  double nn_torque = 0.0;     ///< N (0 unless adaptive).
  double model_torque = 0.0;  ///< computed torque U (0 unless computed_torque).
  double error = 0.0;         ///< e = θ*d − θ (motor side).
  double error_rate = 0.0;    ///< ė = θ̇*d − θ̇.
  /// θ*d, θ̇*d, θ̈*d: the motor-side target the law tracked. The reference itself, or with
  /// deflection shaping θd + δ, θ̇d + δ̇, θ̈d + δ̈.
  double target_position = 0.0;
  double target_velocity = 0.0;
  double target_acceleration = 0.0;
  double link_torque = 0.0;      ///< predicted link-side torque τl behind δ (0 without shaping).
  double training_signal = 0.0;  ///< what the network learned from (ε, or its delivered part).
  double stiffness = 0.0;        ///< K̂ the shaping used this step (0 on a rigid joint).
  EffectiveRates rates;          ///< learning rates applied this step.
  std::uint32_t flags = kFlagNone;
};

/// Summary status of one step.
enum class StepStatus : std::uint8_t {
  kOk = 0,
  kDegraded,      ///< at least one joint fell back to PD (network tripped or no model).
  kInvalidInput,  ///< at least one joint had a non-finite reference/measurement (torque 0).
  kSizeMismatch,  ///< the spans do not have joint_count() entries; nothing computed.
};

/// n independent joint controllers (one DRNN each) plus the computed-torque baseline.
class Controller {
 public:
  /// Builds every joint's network (preallocates all storage).
  /// @throws base::ConfigError if config is invalid.
  explicit Controller(const ControllerConfig& config);

  /// Computes one tick for all joints. RT-safe: no allocation, lock, log or exception.
  StepStatus step(std::span<const JointReference> reference,
                  std::span<const JointMeasurement> measurement,
                  std::span<JointControl> command) noexcept;

  /// Sets the law. Takes effect at the next step; the caller (the daemon) is responsible for
  /// switching without a torque step. RT-safe.
  void set_mode(ControlMode mode) noexcept { mode_ = mode; }
  [[nodiscard]] ControlMode mode() const noexcept { return mode_; }

  /// Turns online learning on/off for every joint. RT-safe.
  void set_learning(bool on) noexcept;
  /// Re-arms a joint whose network tripped. RT-safe.
  void clear_fallback(int joint) noexcept;
  /// Resets every network to its initial weights and state (and clears trips), and the learned
  /// compliances to the configured stiffness. RT-safe.
  void reset_networks() noexcept;
  /// Resets the per-joint recurrent/estimator history without touching weights. RT-safe.
  void reset_history() noexcept;

  /// The model used by computed-torque mode; not owned, must outlive the controller or be
  /// replaced. nullptr disables the mode (PD is used with kFlagNoModel).
  /// @throws base::ConfigError if the model's dof() differs from joint_count().
  void set_model(DynamicsModel* model);

  /// The link-side model of deflection shaping: its inverse dynamics give the torque the link
  /// needs (link inertia, gravity, link friction; no rotor, no gearbox) along the reference. Not
  /// owned; nullptr (the default) turns shaping off. Same dof() rule as set_model().
  /// @throws base::ConfigError if the model's dof() differs from joint_count().
  void set_link_model(DynamicsModel* model);

  /// Deflection δ, δ̇, δ̈ of one joint for a predicted link torque τl and its first two time
  /// derivatives: the solution of K·δ + D·δ̇ = τl to first order in D/K,
  /// δ = (τl − (D/K)·τ̇l)/K, δ̇ = (τ̇l − (D/K)·τ̈l)/K, δ̈ = τ̈l/K. RT-safe.
  static void deflection(const TransmissionConfig& t, double tau, double tau_rate, double tau_accel,
                         double out[3]) noexcept;

  [[nodiscard]] int joint_count() const noexcept { return static_cast<int>(joints_.size()); }
  [[nodiscard]] const ControllerConfig& config() const noexcept { return config_; }
  [[nodiscard]] Drnn& network(int joint) noexcept {
    return networks_[static_cast<std::size_t>(joint)];
  }
  [[nodiscard]] const Drnn& network(int joint) const noexcept {
    return networks_[static_cast<std::size_t>(joint)];
  }

 private:
  // The fault matrix's poisoned training signal (tests/assets/control); not in the daemon's code.
  friend struct test_access::ControllerAccess;

  struct JointState {
    double last_velocity = 0.0;  // measured mode: previous θ̇ for the θ̈ estimate
    double acceleration = 0.0;   // measured mode: filtered θ̈
    bool primed = false;
  };

  ControllerConfig config_;
  ControlMode mode_;
  std::vector<JointControllerConfig> joints_;
  std::vector<Drnn> networks_;
  std::vector<JointState> history_;
  std::vector<double> filter_gain_;  // per joint, of the measured-θ̈ low-pass
  // Per joint, 1/scale of the network's position, velocity and acceleration inputs, and 1/T:
  // the step multiplies by them instead of dividing (the results differ by at most one rounding).
  std::vector<std::array<double, 3>> input_gain_;
  double inverse_period_ = 0.0;
  std::vector<double> inputs_;         // inputs_ scratch, max inputs of any joint
  std::vector<double> training_gain_;  // 1 per joint; ≠ 1 only under ControllerAccess
  DynamicsModel* model_ = nullptr;
  DynamicsModel* link_model_ = nullptr;
  bool shaping_ = false;  // deflection_compensation and some joint flexible
  bool shaped_ = false;   // this step's target was shaped (a link model, a finite reference)
  // computed-torque workspace
  std::vector<double> q_, qd_, qdd_, tau_;
  // deflection-shaping workspace: the link torque at t − T, t, t + T, and the shaped targets
  std::vector<double> tau_minus_, tau_plus_, target_;
  std::vector<double> compliance_;  // 1/K̂ per joint (learned with a link encoder)

  void shape(std::span<const JointReference> reference) noexcept;
};

}  // namespace trocar::control
