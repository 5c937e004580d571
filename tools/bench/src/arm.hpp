#pragma once
/// @file
/// `trocar-bench arm`: the whole arm in simulated time (trocar::scenario::run_arm) — the paper's
/// references on the end effector while the positioning joints move — adaptive against PD, per
/// joint and at the tool tip.

#include <string>

namespace trocar::bench {

struct ArmOptions {
  std::string config_file;  ///< daemon config; empty: the shipped trocard-sim-arm.yaml
  std::string reference = "all";
  int periods = 6;            ///< PD run length in reference periods
  int adaptive_periods = 20;  ///< adaptive run length (learning time before the last two)
  unsigned jobs = 2;
  /// Scale of the positioning motions (1: scenario::default_positioning(); 0: the positioning
  /// joints hold, which isolates what their motion costs the end effector).
  double positioning_scale = 1.0;
  bool gains = false;  ///< print the home-pose inertias and the gains they give, then exit
};

/// Runs the benchmark and prints its Markdown tables. @return the process exit code.
int run_arm_bench(const ArmOptions& options);

}  // namespace trocar::bench
