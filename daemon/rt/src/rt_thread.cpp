#include "trocar/rt/rt_thread.hpp"

#include <malloc.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <climits>
#include <cstdlib>
#include <cstring>

#include "trocar/base/config_error.hpp"

namespace trocar::rt {
namespace {

RtResult ok() noexcept { return RtResult{true, 0, false}; }
RtResult refused(int error) noexcept { return RtResult{false, error, false}; }
RtResult skipped() noexcept { return RtResult{false, 0, true}; }

constexpr std::size_t kStackChunk = 4096;

// Touches `chunks` pages of stack, one frame per page. noinline + volatile keep the compiler from
// folding the frames away.
[[gnu::noinline]] void touch_stack(std::size_t chunks) noexcept {
  volatile unsigned char page[kStackChunk];
  for (std::size_t i = 0; i < kStackChunk; i += 64) page[i] = 0;
  if (chunks > 1) touch_stack(chunks - 1);
  page[0] = page[kStackChunk - 1];
}

std::size_t thread_stack_size() noexcept {
  pthread_attr_t attr;
  if (pthread_getattr_np(pthread_self(), &attr) != 0) return 0;
  std::size_t size = 0;
  if (pthread_attr_getstacksize(&attr, &size) != 0) size = 0;
  pthread_attr_destroy(&attr);
  return size;
}

const char* error_text(int error, char* buffer, std::size_t size) noexcept {
  // GNU strerror_r returns the message (possibly not in buffer).
  return strerror_r(error, buffer, size);
}

}  // namespace

RtResult set_fifo_priority(int priority) noexcept {
  if (priority < sched_get_priority_min(SCHED_FIFO) ||
      priority > sched_get_priority_max(SCHED_FIFO)) {
    return refused(EINVAL);
  }
  sched_param param{};
  param.sched_priority = priority;
  // pthread_setschedparam acts on this thread only (sched_setscheduler(0) would too on Linux, but
  // the pthread call says so explicitly and is portable).
  const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &param);
  return rc == 0 ? ok() : refused(rc);
}

RtResult set_normal_scheduling() noexcept {
  sched_param param{};
  param.sched_priority = 0;
  const int rc = pthread_setschedparam(pthread_self(), SCHED_OTHER, &param);
  return rc == 0 ? ok() : refused(rc);
}

RtResult set_cpu_affinity(std::span<const int> cpus) noexcept {
  if (cpus.empty()) return refused(EINVAL);
  cpu_set_t set;
  CPU_ZERO(&set);
  for (const int cpu : cpus) {
    if (cpu < 0 || cpu >= CPU_SETSIZE) return refused(EINVAL);
    CPU_SET(static_cast<std::size_t>(cpu), &set);
  }
  const int rc = pthread_setaffinity_np(pthread_self(), sizeof(set), &set);
  return rc == 0 ? ok() : refused(rc);
}

RtResult lock_memory() noexcept {
  if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) return ok();
  return refused(errno);
}

RtResult prefault_stack(std::size_t bytes) noexcept {
  const std::size_t stack = thread_stack_size();
  if (stack == 0 || bytes > stack / 2) return refused(ERANGE);
  touch_stack(bytes / kStackChunk + 1);
  return ok();
}

RtResult prefault_heap(std::size_t bytes) noexcept {
  // Without these, free() gives large blocks back to the OS and the next malloc page-faults.
  if (mallopt(M_TRIM_THRESHOLD, -1) == 0) return refused(EINVAL);
  if (mallopt(M_MMAP_MAX, 0) == 0) return refused(EINVAL);
  if (bytes == 0) return ok();
  auto* block = static_cast<volatile unsigned char*>(std::malloc(bytes));
  if (block == nullptr) return refused(ENOMEM);
  const auto page = static_cast<std::size_t>(sysconf(_SC_PAGESIZE));
  for (std::size_t i = 0; i < bytes; i += page) block[i] = 0;
  std::free(const_cast<unsigned char*>(block));
  return ok();
}

RtResult set_default_thread_stack(std::size_t bytes) noexcept {
  if (bytes < static_cast<std::size_t>(PTHREAD_STACK_MIN)) return refused(EINVAL);
  pthread_attr_t attr;
  int rc = pthread_attr_init(&attr);
  if (rc != 0) return refused(rc);
  rc = pthread_attr_setstacksize(&attr, bytes);
  if (rc == 0) rc = pthread_setattr_default_np(&attr);
  pthread_attr_destroy(&attr);
  return rc == 0 ? ok() : refused(rc);
}

std::size_t thread_stack_bytes(const RtThreadConfig& config) noexcept {
#if defined(TROCAR_SANITIZED)
  // Sanitizer builds: instrumented frames (and ASan's fake stacks, TSan's bookkeeping) need far
  // more stack than the 1 MiB measured for the plain build; threads that overflowed it crashed
  // the daemon under TSan. glibc's default (8 MiB) there: memory is not what those builds measure.
  constexpr std::size_t kStack = 8 * 1024 * 1024;
#else
  constexpr std::size_t kStack = 1024 * 1024;
#endif
  return std::max(kStack, 2 * config.stack_prefault_bytes + 2 * kStackChunk);
}

