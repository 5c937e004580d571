#pragma once
/// @file
/// Logarithmic latency histogram for the RT loop (wake-up latency, compute time per tick), and
/// the per-window plus lifetime statistics built from two of them.
///
/// The buckets are HDR-style: below 32 ns one bucket per nanosecond, above it every power of two
/// [2^e, 2^(e+1)) split into 32 equal sub-buckets, up to 2^36 ns (68.7 s). A bucket is therefore
/// at most 1/32 (3.125 %) of the values it holds wide, whatever the scale: a 20 µs compute time and
/// a 15 ms wake-up stall are both resolved to ~3 %, where fixed linear buckets must choose one
/// scale and report everything beyond it as the max.
///
/// The buckets are a fixed array (the object is trivially copyable, so a copy can be handed to
/// non-RT through a TripleBuffer or TryLockBox; 8 KiB). Recording is O(1) and RT-safe; percentiles
/// are read from the buckets, so they are exact to one bucket (reported as the largest value the
/// bucket can hold, clamped to the exact min/max, i.e. never optimistic and at most 3.125 % above
/// the true sample). Samples from 2^36 ns on land in an overflow bucket; their exact max is still
/// tracked.

#include <array>
#include <bit>
#include <cstddef>
#include <cstdint>

namespace trocar::rt {

/// What the histogram says about its samples. All values in nanoseconds; zeros when count == 0.
struct LatencySummary {
  std::uint64_t count = 0;
  std::int64_t min_ns = 0;
  double mean_ns = 0.0;      ///< exact (from the sum of the samples, not the buckets).
  std::int64_t p50_ns = 0;   ///< median (nearest rank), bucket-exact, never below the true one.
  std::int64_t p99_ns = 0;   ///< as p50_ns, for the 99th percentile.
  std::int64_t p999_ns = 0;  ///< as p50_ns, for the 99.9th percentile.
  std::int64_t max_ns = 0;
  std::uint64_t overflow = 0;  ///< samples ≥ LatencyHistogram::kRangeNs.
};

/// Histogram of durations in logarithmic buckets (see the file comment).
class LatencyHistogram {
 public:
  /// Each power of two is split into 2^kSubBucketBits buckets: the relative resolution.
  static constexpr int kSubBucketBits = 5;
  static constexpr std::size_t kSubBuckets = std::size_t{1} << kSubBucketBits;
  /// Durations below kRangeNs (2^36 ns ≈ 68.7 s) have a bucket; longer ones count as overflow.
  static constexpr int kRangeBits = 36;
  static constexpr std::int64_t kRangeNs = std::int64_t{1} << kRangeBits;
  /// 32 one-nanosecond buckets, then 32 per power of two from 2^5 to 2^35 ns.
  static constexpr std::size_t kBucketCount =
      static_cast<std::size_t>(kRangeBits - kSubBucketBits + 1) * kSubBuckets;

  /// An empty histogram.
  LatencyHistogram() noexcept = default;

  /// Adds one sample (negative durations count as 0). RT-safe, O(1).
  void record(std::int64_t duration_ns) noexcept;
  /// Forgets every sample. RT-safe (clears only the buckets between min and max).
  void reset() noexcept;

  /// Summary (count, min, mean, p50, p99, p99.9, max, overflow) in one pass over the buckets
  /// between min and max. RT-safe.
  [[nodiscard]] LatencySummary summary() const noexcept;
  /// The q-quantile (q in [0, 1], nearest rank) as the largest value of its bucket, clamped to
  /// [min, max]. RT-safe.
  [[nodiscard]] std::int64_t percentile(double q) const noexcept;

  [[nodiscard]] std::uint64_t count() const noexcept { return count_; }
  /// Samples in bucket i (see bucket_lowest_ns / bucket_highest_ns for its range). RT-safe.
  [[nodiscard]] std::uint64_t bucket(std::size_t i) const noexcept {
    return i < kBucketCount ? buckets_[i] : 0;
  }
  [[nodiscard]] std::uint64_t overflow() const noexcept { return overflow_; }

