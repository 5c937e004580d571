#pragma once
/// @file
/// Fixed-bucket latency histogram for the RT loop (wake-up latency, compute time per tick).
///
/// The buckets are a fixed array (the object is trivially copyable, so a copy can be handed to
/// non-RT through a TripleBuffer or TryLockBox). Recording is O(1) and RT-safe; percentiles are
/// read from the buckets, so they are exact to one bucket width (reported as the bucket's upper
/// edge, clamped to the exact min/max, i.e. never optimistic). Samples beyond the last bucket land
/// in an overflow bucket; their exact max is still tracked.

#include <array>
#include <cstddef>
#include <cstdint>

namespace trocar::rt {

/// What the histogram says about its samples. All values in nanoseconds; zeros when count == 0.
struct LatencySummary {
  std::uint64_t count = 0;
  std::int64_t min_ns = 0;
  double mean_ns = 0.0;
  std::int64_t p99_ns = 0;
  std::int64_t p999_ns = 0;
  std::int64_t max_ns = 0;
  std::uint64_t overflow = 0;  ///< samples ≥ bucket_width × kBucketCount.
};

/// Histogram of durations with kBucketCount buckets of a configured width.
class LatencyHistogram {
 public:
  static constexpr std::size_t kBucketCount = 1000;

  /// @param bucket_width_ns width of one bucket (default 1 µs: covers 0–1 ms exactly, beyond it
  ///        the overflow bucket); values < 1 are taken as 1.
  explicit LatencyHistogram(std::int64_t bucket_width_ns = 1000) noexcept;

  /// Adds one sample (negative durations count as 0). RT-safe.
  void record(std::int64_t duration_ns) noexcept;
  /// Forgets every sample (keeps the width). RT-safe.
  void reset() noexcept;

  /// Summary (count, min, mean, p99, p99.9, max). RT-safe (O(kBucketCount)).
  [[nodiscard]] LatencySummary summary() const noexcept;
  /// The q-quantile (q in [0, 1]) as the upper edge of its bucket, clamped to [min, max]. RT-safe.
  [[nodiscard]] std::int64_t percentile(double q) const noexcept;

  [[nodiscard]] std::uint64_t count() const noexcept { return count_; }
  [[nodiscard]] std::int64_t bucket_width_ns() const noexcept { return width_ns_; }
  /// Samples in bucket i ([i·width, (i+1)·width) ns). RT-safe.
  [[nodiscard]] std::uint32_t bucket(std::size_t i) const noexcept {
    return i < kBucketCount ? buckets_[i] : 0;
  }
  [[nodiscard]] std::uint64_t overflow() const noexcept { return overflow_; }

 private:
  std::int64_t width_ns_;
  std::uint64_t count_ = 0;
  std::uint64_t overflow_ = 0;
  std::int64_t min_ns_ = 0;
  std::int64_t max_ns_ = 0;
  long double sum_ns_ = 0.0L;
  std::array<std::uint32_t, kBucketCount> buckets_{};
};

}  // namespace trocar::rt
