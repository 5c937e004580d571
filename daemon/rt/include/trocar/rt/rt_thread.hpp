#pragma once
/// @file
/// Setup helpers for the control thread: SCHED_FIFO on the calling thread only (never
/// process-wide, so DDS and logging threads do not inherit it), CPU affinity, mlockall and
/// stack/heap prefault.
///
/// Each helper reports whether the system permitted it and never throws: the daemon says once at
/// start what was not permitted (describe()) and goes on. They are lifecycle calls, made on the
/// control thread before its loop starts; they are not RT-safe (system calls, prefault_heap()
/// allocates).

#include <cstddef>
#include <span>
#include <string>
#include <vector>

namespace trocar::rt {

/// Outcome of one setup helper.
struct RtResult {
  bool permitted = false;  ///< the setting is in effect.
  int error = 0;           ///< errno (or the pthread error) when not permitted, else 0.
  bool skipped = false;    ///< not attempted (disabled in the config).
};

/// SCHED_FIFO with `priority` (1–99) on the calling thread only. Invalid priorities are refused
/// with EINVAL before any system call.
RtResult set_fifo_priority(int priority) noexcept;

/// Back to SCHED_OTHER on the calling thread (e.g. for a controlled stop).
RtResult set_normal_scheduling() noexcept;

/// Pins the calling thread to `cpus` (indices as in /proc/cpuinfo). An empty list, negative or
/// too large indices are refused with EINVAL.
RtResult set_cpu_affinity(std::span<const int> cpus) noexcept;

/// mlockall(MCL_CURRENT | MCL_FUTURE): no page faults from swapped-out pages. Process-wide by
/// nature.
RtResult lock_memory() noexcept;

/// Touches `bytes` of the calling thread's stack so its pages are resident before the loop
/// starts. Refused with ERANGE when `bytes` exceeds half of the thread's stack.
RtResult prefault_stack(std::size_t bytes) noexcept;

/// Keeps freed heap memory in the process (mallopt: no trimming, no mmap for large blocks), then
/// allocates, touches and frees `bytes` so later allocations are served from resident pages.
/// Process-wide malloc tuning by nature.
RtResult prefault_heap(std::size_t bytes) noexcept;

/// Sets the stack size of every thread the process creates from now on (glibc's process-wide
/// default thread attributes; threads started before the call keep theirs). Under mlockall a
/// thread's whole stack is resident and locked, so glibc's default of RLIMIT_STACK (8 MiB) costs
/// 8 MiB of RAM per thread; call this before creating any thread (the RT thread, DDS's threads).
/// Refused with EINVAL below PTHREAD_STACK_MIN. Lifecycle call, process-wide by nature.
RtResult set_default_thread_stack(std::size_t bytes) noexcept;

/// Scheduling policy (SCHED_OTHER, SCHED_FIFO, …) and priority of the calling thread.
int current_policy() noexcept;
int current_priority() noexcept;

/// What the control thread asks for.
struct RtThreadConfig {
  bool fifo = true;         ///< request SCHED_FIFO.
  int priority = 80;        ///< SCHED_FIFO priority, 1–99.
  std::vector<int> cpus;    ///< CPU affinity; empty: no pinning.
  bool lock_memory = true;  ///< mlockall.
  std::size_t stack_prefault_bytes = 256 * 1024;
  /// The RT thread allocates nothing once its loop runs (trocar-perf's allocations-per-tick rows
  /// are 0): every buffer it touches is preallocated and touched before it starts and locked by
  /// mlockall(MCL_CURRENT). Its heap prefault lands in its own malloc arena, so it only covers an
  /// allocation the RT thread should never make; 1 MiB of headroom (it was 16 MiB, 16 MiB of RSS).
  std::size_t heap_prefault_bytes = 1024 * 1024;
};

/// Stack size for the process's threads under `config` (set_default_thread_stack): 1 MiB, or
/// twice stack_prefault_bytes if that is more (prefault_stack() touches at most half a stack).
/// Measured high-water marks with memory unlocked (trocard + DDS under trocar-dds-bench,
/// 2026-12-12): RT thread 268 KiB (its 256 KiB prefault plus frames), Cyclone DDS threads 8–20 KiB,
/// so 1 MiB is 4× the RT thread's and 50× Cyclone's (musl's default is 128 KiB).
std::size_t thread_stack_bytes(const RtThreadConfig& config) noexcept;

/// Checks the config. @throws base::ConfigError naming the key path and value, e.g.
/// "rt.priority: 120 must be in [1, 99]".
void validate(const RtThreadConfig& config, const std::string& path = "rt");

/// What apply() obtained; skipped entries were not requested.
struct RtSetupReport {
  /// False until apply() filled the report: a default report says nothing about the thread.
  bool applied = false;
  RtResult fifo;
  RtResult affinity;
  RtResult memory_lock;
  RtResult stack_prefault;
  RtResult heap_prefault;
  /// Read back from the thread after apply() set it up (what is in effect, not what was asked).
  int policy = -1;    ///< SCHED_OTHER, SCHED_FIFO, …; -1 if it could not be read.
  int priority = -1;  ///< its priority; -1 if it could not be read.
  int cpu_count = 0;  ///< CPUs in its affinity mask; 0 if it could not be read.
  /// True when everything requested is in effect.
  [[nodiscard]] bool all_permitted() const noexcept;
};

/// Applies `config` to the calling thread (call it on the control thread). Never throws.
RtSetupReport apply(const RtThreadConfig& config) noexcept;

/// One line naming what was not permitted and why, then what was read back from the thread, e.g.
/// "SCHED_FIFO 80 not permitted (Operation not permitted); mlockall not permitted (...); in
/// effect: SCHED_OTHER on 2 CPUs"; "all RT settings in effect: SCHED_FIFO 80 on 1 CPU"
/// otherwise. A report apply() has not filled yet: "RT settings not yet known (...)", never a
/// default read as a refusal. Non-RT (allocates).
std::string describe(const RtSetupReport& report, const RtThreadConfig& config);

}  // namespace trocar::rt
