#pragma once
/// @file
/// Stiffness (and damping) of one flexible joint from what its drive measured while it moved.

#include <cstddef>
#include <string>
#include <vector>

namespace trocar::identify {

/// Data of one joint, one sample per control period within each stretch.
struct JointRecording {
  double period_s = 0.001;
  /// Where a new stretch starts: sample k does not follow k − 1 by one period (a missed tick:
  /// physics the recording did not see). Increasing, inside (0, size); empty: one stretch.
  std::vector<std::size_t> breaks;
  /// Samples that were not measured but filled in: a missed control period, over which the drive
  /// held its torque (what it reports after) while its position was interpolated. The physics
  /// stays continuous, so the link simulation runs through; the fit leaves out the rows within
  /// fill_guard_s of each. Increasing.
  std::vector<std::size_t> filled;
  /// Motor-side position θm at each sample instant [rad].
  std::vector<double> motor_position;
  /// Torque the drive applied over [k, k+1) (zero-order hold) [N·m]: the drive's actual torque
  /// reported at sample k+1, not the command.
  std::vector<double> torque;
  /// Link-side position θl at each sample [rad]; empty: motor sensing only.
  std::vector<double> link_position;
};

/// Options of the fit.
struct StiffnessOptions {
  /// Zero-phase low-pass applied alike to every signal before differentiating [Hz]: above the
  /// modes of interest, below where the encoder's quantisation dominates the acceleration.
  double filter_hz = 150.0;
  /// Velocity scale of the Coulomb friction's smooth sign tanh(θ̇/v0) [rad/s].
  double coulomb_velocity = 0.01;
  /// Left out at each end of every stretch: the filter's edges [s].
  double edge_s = 0.05;
  /// Left out on either side of a filled sample: the filter's response to the interpolation's
  /// error, a few milliseconds at 150 Hz [s].
  double fill_guard_s = 0.005;
  /// Motor sensing only: left out at the start of every stretch, where the simulated link's
  /// start (at the static deflection, the motor's speed) is still ringing out [s].
  double settle_s = 0.5;
  /// The data is also fitted in this many consecutive parts; the spread of their estimates is
  /// the reported uncertainty.
  int parts = 4;
  /// Link-side inertia about the joint axis from the instrument's model [kg·m²]; 0: unknown.
  /// With a link encoder and this, K = Jl·ω_l² from the link's own mode ω_l, which a drive whose
  /// friction dwarfs the link's torque (a light instrument behind a soft cable) cannot weigh by
  /// its torque.
  double link_inertia = 0.0;
  /// Motor sensing only: the two-mass model must explain at least this fraction of what a rigid
  /// joint leaves unexplained, or the data shows no transmission mode and K is not determined.
  double min_mode_gain = 0.3;
};

/// The two-mass model fitted (Spong, eqs 6–9):
///   motor: Jm·θ̈m + Bm·θ̇m + Fm·tanh(θ̇m/v0) + b + K·(θm − θl) + D·(θ̇m − θ̇l) = τ
///   link:  Jl·θ̈l + Gl + Fl·tanh(θ̇l/v0) = K·(θm − θl) + D·(θ̇m − θ̇l)
/// With a link encoder θl is measured and the motor equation is linear in its parameters. With
/// motor sensing only the link is simulated from the measured motor motion for candidate
/// (K/Jl, D/Jl, Gl/Jl, Fl/Jl), the motor equation then solved for the rest, and the candidate
/// that explains the measured torque best is kept.
struct StiffnessEstimate {
  double stiffness = 0.0;        ///< K [N·m/rad]
  double stiffness_sigma = 0.0;  ///< standard error of K from the parts' spread [N·m/rad]
  double damping = 0.0;          ///< D [N·m·s/rad]
  double damping_sigma = 0.0;
  double motor_inertia = 0.0;       ///< Jm [kg·m²]
  double link_inertia = 0.0;        ///< Jl [kg·m²] (motor sensing only: K / (K/Jl))
  double locked_rotor_hz = 0.0;     ///< √(K/Jl) / 2π, the link's mode with the rotor held
  double torque_rms = 0.0;          ///< RMS of the fitted torque [N·m]
  double residual_rms = 0.0;        ///< RMS of what the model does not explain [N·m]
  double rigid_residual_rms = 0.0;  ///< the same for a rigid joint (no transmission) [N·m]
  /// With a link encoder: the link's mode √(K/Jl) from the link equation [Hz], and K from the
  /// motor's torque against the deflection (the cross-check when `method` is the link mode).
  double link_mode_hz = 0.0;
  double stiffness_from_torque = 0.0;
  double stiffness_from_torque_sigma = 0.0;
  /// How K was found: "motor side only", "torque vs deflection" or "link mode and model inertia".
  std::string method;
  std::size_t samples = 0;    ///< samples in the fit
  bool link_encoder = false;  ///< θl was measured
};

/// Fits the model to `r`. Not RT-safe (allocates; a few hundred model runs with motor sensing
/// only).
/// @throws std::invalid_argument on a recording too short for the options (at least 2 s beside
///   what edge_s and settle_s leave out of each stretch), sizes that disagree, breaks out of
///   order, non-finite samples or a non-positive period.
/// @throws std::runtime_error when the data cannot determine K: a singular fit (no motion), or,
///   with motor sensing only, no transmission mode in the data (min_mode_gain), which names
///   both residuals and what to do instead.
StiffnessEstimate estimate_stiffness(const JointRecording& r, const StiffnessOptions& options = {});

/// `joints[].transmission` in the daemon's config format, with the estimate and its uncertainty
/// as a comment.
std::string transmission_yaml(const std::string& joint, const StiffnessEstimate& e);

}  // namespace trocar::identify