  /// The bucket a duration ≥ 0 falls in; kBucketCount for d ≥ kRangeNs. RT-safe.
  [[nodiscard]] static constexpr std::size_t bucket_index(std::int64_t duration_ns) noexcept {
    const auto d = static_cast<std::uint64_t>(duration_ns < 0 ? 0 : duration_ns);
    if (d < kSubBuckets) return static_cast<std::size_t>(d);
    if (d >= static_cast<std::uint64_t>(kRangeNs)) return kBucketCount;
    // d = (kSubBuckets + sub) << shift with sub < kSubBuckets: the top kSubBucketBits + 1 bits.
    const int shift = static_cast<int>(std::bit_width(d)) - 1 - kSubBucketBits;
    return static_cast<std::size_t>(shift) * kSubBuckets + static_cast<std::size_t>(d >> shift);
  }
  /// Smallest duration bucket i holds (i < kBucketCount). RT-safe.
  [[nodiscard]] static constexpr std::int64_t bucket_lowest_ns(std::size_t i) noexcept {
    if (i < 2 * kSubBuckets) return static_cast<std::int64_t>(i);
    const auto shift = static_cast<int>(i / kSubBuckets) - 1;
    return static_cast<std::int64_t>(i % kSubBuckets + kSubBuckets) << shift;
  }
  /// Largest duration bucket i holds (i < kBucketCount). RT-safe.
  [[nodiscard]] static constexpr std::int64_t bucket_highest_ns(std::size_t i) noexcept {
    return i + 1 < kBucketCount ? bucket_lowest_ns(i + 1) - 1 : kRangeNs - 1;
  }

 private:
  // Value of the sample of rank r (1-based, 1 ≤ r ≤ count_), as percentile() reports it.
  [[nodiscard]] std::int64_t at_rank(std::uint64_t rank) const noexcept;

  std::uint64_t count_ = 0;
  std::uint64_t overflow_ = 0;
  std::int64_t min_ns_ = 0;
  std::int64_t max_ns_ = 0;
  long double sum_ns_ = 0.0L;
  // 64-bit counts: a lifetime histogram at 1 kHz would saturate 32-bit ones after 50 days.
  std::array<std::uint64_t, kBucketCount> buckets_{};
};

/// One latency measured per reporting window and over the lifetime: every sample goes into the
/// current window and into the lifetime totals; roll() ends the window, keeping its summary and
/// that of the lifetime up to its end, and starts the next window empty. Summaries are computed
/// only there (twice per roll), so recording stays O(1) and reading is free. RT-safe throughout;
/// trivially copyable.
class WindowedLatency {
 public:
  /// Adds one sample to the current window and to the lifetime. RT-safe, O(1).
  void record(std::int64_t duration_ns) noexcept {
    window_.record(duration_ns);
    lifetime_.record(duration_ns);
  }
  /// Ends the current window: its summary becomes last_window(), the summary of every sample so
  /// far lifetime(); the next window starts empty. RT-safe.
  void roll() noexcept {
    last_window_ = window_.summary();
    lifetime_at_roll_ = lifetime_.summary();
    window_.reset();
  }
  /// Summary of the window that the last roll() ended (zeros before the first roll). RT-safe.
  [[nodiscard]] const LatencySummary& last_window() const noexcept { return last_window_; }
  /// Summary of every sample up to the last roll() (zeros before the first roll). RT-safe.
  [[nodiscard]] const LatencySummary& lifetime() const noexcept { return lifetime_at_roll_; }
  /// The samples of the window in progress. RT-safe.
  [[nodiscard]] const LatencyHistogram& current_window() const noexcept { return window_; }
  /// Every sample so far, the window in progress included. RT-safe.
  [[nodiscard]] const LatencyHistogram& all_samples() const noexcept { return lifetime_; }

 private:
  LatencyHistogram window_;
  LatencyHistogram lifetime_;
  LatencySummary last_window_;
  LatencySummary lifetime_at_roll_;
};

}  // namespace trocar::rt
