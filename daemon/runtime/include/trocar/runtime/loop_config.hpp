#pragma once
/// @file
/// What the control loop needs to run: its period and RT thread, the controller, the trajectory
/// follower, the supervisor and the telemetry ring. Nothing about backends, DDS or files: the
/// daemon's whole configuration (trocar::app::DaemonConfig) contains this.

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "trocar/control/config.hpp"
#include "trocar/rt/rt_thread.hpp"
#include "trocar/safety/config.hpp"
#include "trocar/stream/stream.hpp"
#include "trocar/trajectory/limits.hpp"

namespace trocar::runtime {

/// How the controller's reference derivatives are timed against a sampled loop.
enum class ReferenceTiming : std::uint8_t {
  /// θ̇d, θ̈d of the trajectory at the tick.
  kInstant = 0,
  /// θ̇d = (θd(k) − θd(k−1))/T, the mean over the last tick — what a backward-difference
  /// (encoder) velocity measures, so ė compares like with like — and θ̈d ≈ θ̈d(k + T/2), the mean
  /// over the coming tick that the zero-order-held torque must produce. Without it ė carries a
  /// bias of (T/2)·θ̈d that feedback-error learning would learn to cancel (docs/BENCHMARKS.md).
  kSampled,
};

const char* to_string(ReferenceTiming timing) noexcept;
bool parse(const std::string& text, ReferenceTiming& out) noexcept;

/// The control loop's configuration (plain struct with defaults).
struct LoopConfig {
  double period_s = 0.001;  ///< control period, 250 µs – 10 ms.
  rt::RtThreadConfig rt;    ///< control thread: SCHED_FIFO, affinity, mlockall, prefault.
  /// Telemetry record every this many ticks (1: every tick).
  std::uint32_t telemetry_decimation = 1;
  /// Capacity of the RT → non-RT telemetry ring (records; power of two). The service thread
  /// drains it every cycle (≈ 1 ms), so 1024 records ride out a service stall of 1 s at 1 kHz
  /// with telemetry_decimation 1 (trocar-dds-bench: 0 dropped) for 1.9 MiB of locked memory
  /// (1976-byte tick::TickRecord); a longer stall drops records, counted in telemetry_dropped.
  /// (4096 would cost 7.7 MiB.)
  std::size_t telemetry_ring = 1024;
  /// Whether the network keeps learning while tracking (adaptive mode).
  bool learning = true;
  ReferenceTiming reference_timing = ReferenceTiming::kSampled;
  /// Length of the timing-statistics windows [s] (the daemon uses its status period, so each
  /// published status carries the window that just ended).
  double stats_window_s = 0.1;

  control::ControllerConfig controller;  ///< one entry per joint, in the loop's order
  trajectory::TrajectoryLimits trajectory;
  safety::SupervisorConfig safety;
  stream::StreamConfig stream;  ///< a console's servo / interpolate stream

  /// Joint names in the loop's order (same in every section).
  [[nodiscard]] std::vector<std::string> joint_names() const;
};

/// Every section's validate() and the loop's own bounds. @throws base::ConfigError (or a
/// section's error type) naming the key and the value.
void validate(const LoopConfig& config);

}  // namespace trocar::runtime
