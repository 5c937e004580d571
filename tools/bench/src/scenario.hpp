#pragma once
/// @file
/// One benchmark scenario: a reference on the tracked joints, one strategy, the plant, and the
/// metrics of issue 3.

#include <string>
#include <vector>

#include "trocar/control/config.hpp"
#include "trocar/plant/config.hpp"
#include "trocar/reference/reference.hpp"

namespace trocar::bench {

// The references live in trocar::reference (shared with the daemon's demo and tests).
using reference::parse;
using reference::Reference;
using reference::ReferenceConfig;
using reference::ReferenceSample;
using reference::Shape;
using reference::to_string;
using reference::Variant;

/// The paper's laws (motor side) and their deflection-shaped forms (instrument side).
enum class Strategy {
  kPd,
  kPdAdaptiveGains,
  kAdaptive,
  kComputedTorque,
  kAdaptiveDeflection,  ///< adaptive with deflection shaping (link model, configured K)
  /// adaptive_deflection plus a link-side encoder that trains the compliance 1/K̂ online
  kAdaptiveLinkEncoder,
  kComputedTorqueDeflection,  ///< computed torque with deflection shaping
  /// The floor: the plant's own elastic-joint model as exact feedforward (motor target from the
  /// link trajectory, torque Jm·θ̈*d + Fm(θ̇*d) + τl) plus the adaptive strategy's PD.
  kIdealElastic,
};
/// Every strategy, in table order.
inline constexpr Strategy kAllStrategies[] = {Strategy::kPd,
                                              Strategy::kPdAdaptiveGains,
                                              Strategy::kAdaptive,
                                              Strategy::kComputedTorque,
                                              Strategy::kAdaptiveDeflection,
                                              Strategy::kAdaptiveLinkEncoder,
                                              Strategy::kComputedTorqueDeflection,
                                              Strategy::kIdealElastic};
/// Strategies that learn (and get the longer run).
bool learns(Strategy s) noexcept;
const char* to_string(Strategy s) noexcept;
bool parse(const std::string& text, Strategy& out) noexcept;

/// Per-joint metrics.
struct JointMetrics {
  int joint = 0;
  double rmse = 0.0;           ///< motor side (the fed-back angle), whole run [rad]
  double rmse_steady = 0.0;    ///< motor side, last two periods [rad]
  double max_abs_error = 0.0;  ///< motor side, whole run [rad]
  double peak_torque = 0.0;    ///< max |U| applied [N·m]
  double link_rmse = 0.0;      ///< link side (the instrument), whole run [rad]
  double link_rmse_steady = 0.0;
  double link_max_abs_error = 0.0;  ///< link side, whole run [rad]
  long nn_clamped_ticks = 0;        ///< ticks with |N| at output_limit (adaptive)
  long learning_held_ticks = 0;     ///< ticks where anti-windup cut the training signal
  double max_abs_w3 = 0.0;          ///< max over the run of max_j |ω(3)_j| (Theorem 1: < 1)
  double final_stiffness = 0.0;     ///< K̂ of the last step (shaped strategies; 0: none)
};

/// Tool-tip metrics of one scenario: the end frame (the instrument tip, B3 down joint 11's axis)
/// from the forward kinematics of the whole Table 1 chain at the link-side angles, against the
/// same chain at the desired angles.
struct TipMetrics {
  double rmse_mm = 0.0;         ///< whole run [mm]
  double rmse_steady_mm = 0.0;  ///< last two periods [mm]
  double max_mm = 0.0;          ///< whole run [mm]
};

struct ScenarioSpec {
  ReferenceConfig reference;  ///< joint 10's; joint 11 is phase-shifted by a quarter period
  Strategy strategy = Strategy::kPd;
  double duration = 12.0;
  std::uint64_t seed = 1;
  /// Configured transmission stiffness / the plant's (deflection-shaped strategies).
  double stiffness_scale = 1.0;
  /// Anti-windup on the paper's adaptive strategy too (adaptive_deflection always has it).
  bool anti_windup = false;
  /// DrnnConfig::output_weight_limit: `adaptive` (0: none, the paper's law) and, when > 0,
  /// adaptive_deflection (0: kInstrumentW3Limit).
  double w3_limit = 0.0;
};

/// Normalised-LMS rate of the compliance learned from the link encoder (adaptive_link_encoder).
inline constexpr double kComplianceRate = 1e-3;

/// |ω3| bound of adaptive_deflection: just inside Theorem 1's premise |ω3| < 1.
inline constexpr double kInstrumentW3Limit = 0.99;

/// One sampled row of a trace (for --plot).
struct TraceRow {
  double t;
  double ref[2], motor[2], link[2], torque[2];
  double tip_error_mm;
};

struct ScenarioResult {
  ScenarioSpec spec;
  std::vector<JointMetrics> joints;
  std::vector<TraceRow> trace;
  TipMetrics tip;
  int faults = 0;              ///< controller steps that were not kOk (degraded ticks)
  long saturated_ticks = 0;    ///< plant steps where a drive hit its torque limit
  double measured_from = 0.0;  ///< reference time of the first steady (measured) tick [s]
};

/// The controller configuration of a strategy (gains of section 4, the bench's DRNN).
control::ControllerConfig controller_config(Strategy s, const plant::PlantConfig& plant,
                                            std::uint64_t seed, double stiffness_scale = 1.0);

/// Runs one scenario. `trace_every` > 0 records every n-th tick.
ScenarioResult run_scenario(const plant::PlantConfig& plant, const ScenarioSpec& spec,
                            int trace_every);

}  // namespace trocar::bench
