#pragma once
/// @file
/// Configuration of the per-joint adaptive controller (plain structs with defaults).
///
/// Loading from YAML lives in the daemon's config component; this library only validates, so a
/// controller can never be built from a configuration that violates Theorem 1.

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "trocar/base/config_error.hpp"

namespace trocar::control {

/// Which signals feed the network (section 3.2, eq 23).
enum class NetworkInputs {
  /// [θd, θ̇d, θ̈d]/scale + bias: feedback-error learning on the desired trajectory (Kawato). Stable
  /// when the error dynamics are strictly positive real (kd² > J·kp), and noise-free.
  kDesired,
  /// [θ, θ̇, θ̈]/scale + bias: the paper's literal inputs. θ̈ is differentiated from the measured
  /// velocity (first-order filtered); on a quantised encoder this is mostly noise.
  kMeasured,
};

/// Which law produces the joint torque.
enum class ControlMode {
  kPd,              ///< eq 14 without N: U = kp·e + kd·ė.
  kAdaptive,        ///< eq 14: U = N + kp·e + kd·ė, N learned online (eqs 23–32).
  kComputedTorque,  ///< eqs 2–3 against a DynamicsModel (the ideal-model baseline).
};

/// The diagonal recurrent network of one joint (eqs 23–32).
struct DrnnConfig {
  int hidden = 10;  ///< h, number of recurrent hidden units.
  NetworkInputs inputs = NetworkInputs::kDesired;
  double position_scale = 1.0;       ///< rad (or m) that maps to input 1.0.
  double velocity_scale = 2.0;       ///< rad/s that maps to input 1.0.
  double acceleration_scale = 20.0;  ///< rad/s² that maps to input 1.0.
  bool bias_input = true;            ///< append a constant 1 input (lets N learn gravity/offset).
  /// Measured mode only: cut-off of the first-order filter on the differentiated velocity [Hz].
  double acceleration_filter_hz = 50.0;
  double delta1 = 0.02;  ///< learning rate of ω(1) (input → hidden); capped online (Lemma 1).
  double delta2 = 0.02;  ///< learning rate of ω(2) (self-feedback); capped online (Lemma 1).
  double delta3 = 0.15;  ///< learning rate of ω(3) (hidden → output); must be < 2/h (eq 38).
  double rate_safety = 0.9;  ///< effective δ1, δ2 ≤ rate_safety × their Lemma 1 bound; in (0,1).
  double output_limit = 10.0;         ///< |N| clamp [N·m]: the network can never command more.
  double init_input_weight = 1.0;     ///< ω(1) initialised uniform in ±this.
  double init_feedback_weight = 0.5;  ///< ω(2) initialised uniform in ±this.
  double init_output_weight = 0.0;    ///< ω(3) initialised uniform in ±this (0: N starts silent).
  /// |ω(3)_j| ≤ this after every update (projection onto the box), so Theorem 1's premise
  /// |ω3| < 1 holds online when it is below 1. 0: no bound (the paper's law).
  double output_weight_limit = 0.0;
  std::uint64_t seed = 1;  ///< seed of the initial weights (deterministic).
};

/// The compliant transmission of a flexible joint (Spong, eqs 6–9): the link feels
/// K·(θm − θ) + D·(θ̇m − θ̇). Used by deflection shaping (ControllerConfig::deflection_compensation)
/// to put the motor where the link must be plus the deflection that carries the link's torque.
struct TransmissionConfig {
  bool flexible = false;   ///< false: rigid (the motor angle is the link angle; no shaping)
  double stiffness = 0.0;  ///< K [N·m/rad]; must be finite and > 0 on a flexible joint
  double damping = 0.0;    ///< D [N·m·s/rad]; finite and >= 0
  /// With a link-side encoder (JointMeasurement::has_link_position): normalised-LMS rate in
  /// [0, 1) of the online compliance 1/K̂ of deflection shaping, from the link error against the
  /// predicted link torque; 0: K̂ stays `stiffness`. The PD stays on the motor (collocated).
  double compliance_rate = 0.0;
};

/// One joint's control law parameters.
struct JointControllerConfig {
  std::string name;
  double kp = 90.0;   ///< proportional gain [N·m/rad].
  double kd = 10.0;   ///< derivative gain [N·m·s/rad].
  double kw = 400.0;  ///< computed-torque position gain (eq 3) [1/s²].
  double kv = 40.0;   ///< computed-torque velocity gain (eq 3) [1/s].
  DrnnConfig drnn;
  TransmissionConfig transmission;
  /// What the drive can deliver [N·m] (anti-windup, ControllerConfig::anti_windup); 0: unknown,
  /// only the network's own output_limit is respected.
  double torque_limit = 0.0;
};

/// A controller for n joints.
struct ControllerConfig {
  double period_s = 0.001;  ///< control period; used by the measured-acceleration estimate.
  ControlMode mode = ControlMode::kAdaptive;
  bool learning = true;  ///< online learning on at start (adaptive mode).
  /// Deflection shaping: on flexible joints the motor-side target is θd plus the deflection that
  /// carries the predicted link torque (from the link model, Controller::set_link_model), with
  /// consistent velocity and acceleration, so the link (the instrument) follows θd. false: the
  /// paper's law, the motor follows θd.
  bool deflection_compensation = false;
  /// The reference's velocity is the mean over the last tick and its acceleration the mean over
  /// the coming tick (reference_timing `sampled`); jerk and snap are instantaneous. Deflection
  /// shaping then evaluates the link torque at the tick's instant and hands δ̇, δ̈ over in the
  /// same sampled sense, so the PD compares like with like.
  bool sampled_reference = false;
  /// Learning that does not wind up: the network is trained on the part of the PD torque the
  /// drive could deliver (clamp(N + ε, ±torque_limit) − N) and not at all in the direction that
  /// pushes its output further past output_limit. false: the paper's law, ε is the PD torque.
  bool anti_windup = false;
  std::vector<JointControllerConfig> joints;
};

/// trocar's one configuration error: what() names the key path, the value and why.

/// Checks one network configuration; `path` prefixes the key names in the message.
/// @throws base::ConfigError on the first violation, e.g. "drnn.delta3: 0.2 must be < 2/h = 0.2 (h
/// = 10)".
void validate(const DrnnConfig& config, const std::string& path = "drnn");

/// Checks a whole controller configuration (joint names unique and non-empty, gains positive,
/// every network valid).
/// @throws base::ConfigError naming the key path and value.
void validate(const ControllerConfig& config, const std::string& path = "controller");

/// Number of network inputs (3 signals, plus one when the bias input is on).
int input_count(const DrnnConfig& config) noexcept;

const char* to_string(ControlMode mode) noexcept;
const char* to_string(NetworkInputs inputs) noexcept;
/// Parses "pd" | "adaptive" | "computed_torque". @return false if unknown.
bool parse(const std::string& text, ControlMode& out) noexcept;
/// Parses "desired" | "measured". @return false if unknown.
bool parse(const std::string& text, NetworkInputs& out) noexcept;

}  // namespace trocar::control
