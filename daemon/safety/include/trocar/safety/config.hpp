#pragma once
/// @file
/// Configuration of the safety supervisor (plain structs with defaults). All timing is in control
/// cycles: the supervisor has no clock (at 1 kHz, 100 cycles = 0.1 s).

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "trocar/base/config_error.hpp"
#include "trocar/control/config.hpp"

namespace trocar::safety {

/// One joint's safety limits.
struct JointSafetyConfig {
  std::string name;
  double min_position = -3.0;  ///< hard limit [rad] (or [m]): outside it is a fault.
  double max_position = 3.0;   ///< hard limit [rad] (or [m]).
  double max_torque = 10.0;    ///< |torque| clamp applied last [N·m] (or [N]).
  /// |desired − measured| above this for longer than following_error_timeout_cycles is a fault.
  double following_error_window = 0.2;
  /// K of the joint's transmission [N·m/rad] (joints[].transmission.stiffness); 0: rigid, the
  /// motor is the link. The link-consistency check expects a deflection of τ/K.
  double stiffness = 0.0;
  /// |ω3| at which the supervisor warns that the network's output weights are held by their bound
  /// (drnn.output_weight_limit, else 1: Theorem 1's premise |ω3| < 1). 0: no check.
  double output_weight_bound = 0.0;
};

/// The supervisor of n joints.
struct SupervisorConfig {
  std::vector<JointSafetyConfig> joints;
  std::uint32_t following_error_timeout_cycles = 100;  ///< cycles beyond the window → fault.
  std::uint32_t max_feedback_age_cycles =
      3;  ///< sample age (or failed reads in a row) above → fault.
  std::uint32_t max_consecutive_overruns = 10;  ///< this many overruns in a row → fault.
  std::uint32_t enable_timeout_cycles = 1000;   ///< drives must be enabled within → else fault.
  std::uint32_t quick_stop_cycles =
      500;  ///< e-stop: drives' quick stop this long, then torque off.
  std::uint32_t fault_reset_cycles = 10;  ///< reset: fault-reset request held this long.
  /// Mode switch with torque on: the torque difference at the switch decays to 0 over this many
  /// cycles (bumpless transfer). At least 1.
  std::uint32_t mode_blend_cycles = 200;
  bool nn_guard_is_fault = false;  ///< a tripped network: warning (false) or fault (true).
  /// Motor vs link encoder (joints whose feedback has a link position): the measured deflection
  /// θm − θl may differ from the one the link torque explains (τ/K) by at most this [rad]...
  double link_consistency_tolerance = 0.05;
  /// ...for at most this many cycles in a row; longer is a fault (an encoder offset or slip, a
  /// broken transmission).
  std::uint32_t link_consistency_cycles = 100;
  control::ControlMode initial_mode = control::ControlMode::kAdaptive;
  std::size_t event_capacity = 256;  ///< supervisor event ring (power of two).
};

/// Checks the config. @throws base::ConfigError naming the key path and the value, e.g.
/// "safety.joints[1].max_torque: 0 must be > 0".
void validate(const SupervisorConfig& config, const std::string& path = "safety");

}  // namespace trocar::safety
