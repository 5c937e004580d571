#pragma once
/// @file
/// One arm as trocard runs it — runtime::ControlLoop (its RT thread, supervisor, trajectory
/// follower, PD + DRNN) on a HAL — driven by a minimal service side that enables the arm, sends a
/// trajectory and records every telemetry record's wake-up latency and compute time.
///
/// HALs: `sim` (the daemon's own sim backend, runtime::make_bus: the plant is stepped inside
/// write(), so its cost is part of the tick) or `fake` (FakeBus below: n rigid joints, nearly free,
/// for joint counts the sim plant cannot track — it has 8 active joints).

#include <cstdint>
#include <string>
#include <vector>

#include "probes.hpp"
#include "trocar/app/backends.hpp"
#include "trocar/app/daemon_config.hpp"

namespace trocar::perf {

struct ArmOptions {
  std::string arm_id = "arm0";
  int joints = 2;  ///< 2 on `sim` (joints 10–11); 1..12 on `fake`
  /// sim | fake | sim-arm | fake-arm. The arm buses run the second shipped config, the whole
  /// arm (trocard-sim-arm.yaml: 8 joints, deflection shaping on 10–11 with its models): sim-arm
  /// on its sim backend (the 11-body plant inside HAL write), fake-arm on the ideal bus (the
  /// daemon's own tick, the plant left out). `joints` is ignored there.
  std::string bus = "sim";
  double duration_s = 5.0;  ///< tracking time measured
  bool fifo = true;
  int priority = 80;
  bool lock_memory = true;
};

/// The daemon's shipped config with `joints` copies of its first joint (names joint_1..n unless
/// 2 joints on sim), or the whole-arm config on the arm buses; DDS off, the given RT settings.
app::DaemonConfig make_config(const ArmOptions& o);

/// A quintic trajectory for every joint: p = A(1 − cos ωt)/2 from the hold pose, `duration_s`.
/// Defined in arm.cpp; used by both the threaded and the stepped runs.

/// Result of a threaded run (the child process `trocar-perf arm` prints it as key value lines).
struct ArmResult {
  std::uint64_t ticks = 0;           ///< tracking ticks recorded
  std::uint64_t telemetry_lost = 0;  ///< ticks missing from the telemetry (ring drops)
  double wake_p50_us = 0, wake_p99_us = 0, wake_p999_us = 0, wake_max_us = 0;
  double compute_p50_us = 0, compute_p99_us = 0, compute_mean_us = 0;
  double rt_cpu_ns_per_tick = 0;    ///< RT thread's CPU time (schedstat) per tick
  double allocations_per_tick = 0;  ///< process-wide, service side idle in the window
  std::uint64_t overruns = 0;
  std::string rt_report;
  std::string final_state;
  long maxrss_kib = 0;
  // Memory: RSS [KiB] at each stage of the start (what allocates and what locks), and the smaps
  // split while tracking (before stop()).
  double rss_start_kib = 0;        ///< before the config and the loop exist
  double rss_constructed_kib = 0;  ///< ControlLoop built: every preallocation made
  double rss_started_kib = 0;      ///< RT thread running: mlockall and the prefaults done
  MemorySplit split;
  // The preallocations as the config sizes them [bytes].
  double trajectory_bytes = 0;     ///< submission_slots plans of max_points × joints
  double telemetry_bytes = 0;      ///< telemetry_ring × sizeof(TelemetryRecord)
  double heap_prefault_bytes = 0;  ///< rt.heap_prefault_bytes
  double thread_stack_bytes = 0;   ///< rt::thread_stack_bytes (every thread's stack)
  std::string error;               ///< non-empty: the run failed (why)
};

/// Runs the arm with its RT thread for o.duration_s of tracking. Never throws (error set).
ArmResult run_arm(const ArmOptions& o);
void print_arm_result(const ArmResult& r);  // stdout, `key value` lines
/// Parses print_arm_result's output. @return false if it is not one.
bool parse_arm_result(const std::string& text, ArmResult& r);

/// True for the buses that run the whole-arm config.
bool is_arm_bus(const std::string& bus) noexcept;

/// Steps ControlLoop::tick on the calling thread (no RT thread; simulated time), enabled and
/// tracking, and counts the heap allocations and the time of `ticks` ticks.
struct SteppedResult {
  std::uint64_t ticks = 0;
  std::uint64_t allocations = 0;
  double ns_per_tick = 0;  ///< best batch (as the FLOP-rate kernels: the least disturbed)
  double median_ns = 0;    ///< median of batches
  std::string final_state;
  std::string error;
};
SteppedResult step_arm(const ArmOptions& o, std::uint64_t ticks);

}  // namespace trocar::perf
