#pragma once
/// @file
/// The paper's comparison as a daemon client: the square and sawtooth references of section 4 on
/// the end-effector joints 10 and 11 turned into joint trajectories, sent to a running control
/// loop, and the tracking error measured from its telemetry.
///
/// Used by the main job (trocar-demo: the daemon in-process on the sim backend), by trocarctl
/// (the same trajectories over DDS) and by the daemon's integration tests.

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "trocar/reference/reference.hpp"
#include "trocar/runtime/service.hpp"
#include "trocar/tick/tick_record.hpp"
#include "trocar/trajectory/trajectory.hpp"

namespace trocar::scenario {

/// One reference run of the comparison.
struct PaperRunSpec {
  reference::ReferenceConfig reference;  ///< shape, variant, amplitude, period, prefilter
  int periods = 6;                       ///< reference periods sent
  double point_spacing_s = 0.005;        ///< spacing of the trajectory points
  double approach_s = 1.0;               ///< time from the current state to the first point
  std::vector<std::string> joints{"joint_10", "joint_11"};
};

/// The reference as a trajectory: point k at approach_s + k·spacing with the reference's
/// position, velocity and acceleration (quintic interpolation between points). Joint i's
/// reference lags by i/4 of a period (joint 11 phase-shifted, as in the benchmark).
trajectory::JointTrajectory make_trajectory(const PaperRunSpec& spec, double control_period_s);

/// Tracking error of one joint over a run: the motor side (θd − θm, what the encoder behind the
/// gearbox sees) and, where the telemetry carries one, the link side (θd − θl, the instrument).
struct JointResult {
  std::string joint;
  double rmse = 0.0;         ///< motor side, whole reference part (after the approach)
  double rmse_steady = 0.0;  ///< motor side, last two periods
  double max_abs_error = 0.0;
  double peak_torque = 0.0;
  double peak_nn_torque = 0.0;
  std::uint64_t samples = 0;
  /// Link side over the ticks whose link position was known (NaN when none was).
  double link_rmse = std::numeric_limits<double>::quiet_NaN();
  double link_rmse_steady = std::numeric_limits<double>::quiet_NaN();
  std::uint64_t link_samples = 0;
  /// kEstimated if any of those ticks had only an estimate, else kMeasured (kNone: none known).
  tick::LinkSource link_source = tick::LinkSource::kNone;
  double max_abs_w3 = 0.0;  ///< max |ω(3)| of the joint's network over the run
};

/// Accumulates one joint's motor- and link-side errors tick by tick into a JointResult.
class JointErrorAccumulator {
 public:
  /// One tick: e = θd − θm; link_error = θd − θl, used only when source ≠ kNone.
  void add(double error, tick::LinkSource source, double link_error, bool steady) noexcept;
  /// Writes rmse, rmse_steady, samples and the link figures into r (the rest is untouched).
  void finish(JointResult& r) const;

 private:
  double sum_ = 0.0, sum_steady_ = 0.0, link_sum_ = 0.0, link_sum_steady_ = 0.0;
  std::uint64_t n_ = 0, n_steady_ = 0, link_n_ = 0, link_n_steady_ = 0;
  tick::LinkSource source_ = tick::LinkSource::kNone;
};

/// Result of one run.
struct RunResult {
  std::string reference;  ///< "sawtooth", …
  std::string variant;    ///< "raw" | "smoothed"
  std::string mode;       ///< the daemon's mode during the run
  std::string outcome;    ///< "succeeded", or the outcome text
  bool succeeded = false;
  std::vector<JointResult> joints;
  /// Tool tip [mm]: the Table 1 chain's tip at the link-side angles against its tip at the
  /// desired ones (plant::ToolTip), RMS over the reference part, over its last two periods, and
  /// max; NaN where not computed (no link position known, or a client without the kinematics).
  double tip_rmse_mm = std::numeric_limits<double>::quiet_NaN();
  double tip_rmse_steady_mm = std::numeric_limits<double>::quiet_NaN();
  double tip_max_mm = std::numeric_limits<double>::quiet_NaN();
};

/// Runs a list of references one after the other on a live loop: enables the arm, sends each
/// trajectory when the previous one ended, measures, and asks the service to stop at the end.
/// Runs on the service thread (a ServiceClient).
class PaperRunClient : public runtime::ServiceClient {
 public:
  explicit PaperRunClient(std::vector<PaperRunSpec> runs, double timeout_s = 120.0);

  void on_start(runtime::ControlLoop& loop) override;
  bool poll(runtime::ControlLoop& loop) override;
  void on_telemetry(const runtime::TelemetryRecord& record) override;
  void on_outcome(runtime::ControlLoop& loop, const trajectory::Outcome& outcome) override;
  void on_reply(const safety::CommandReply& reply) override;

  [[nodiscard]] const std::vector<RunResult>& results() const noexcept { return results_; }
  /// Empty when everything ran; else why the client gave up.
  [[nodiscard]] const std::string& error() const noexcept { return error_; }

 private:
  enum class Phase { kEnabling, kSending, kRunning, kDone };
  void start_next(runtime::ControlLoop& loop);
  void finish_run(const std::string& outcome, bool ok);

  std::vector<PaperRunSpec> runs_;
  double timeout_s_;
  std::size_t current_ = 0;
  Phase phase_ = Phase::kEnabling;
  std::uint64_t enable_sequence_ = 0;
  std::uint64_t trajectory_id_ = 0;
  std::int64_t start_ns_ = 0;       // CLOCK_MONOTONIC of the trajectory's time 0
  double reference_start_s_ = 0.0;  // time_from_start of the first reference point
  double reference_end_s_ = 0.0;
  double steady_from_s_ = 0.0;
  std::int64_t deadline_ns_ = 0;
  std::vector<JointErrorAccumulator> errors_;
  std::vector<JointResult> acc_;
  std::vector<int> columns_;  // loop joint index of each spec joint
  std::string mode_;
  std::vector<RunResult> results_;
  std::string error_;
};

/// Markdown table of results beside the paper's Table 2: per joint the motor side, the link side
/// (where known; "(est.)" when estimated) and the run's tool tip, side by side.
std::string format_results(const std::vector<RunResult>& results);

}  // namespace trocar::scenario
