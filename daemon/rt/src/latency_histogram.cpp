#include "trocar/rt/latency_histogram.hpp"

#include <algorithm>
#include <cmath>

namespace trocar::rt {

static_assert(LatencyHistogram::kBucketCount == 1024);
static_assert(LatencyHistogram::bucket_index(LatencyHistogram::kRangeNs - 1) ==
              LatencyHistogram::kBucketCount - 1);
static_assert(LatencyHistogram::bucket_lowest_ns(LatencyHistogram::bucket_index(1'000'000)) <=
                  1'000'000 &&
              LatencyHistogram::bucket_highest_ns(LatencyHistogram::bucket_index(1'000'000)) >=
                  1'000'000);

namespace {

// Nearest rank of the q-quantile of n samples: the smallest rank with at least q·n samples at or
// below it, in exact integer arithmetic for q = num/den (q·n in double rounds 0.99·100 either way).
constexpr std::uint64_t rank_of(std::uint64_t n, std::uint64_t num, std::uint64_t den) noexcept {
  return (n / den) * num + ((n % den) * num + den - 1) / den;
}

}  // namespace

void LatencyHistogram::record(std::int64_t duration_ns) noexcept {
  const std::int64_t d = std::max<std::int64_t>(0, duration_ns);
  if (count_ == 0) {
    min_ns_ = d;
    max_ns_ = d;
  } else {
    min_ns_ = std::min(min_ns_, d);
    max_ns_ = std::max(max_ns_, d);
  }
  ++count_;
  sum_ns_ += static_cast<long double>(d);
  const std::size_t index = bucket_index(d);
  if (index >= kBucketCount) {
    ++overflow_;
  } else {
    ++buckets_[index];
  }
}

void LatencyHistogram::reset() noexcept {
  if (count_ != 0) {
    // Every sample lies between min and max, so only those buckets can be non-zero.
    const std::size_t first = bucket_index(min_ns_);
    const std::size_t last = std::min(bucket_index(max_ns_), kBucketCount - 1);
    std::fill(buckets_.begin() + static_cast<std::ptrdiff_t>(first),
              buckets_.begin() + static_cast<std::ptrdiff_t>(last) + 1, 0);
  }
  count_ = 0;
  overflow_ = 0;
  min_ns_ = 0;
  max_ns_ = 0;
  sum_ns_ = 0.0L;
}

std::int64_t LatencyHistogram::at_rank(std::uint64_t rank) const noexcept {
  std::uint64_t cumulative = 0;
  const std::size_t last = std::min(bucket_index(max_ns_), kBucketCount - 1);
  for (std::size_t i = bucket_index(min_ns_); i <= last; ++i) {
    cumulative += buckets_[i];
    if (cumulative >= rank) return std::clamp(bucket_highest_ns(i), min_ns_, max_ns_);
  }
  return max_ns_;  // the rank lies in the overflow bucket
}

std::int64_t LatencyHistogram::percentile(double q) const noexcept {
  if (count_ == 0) return 0;
  if (!(q > 0.0)) return min_ns_;
  if (q >= 1.0) return max_ns_;
  const auto n = static_cast<double>(count_);
  // The nearest rank; the tolerance keeps q·n that is an integer in exact arithmetic (0.99 × 100)
  // from being rounded one rank up by the binary representation of q.
  const auto rank = static_cast<std::uint64_t>(std::ceil(q * n - 1e-12 * n));
  return at_rank(std::clamp<std::uint64_t>(rank, 1, count_));
}

LatencySummary LatencyHistogram::summary() const noexcept {
  LatencySummary s;
  s.count = count_;
  if (count_ == 0) return s;
  s.min_ns = min_ns_;
  s.max_ns = max_ns_;
  s.mean_ns = static_cast<double>(sum_ns_ / static_cast<long double>(count_));
  s.overflow = overflow_;
  // One pass for the three percentiles (ranks ascend with q).
  const std::uint64_t rank50 = rank_of(count_, 1, 2);
  const std::uint64_t rank99 = rank_of(count_, 99, 100);
  const std::uint64_t rank999 = rank_of(count_, 999, 1000);
  s.p50_ns = s.p99_ns = s.p999_ns = max_ns_;  // unless reached below: in the overflow bucket
  bool have50 = false;
  bool have99 = false;
  std::uint64_t cumulative = 0;
  const std::size_t last = std::min(bucket_index(max_ns_), kBucketCount - 1);
  for (std::size_t i = bucket_index(min_ns_); i <= last; ++i) {
    if (buckets_[i] == 0) continue;
    cumulative += buckets_[i];
    const std::int64_t value = std::clamp(bucket_highest_ns(i), min_ns_, max_ns_);
    if (!have50 && cumulative >= rank50) {
      s.p50_ns = value;
      have50 = true;
    }
    if (!have99 && cumulative >= rank99) {
      s.p99_ns = value;
      have99 = true;
    }
    if (cumulative >= rank999) {
      s.p999_ns = value;
      break;
    }
  }
  return s;
}

}  // namespace trocar::rt
