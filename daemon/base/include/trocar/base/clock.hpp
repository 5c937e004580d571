#pragma once
/// @file
/// Clocks as integer nanoseconds: CLOCK_MONOTONIC, the one time base of the control loop,
/// trajectory start times and telemetry stamps, and CLOCK_REALTIME for the stamps clients read.

#include <time.h>

#include <cstdint>

namespace trocar::base {

/// `clock` now [ns]. RT-safe (vDSO, no allocation or lock).
inline std::int64_t clock_ns(clockid_t clock) noexcept {
  timespec ts{};
  clock_gettime(clock, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

/// CLOCK_MONOTONIC now [ns]. RT-safe.
inline std::int64_t monotonic_ns() noexcept { return clock_ns(CLOCK_MONOTONIC); }

/// CLOCK_REALTIME now [ns] (wall-clock stamps for clients). RT-safe.
inline std::int64_t realtime_ns() noexcept { return clock_ns(CLOCK_REALTIME); }

/// Nanoseconds as a timespec (for clock_nanosleep). RT-safe.
inline timespec to_timespec(std::int64_t ns) noexcept {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(ns / 1'000'000'000);
  ts.tv_nsec = static_cast<long>(ns % 1'000'000'000);
  return ts;
}

}  // namespace trocar::base
