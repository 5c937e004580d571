#pragma once
/// @file
/// CLOCK_MONOTONIC as integer nanoseconds: the one time base of the control loop, trajectory start
/// times and telemetry stamps.

#include <time.h>

#include <cstdint>

namespace trocar::rt {

/// CLOCK_MONOTONIC now [ns]. RT-safe (vDSO, no allocation or lock).
inline std::int64_t monotonic_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

/// Nanoseconds as a timespec (for clock_nanosleep). RT-safe.
inline timespec to_timespec(std::int64_t ns) noexcept {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(ns / 1'000'000'000);
  ts.tv_nsec = static_cast<long>(ns % 1'000'000'000);
  return ts;
}

}  // namespace trocar::rt
