#pragma once
/// @file
/// The paper's comparison over DDS (`trocarctl run-paper`, the main job): against a running
/// trocard, enable; for each mode set it, send the smoothed sawtooth and square references
/// (trocar::scenario::make_trajectory, 6 periods, trocar::reference defaults) on joint_10/joint_11,
/// record the telemetry, compute the RMSE (whole reference part and last two periods) per joint on
/// the motor side and, where the telemetry carries a link-side position, on the link side, and the
/// tool-tip error of the run (plant::ToolTip at the link-side angles against the desired ones);
/// write CSV and PNG per run; disable.

#include <string>
#include <vector>

#include "trocar/ctl/client.hpp"
#include "trocar/scenario/paper_run.hpp"

namespace trocar::ctl {

struct PaperOptions {
  std::vector<std::string> modes{"pd", "adaptive"};
  std::vector<std::string> references{"sawtooth", "square"};
  int periods = 6;
  std::string out_dir = "paper-run";  ///< CSV and PNG per run; empty: none written
  bool plots = true;
  bool reliable = false;  ///< record from the daemon's reliable telemetry stream
  /// Plant YAML whose Table 1 chain and instrument length give the tool tip (the joints the
  /// daemon does not run at its scenario's hold pose); empty: the built-in laparoscopic arm, as
  /// trocard's sim backend with hal.sim.plant_file empty.
  std::string plant_file;
};

/// Spacing of trajectory points [s] (a multiple of dt, at least 5 ms) so that a reference of
/// `duration_s` fits in one JointTrajectory sample (kMaxPoints).
[[nodiscard]] double point_spacing(double duration_s, double dt);

/// Runs the comparison. @return the results (one per run); throws CtlError on failure.
std::vector<scenario::RunResult> run_paper(Client& client, const PaperOptions& options);

}  // namespace trocar::ctl
