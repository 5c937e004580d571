#pragma once
/// @file
/// The whole arm in simulated time: the daemon's control loop on the sim backend (one plant
/// step per tick, no wall clock) follows one trajectory on every configured joint — the paper's
/// references on the end effector (joints 10 and 11) while the positioning joints make a slow,
/// small sinusoidal motion about the hold pose — and the run is measured from the loop's
/// telemetry and the plant's truth: per joint the motor side (θd − θm), on the flexible joints
/// the link side (θd − θl, the plant's link angle), the tool tip (plant::ToolTip) and the
/// passive joints' motion.
///
/// Used by `trocar-bench arm` and the whole-arm tests. Non-RT (allocates).

#include <limits>
#include <string>
#include <vector>

#include "trocar/app/daemon_config.hpp"
#include "trocar/reference/reference.hpp"
#include "trocar/trajectory/trajectory.hpp"

namespace trocar::scenario {

/// The slow positioning motion of one joint: θd = hold + amplitude·sin(2π·frequency·t)·w(t),
/// w a quintic smoothstep over the first `ramp_s` (so position, velocity and acceleration start
/// at the hold pose's rest).
struct PositioningMotion {
  std::string joint;
  double amplitude = 0.0;  ///< [rad] or [m]
  double frequency = 0.2;  ///< [Hz]
};

/// One whole-arm run.
struct ArmRunSpec {
  /// Joint 10's reference; joint 11 lags it by a quarter period (as the paper run).
  reference::ReferenceConfig reference;
  int periods = 6;  ///< reference periods; the last two are the steady window
  double point_spacing_s = 0.005;
  double approach_s = 1.0;  ///< the hold pose held this long before the motion starts
  double ramp_s = 2.0;      ///< fade-in of the positioning motions
  /// Motions of the positioning joints (names of the loop's joints); a joint in neither this
  /// list nor joint_10/joint_11 holds its pose.
  std::vector<PositioningMotion> positioning;
  control::ControlMode mode = control::ControlMode::kAdaptive;
};

/// The default positioning motions of the shipped whole-arm config: 10 mm on the column at
/// 0.2 Hz, 0.1 rad on the SCARA joints at 0.15 / 0.2 Hz, 0.1 rad on the wrist at 0.25–0.3 Hz.
std::vector<PositioningMotion> default_positioning();

/// One joint's figures.
struct ArmJointResult {
  std::string joint;
  double rmse = 0.0;         ///< motor side, whole motion [rad] or [m]
  double rmse_steady = 0.0;  ///< motor side, last two periods
  double max_abs_error = 0.0;
  /// Link side (plant truth) on a flexible joint; NaN on a rigid one (motor = link).
  double link_rmse = std::numeric_limits<double>::quiet_NaN();
  double link_rmse_steady = std::numeric_limits<double>::quiet_NaN();
  double peak_torque = 0.0;  ///< max |commanded torque| [N·m] or [N]
  double max_abs_w3 = 0.0;   ///< max |ω(3)| of its network over the run
  double travel = 0.0;       ///< max − min of θd over the run (what it was asked to move)
};

/// One passive joint's motion (the plant's truth and what its encoder read).
struct PassiveJointResult {
  std::string joint;
  double hold = 0.0;            ///< the brake's hold position [rad]
  double range = 0.0;           ///< max − min of the true angle over the run [rad]
  double measured_range = 0.0;  ///< max − min of the encoder reading [rad]
  double max_deflection = 0.0;  ///< max |θ − hold| [rad]
  double max_read_error = 0.0;  ///< max |encoder − true| [rad] (the encoder's quantisation)
};

struct ArmRunResult {
  std::string mode;
  bool succeeded = false;  ///< the trajectory's outcome was success and no fault was raised
  std::string outcome;     ///< outcome or fault text
  std::vector<ArmJointResult> joints;
  std::vector<PassiveJointResult> passive;
  /// Tool tip [mm]: the Table 1 chain at the actuated joints' link angles against the chain at
  /// the desired ones, passive joints at their hold (plant::ToolTip, as the paper run).
  double tip_rmse_mm = 0.0, tip_rmse_steady_mm = 0.0, tip_max_mm = 0.0;
  /// The true tip (the plant's end frame, every joint at its simulated angle, the passive
  /// joints' brake deflection included) against the desired one: steady RMS and max [mm].
  double true_tip_rmse_steady_mm = 0.0, true_tip_max_mm = 0.0;
  long ticks = 0;
};

/// The trajectory of a run: every loop joint, points `point_spacing_s` apart with position,
/// velocity and acceleration. @throws std::invalid_argument on a motion naming no loop joint.
trajectory::JointTrajectory make_arm_trajectory(const ArmRunSpec& spec,
                                                const std::vector<std::string>& joints,
                                                const std::vector<double>& hold,
                                                double control_period_s);

/// Runs `spec` on `config` (its sim backend; real_time is forced off) in simulated time.
/// @throws std::runtime_error if the config is not a sim config or the trajectory is refused.
ArmRunResult run_arm(const app::DaemonConfig& config, const ArmRunSpec& spec);

}  // namespace trocar::scenario
