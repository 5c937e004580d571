#pragma once
/// @file
/// What the machine itself does to a periodic thread, measured in the same run as the loop under
/// test: a plain clock_nanosleep loop (absolute deadlines, no work) at the same period, in its
/// own thread, beside that loop. Under TCG on a shared host the guest stalls for tens to hundreds
/// of ms when the host is busy; a wall-clock figure of the code under test (a SYNC period) is
/// judged against what this probe saw, never against a fixed number, and when the probe shows
/// the machine could not keep the period itself the verdict is a failure that says so.

#include <pthread.h>
#include <sched.h>
#include <time.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

namespace trocar::hil {

/// What a plain periodic sleeper saw over its run.
struct TimerFigures {
  std::size_t wakeups = 0;
  double period_ms = 0.0;       ///< the nominal period
  double mean_period_ms = 0.0;  ///< (last wake-up − first) / (wakeups − 1)
  double mean_late_ms = 0.0;    ///< mean of (wake-up − deadline)
  double p99_late_ms = 0.0;
  double max_late_ms = 0.0;
  std::size_t late_by_a_period = 0;  ///< wake-ups later than one whole period

  /// One line for the test's output.
  [[nodiscard]] std::string text() const {
    char b[256];
    std::snprintf(b, sizeof b,
                  "plain clock_nanosleep loop at %.1f ms: %zu wake-ups, mean period %.3f ms, "
                  "late mean %.3f / p99 %.3f / max %.1f ms, %zu later than a period",
                  period_ms, wakeups, mean_period_ms, mean_late_ms, p99_late_ms, max_late_ms,
                  late_by_a_period);
    return b;
  }
};

/// The probe thread; runs from construction until stop().
class TimerProbe {
 public:
  /// `fifo_priority` > 0: SCHED_FIFO at that priority (the control thread's, so that it is
  /// scheduled as that thread is); 0 or not permitted: the default policy.
  explicit TimerProbe(double period_s, int fifo_priority = 0)
      : period_ns_(static_cast<std::int64_t>(period_s * 1e9)) {
    late_ns_.reserve(1 << 18);
    wake_ns_.reserve(1 << 18);
    thread_ = std::thread([this, fifo_priority] { run(fifo_priority); });
  }
  TimerProbe(const TimerProbe&) = delete;
  TimerProbe& operator=(const TimerProbe&) = delete;
  ~TimerProbe() { (void)stop(); }

  /// Stops the thread (idempotent) and returns its figures.
  TimerFigures stop() {
    stop_.store(true);
    if (thread_.joinable()) thread_.join();
    TimerFigures f;
    f.period_ms = static_cast<double>(period_ns_) * 1e-6;
    f.wakeups = late_ns_.size();
    if (f.wakeups < 2) return f;
    f.mean_period_ms = static_cast<double>(wake_ns_.back() - wake_ns_.front()) * 1e-6 /
                       static_cast<double>(f.wakeups - 1);
    std::vector<std::int64_t> late = late_ns_;
    std::sort(late.begin(), late.end());
    double sum = 0.0;
    for (const std::int64_t l : late) {
      sum += static_cast<double>(l);
      if (l > period_ns_) ++f.late_by_a_period;
    }
    f.mean_late_ms = sum * 1e-6 / static_cast<double>(f.wakeups);
    f.p99_late_ms = static_cast<double>(late[late.size() * 99 / 100]) * 1e-6;
    f.max_late_ms = static_cast<double>(late.back()) * 1e-6;
    return f;
  }

 private:
  static std::int64_t now_ns() {
    timespec ts{};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
  }
  void run(int fifo_priority) {
    if (fifo_priority > 0) {
      sched_param p{};
      p.sched_priority = fifo_priority;
      (void)pthread_setschedparam(pthread_self(), SCHED_FIFO, &p);
    }
    std::int64_t deadline = now_ns();
    while (!stop_.load(std::memory_order_relaxed) && late_ns_.size() < late_ns_.capacity()) {
      deadline += period_ns_;
      timespec ts{};
      ts.tv_sec = static_cast<time_t>(deadline / 1'000'000'000);
      ts.tv_nsec = static_cast<long>(deadline % 1'000'000'000);
      clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
      const std::int64_t woke = now_ns();
      late_ns_.push_back(woke - deadline);
      wake_ns_.push_back(woke);
    }
  }

  std::int64_t period_ns_;
  std::vector<std::int64_t> late_ns_;
  std::vector<std::int64_t> wake_ns_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

/// The verdict on a measured mean period of the code under test, relative to the probe of the
/// same run.
struct PeriodVerdict {
  bool judgeable = false;  ///< false: the machine itself could not keep the period
  bool ok = false;         ///< judgeable and within the allowance
  double allowance_ms = 0.0;
  std::string text;
};

/// Judges `measured_mean_ms` against the nominal period. Within `fraction` of it: kept, whatever
/// the machine did. Shorter: not kept. Longer: the probe decides whether this run can say so. The
/// machine is too slow to judge when the bare sleeper itself lost whole periods (p99 lateness
/// over one period: the guest stalled in the window) or ran more than `fraction` slow; that
/// verdict is a failure with the reason, never a pass. Otherwise the allowance is `fraction` of
/// the period over the larger of the nominal and the probe's own mean period (both loops keep
/// absolute deadlines over the same window: what the machine cost the bare sleeper, it may cost
/// the loop under test).
inline PeriodVerdict judge_period(const char* what, double measured_mean_ms,
                                  const TimerFigures& probe, double fraction = 0.1) {
  PeriodVerdict v;
  const double nominal = probe.period_ms;
  const double low = nominal * (1.0 - fraction);
  double high = nominal * (1.0 + fraction);
  char b[640];
  if (measured_mean_ms >= low && measured_mean_ms <= high) {
    v.judgeable = v.ok = true;
    v.allowance_ms = high - nominal;
    std::snprintf(b, sizeof b, "%s: mean %.3f ms, within %.0f %% of %.3f ms (%s)", what,
                  measured_mean_ms, fraction * 100.0, nominal, probe.text().c_str());
    v.text = b;
    return v;
  }
  const bool too_slow = probe.wakeups < 2 || probe.p99_late_ms > nominal ||
                        probe.mean_period_ms > nominal * (1.0 + fraction);
  if (measured_mean_ms > high && too_slow) {
    std::snprintf(b, sizeof b,
                  "%s: mean %.3f ms, more than %.0f %% over %.3f ms, and the machine is too slow "
                  "to judge it: the %s (the bare sleeper itself lost whole periods or ran slow), "
                  "so this run says nothing about the code",
                  what, measured_mean_ms, fraction * 100.0, nominal, probe.text().c_str());
    v.text = b;
    return v;
  }
  v.judgeable = true;
  if (measured_mean_ms > high) high = std::max(nominal, probe.mean_period_ms) + fraction * nominal;
  v.allowance_ms = high - nominal;
  v.ok = measured_mean_ms >= low && measured_mean_ms <= high;
  std::snprintf(b, sizeof b, "%s: mean %.3f ms, nominal %.3f ms, allowed [%.3f, %.3f] ms (%s)",
                what, measured_mean_ms, nominal, low, high, probe.text().c_str());
  v.text = b;
  return v;
}

}  // namespace trocar::hil
