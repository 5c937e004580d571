#pragma once
/// @file
/// When a test console samples its hand and writes each sample (`trocarctl servo`): a nominal
/// rate, jitter of the sampling instant (uniform ± or gaussian), seeded drops (the sample is
/// numbered but never written, as a lost datagram) and bursts (a stalled console that then writes
/// N samples back-to-back). The whole plan is made up front, so a run is reproducible by seed.

#include <cstdint>
#include <string>
#include <vector>

namespace trocar::ctl {

enum class JitterKind { kUniform, kGaussian };

/// The least time between two sampling instants [s] (jitter never orders two samples on one
/// instant).
inline constexpr double kMinSpacingS = 10e-6;

struct ScheduleConfig {
  double rate_hz = 500.0;
  double duration_s = 3.0;
  /// Uniform: the sampling instant is nominal + U(−jitter_s, +jitter_s); gaussian: + N(0, jitter_s)
  /// clamped to ±3σ. Either way the instants stay ordered (an early one waits for the one before).
  double jitter_s = 0.0;
  JitterKind jitter = JitterKind::kUniform;
  /// Fraction of samples dropped (numbered, never written), in [0, 0.5]. The first sample (the
  /// clutch, which the daemon compares with its setpoint) is never dropped.
  double drop = 0.0;
  /// Every burst_every_s, burst_count samples are held back and written back-to-back at the
  /// instant of the last of them (their stamps stay their sampling instants). 0: no bursts.
  int burst_count = 0;
  double burst_every_s = 0.0;
  std::uint64_t seed = 1;
};

/// "N@M": N samples back-to-back every M ms (e.g. "5@200"). @throws CtlError(kExitUsage).
void parse_burst(const std::string& text, ScheduleConfig& config);

/// Checks a ScheduleConfig. @throws CtlError(kExitUsage) naming the option, its value and why.
void validate(const ScheduleConfig& config);

/// One sample of the plan.
struct PlannedSample {
  std::uint64_t sequence = 0;  ///< > 0, +1 per sample (dropped ones included)
  double sample_s = 0;   ///< sampling instant after the stream's start (its stamp), increasing
  double send_s = 0;     ///< when it is written (≥ sample_s; non-decreasing)
  bool dropped = false;  ///< numbered but never written
  bool burst = false;    ///< held back and written in a burst
};

/// The plan of a whole stream. @throws CtlError(kExitUsage) on an invalid config.
[[nodiscard]] std::vector<PlannedSample> plan_stream(const ScheduleConfig& config);

}  // namespace trocar::ctl