int current_policy() noexcept {
  int policy = 0;
  sched_param param{};
  if (pthread_getschedparam(pthread_self(), &policy, &param) != 0) return -1;
  return policy;
}

int current_priority() noexcept {
  int policy = 0;
  sched_param param{};
  if (pthread_getschedparam(pthread_self(), &policy, &param) != 0) return -1;
  return param.sched_priority;
}

void validate(const RtThreadConfig& config, const std::string& path) {
  if (config.priority < 1 || config.priority > 99) {
    throw base::ConfigError(path + ".priority: " + std::to_string(config.priority) +
                            " must be in [1, 99]");
  }
  const long cpu_count = sysconf(_SC_NPROCESSORS_CONF);
  for (std::size_t i = 0; i < config.cpus.size(); ++i) {
    const int cpu = config.cpus[i];
    if (cpu < 0 || (cpu_count > 0 && cpu >= cpu_count)) {
      throw base::ConfigError(path + ".cpus[" + std::to_string(i) + "]: " + std::to_string(cpu) +
                              " is not a CPU of this machine (0.." + std::to_string(cpu_count - 1) +
                              ")");
    }
    for (std::size_t k = 0; k < i; ++k) {
      if (config.cpus[k] == cpu) {
        throw base::ConfigError(path + ".cpus[" + std::to_string(i) + "]: " + std::to_string(cpu) +
                                " is listed twice");
      }
    }
  }
  constexpr std::size_t kMaxStack = 4 * 1024 * 1024;
  if (config.stack_prefault_bytes > kMaxStack) {
    throw base::ConfigError(
        path + ".stack_prefault_bytes: " + std::to_string(config.stack_prefault_bytes) +
        " must be ≤ " + std::to_string(kMaxStack) + " (half the default 8 MiB thread stack)");
  }
}

bool RtSetupReport::all_permitted() const noexcept {
  for (const RtResult* r : {&fifo, &affinity, &memory_lock, &stack_prefault, &heap_prefault}) {
    if (!r->skipped && !r->permitted) return false;
  }
  return true;
}

RtSetupReport apply(const RtThreadConfig& config) noexcept {
  RtSetupReport report;
  // Memory first: locking after the prefault would also be fine, but locking first makes the
  // prefaulted pages stay.
  report.memory_lock = config.lock_memory ? lock_memory() : skipped();
  report.heap_prefault =
      config.heap_prefault_bytes > 0 ? prefault_heap(config.heap_prefault_bytes) : skipped();
  report.stack_prefault =
      config.stack_prefault_bytes > 0 ? prefault_stack(config.stack_prefault_bytes) : skipped();
  report.affinity = config.cpus.empty() ? skipped() : set_cpu_affinity(config.cpus);
  report.fifo = config.fifo ? set_fifo_priority(config.priority) : skipped();
  // Read back what is in effect: a call that "succeeded" but left another policy (a container's
  // seccomp filter, a later setter) is reported as what it is.
  report.policy = current_policy();
  report.priority = current_priority();
  if (report.fifo.permitted &&
      (report.policy != SCHED_FIFO || report.priority != config.priority)) {
    report.fifo = refused(EPERM);
  }
  cpu_set_t set;
  CPU_ZERO(&set);
  if (pthread_getaffinity_np(pthread_self(), sizeof(set), &set) == 0) {
    report.cpu_count = CPU_COUNT(&set);
    if (report.affinity.permitted) {
      for (const int cpu : config.cpus) {
        if (!CPU_ISSET(static_cast<std::size_t>(cpu), &set)) report.affinity = refused(EINVAL);
      }
    }
  }
  report.applied = true;
  return report;
}

std::string describe(const RtSetupReport& report, const RtThreadConfig& config) {
  if (!report.applied) {
    return "RT settings not yet known (the control thread has not applied them yet)";
  }
  std::string text;
  char buffer[128];
  auto add = [&](const RtResult& r, const std::string& what) {
    if (r.skipped || r.permitted) return;
    if (!text.empty()) text += "; ";
    // An error of 0 would print "Success": say that no reason was given instead.
    text += what + " not permitted (" +
            (r.error != 0 ? std::string(error_text(r.error, buffer, sizeof(buffer)))
                          : std::string("no reason reported")) +
            ")";
  };
  add(report.fifo, "SCHED_FIFO " + std::to_string(config.priority));
  add(report.affinity, "CPU affinity");
  add(report.memory_lock, "mlockall");
  add(report.stack_prefault,
      "stack prefault of " + std::to_string(config.stack_prefault_bytes) + " bytes");
  add(report.heap_prefault, "heap prefault");
  std::string effect;
  if (report.policy == SCHED_FIFO) {
    effect = "SCHED_FIFO " + std::to_string(report.priority);
  } else if (report.policy == SCHED_OTHER) {
    effect = "SCHED_OTHER";
  } else if (report.policy >= 0) {
    effect =
        "policy " + std::to_string(report.policy) + " priority " + std::to_string(report.priority);
  } else {
    effect = "scheduling unreadable";
  }
  if (report.cpu_count > 0) {
    effect +=
        " on " + std::to_string(report.cpu_count) + (report.cpu_count == 1 ? " CPU" : " CPUs");
  }
  return text.empty() ? "all RT settings in effect: " + effect : text + "; in effect: " + effect;
}

}  // namespace trocar::rt
