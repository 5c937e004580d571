#pragma once
/// @file
/// The compute side of trocar-perf: the analytic floating-point operation count of one joint's
/// control step (PD + DRNN, eqs 14, 23–32), this machine's achievable FLOP rates from small
/// calibrated kernels, and the measured Controller::step time for n joints.

#include <cstdint>

#include "trocar/control/config.hpp"

namespace trocar::perf {

/// Work of one joint in one Controller::step (adaptive mode, learning on), counted from the code
/// of daemon/control (every executed +, −, ×, ÷, √, |·|, max; the finite-checks' sums included).
/// The sigmoid evaluations F(u) and F'(u) (eq 24) are counted apart: they cost an exp each.
struct FlopCount {
  int hidden = 0;
  int inputs = 0;
  double pd = 0;        ///< eq 14 PD, the input scaling and the velocity filter
  double forward = 0;   ///< eqs 23–25 (without F), 29–30 sensitivities
  double learn = 0;     ///< eqs 26–28, 31–32 and the Theorem 1 rate bounds
  double sigmoids = 0;  ///< F and F' evaluations (one exp each)
  /// What eqs 14, 23–32 need without the code's finite-checks, each product shared by a unit or
  /// by all units computed once (a floor under arithmetic(); the bound uses arithmetic()).
  double paper_minimum = 0;
  [[nodiscard]] double arithmetic() const { return pd + forward + learn; }
};

FlopCount count_flops(const control::DrnnConfig& drnn);

/// Achievable rates measured now.
struct MachineRates {
  double scalar_flops = 0;   ///< [FLOP/s] independent scalar multiply-add chains, not vectorised
  double vector_flops = 0;   ///< [FLOP/s] the same, vectorised at the build's ISA
  double sigmoid_per_s = 0;  ///< [1/s] F and F' per unit: the faster of the two below
  double sigmoid_pairwise_per_s = 0;  ///< two units at a time, as Drnn::forward (sigmoid_units)
  double sigmoid_whole_per_s = 0;     ///< one Eigen expression over the 10 units
  const char* isa = "";
};

/// Runs each kernel for about `seconds` (best of a few repeats).
MachineRates measure_rates(double seconds);

/// Measured Controller::step for `joints` joints (the daemon's joint config replicated).
struct StepTiming {
  int joints = 0;
  double median_ns = 0;  ///< per step (tick), median over batches
  double min_ns = 0;
  std::uint64_t steps = 0;
  std::uint64_t allocations = 0;  ///< heap allocations counted during all timed steps
  int tripped = 0;                ///< networks tripped by the end (time_networks(); must be 0)
};

StepTiming time_controller_step(const control::JointControllerConfig& joint, int joints,
                                double seconds);

/// Measured Drnn::forward() then learn() of `joints` networks of config `drnn`, on precomputed
/// inputs and training signals: the networks alone, without the PD law, the controller's own
/// bookkeeping or the loop around it.
StepTiming time_networks(const control::DrnnConfig& drnn, int joints, double seconds);

}  // namespace trocar::perf
