#pragma once
/// @file
/// External measurements of trocar-perf: child processes (bounded: every one is killed after its
/// deadline), cyclictest, ddsperf, the trocard binary's peak RSS, the paper benchmark's speed,
/// and facts about the machine.

#include <optional>
#include <string>
#include <vector>

namespace trocar::perf {

/// A child process started by this tool, stdout captured through a pipe.
struct Child {
  int pid = -1;
  int out_fd = -1;
};

/// Starts argv[0] (a path) with argv, extra environment `env` ("K=V"), stderr to `stderr_path`
/// ("" = /dev/null). @return pid -1 on failure.
Child spawn(const std::vector<std::string>& argv, const std::string& stderr_path = "",
            const std::vector<std::string>& env = {});

struct Finished {
  int exit_code = -1;      ///< exit status, or 128 + signal
  bool timed_out = false;  ///< killed (SIGKILL, this child only) after the deadline
  std::string out;         ///< its stdout
  long maxrss_kib = 0;     ///< peak RSS (wait4's ru_maxrss)
  double wall_s = 0;       ///< from this call to its exit
  double cpu_s = 0;        ///< its user + system CPU time
};

/// Reads the child's stdout to EOF and reaps it; kills it if it outlives `timeout_s`.
Finished finish(const Child& c, double timeout_s);

/// Runs and finishes in one call.
Finished run_process(const std::vector<std::string>& argv, double timeout_s,
                     const std::string& stderr_path = "", const std::vector<std::string>& env = {});

/// cyclictest's wake-up latency histogram (1 µs buckets) summarised.
struct Cyclictest {
  bool ok = false;
  std::string error;
  std::string command;
  double p50_us = 0, p99_us = 0, p999_us = 0, max_us = 0, avg_us = 0;
  long samples = 0;
  long overflows = 0;
};

/// `cyclictest -m -q -t 1 -i <interval> -l <loops> -h <buckets> [-p prio]`.
Cyclictest run_cyclictest(int interval_us, long loops, int priority, bool fifo);

/// Parses cyclictest's histogram output (-h). Exposed for the self test.
Cyclictest parse_cyclictest(const std::string& out);

/// ddsperf ping-pong on loopback (its own domain).
struct DdsPerf {
  bool ok = false;
  std::string error;
  double median_rtt_us = 0, p99_rtt_us = 0, mean_rtt_us = 0;
  long samples = 0;
};
DdsPerf run_ddsperf(const std::string& cyclone_uri, int domain, double seconds);

/// Where a process's resident memory is, from /proc/<pid>/smaps (KiB of Rss per kind of mapping).
/// Under mlockall every mapped page is resident, so this is the whole RSS, split by who maps it.
struct MemorySplit {
  bool ok = false;
  double rss_kib = 0;        ///< sum over all mappings (= smaps_rollup Rss)
  double binary_kib = 0;     ///< the executable's own file mappings (code, rodata, data)
  double libraries_kib = 0;  ///< shared libraries' file mappings (libc, libstdc++, libddsc, ...)
  double thread_stacks_kib = 0;  ///< rw mappings right above a guard page: pthread stacks
  int thread_stacks = 0;
  double arenas_kib = 0;      ///< non-main malloc arenas (64 MiB aligned heaps): the RT
                              ///< thread's heap prefault lands in its own arena
  double main_heap_kib = 0;   ///< [heap]: the main arena (small allocations)
  double main_stack_kib = 0;  ///< [stack]
  double anonymous_kib = 0;   ///< other anonymous mappings: large allocations (mmap'd by malloc
                              ///< before the RT setup: trajectory storage, telemetry ring, DDS)
  double other_kib = 0;       ///< vdso, vvar, ...
};
/// Reads /proc/<pid>/smaps ("self" for this process).
MemorySplit read_memory_split(const std::string& pid);
/// VmRSS of /proc/<pid>/status [KiB], 0 if unreadable.
double read_rss_kib(const std::string& pid);

/// True if a thread of this process may use SCHED_FIFO at `priority` (tried on a scratch thread).
bool fifo_permitted(int priority, std::string& why);

std::optional<std::string> find_executable(const std::string& name,
                                           const std::vector<std::string>& dirs);
std::string self_dir();
std::string machine_description();
std::string load_average();
std::string utc_now();
/// The project's loopback Cyclone DDS config, if found beside the build or the sources.
std::string loopback_cyclone_uri();

}  // namespace trocar::perf
