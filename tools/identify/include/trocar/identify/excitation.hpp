#pragma once
/// @file
/// The excitation `trocarctl identify` runs on one joint: a train of quick, small position steps.

#include <cstdint>
#include <vector>

namespace trocar::identify {

/// A train of rest-to-rest steps about a start position, each a quintic (zero velocity and
/// acceleration at both ends, what the daemon's spline makes of points given without
/// derivatives) followed by a dwell. A step of `rise_s` has its spectrum up to about 1/rise_s:
/// 22 ms reaches a 50 Hz locked-rotor mode, and each dwell lets the link ring out where the
/// motor-side data shows it. The train goes alternately to start + a and start − a, each a drawn
/// in [0.5, 1]·amplitude (seeded), so that no frequency of the train is a harmonic of the dwell
/// alone. A move spans up to 2·amplitude: peak acceleration 11.5·amplitude/rise² (0.02 rad in
/// 22 ms: 477 rad/s², inside the shipped 500), peak velocity 3.75·amplitude/rise.
struct StepExcitationConfig {
  double amplitude = 0.02;  ///< largest excursion from the start [rad]
  double rise_s = 0.022;    ///< duration of each step's move [s]
  double dwell_s = 0.228;   ///< rest after each move [s]
  int steps = 32;           ///< moves in the train
  double lead_s = 0.5;      ///< rest at the start before the first move [s]
  std::uint64_t seed = 1;   ///< amplitude sequence
};

/// One point of the excitation: a rest position at a time.
struct RestPoint {
  double time_s;
  double position;
};

/// The train's rest points (start, then each move's end), from `start` at t = 0.
/// @throws std::invalid_argument on a non-finite or non-positive duration or amplitude.
std::vector<RestPoint> step_excitation(double start, const StepExcitationConfig& config);

/// The train's position at time t (the quintic between rest points; held after the last).
double excitation_position(const std::vector<RestPoint>& points, double t) noexcept;

}  // namespace trocar::identify
