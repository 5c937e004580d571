#include "trocar/rt/latency_histogram.hpp"

#include <algorithm>
#include <cmath>

namespace trocar::rt {

LatencyHistogram::LatencyHistogram(std::int64_t bucket_width_ns) noexcept
    : width_ns_(std::max<std::int64_t>(1, bucket_width_ns)) {}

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
  const std::int64_t index = d / width_ns_;
  if (index >= static_cast<std::int64_t>(kBucketCount)) {
    ++overflow_;
  } else {
    // Saturate rather than wrap: 2^32 samples is 50 days at 1 kHz.
    std::uint32_t& b = buckets_[static_cast<std::size_t>(index)];
    if (b != UINT32_MAX) ++b;
  }
}

void LatencyHistogram::reset() noexcept {
  count_ = 0;
  overflow_ = 0;
  min_ns_ = 0;
  max_ns_ = 0;
  sum_ns_ = 0.0L;
  buckets_.fill(0);
}

std::int64_t LatencyHistogram::percentile(double q) const noexcept {
  if (count_ == 0) return 0;
  if (!(q > 0.0)) return min_ns_;
  if (q >= 1.0) return max_ns_;
  // Rank of the q-quantile (nearest-rank definition): the smallest sample with ≥ q·count below.
  const auto rank = static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(count_)));
  std::uint64_t cumulative = 0;
  for (std::size_t i = 0; i < kBucketCount; ++i) {
    cumulative += buckets_[i];
    if (cumulative >= rank) {
      const std::int64_t upper = (static_cast<std::int64_t>(i) + 1) * width_ns_;
      return std::clamp(upper, min_ns_, max_ns_);
    }
  }
  return max_ns_;  // the rank lies in the overflow bucket
}

LatencySummary LatencyHistogram::summary() const noexcept {
  LatencySummary s;
  s.count = count_;
  if (count_ == 0) return s;
  s.min_ns = min_ns_;
  s.max_ns = max_ns_;
  s.mean_ns = static_cast<double>(sum_ns_ / static_cast<long double>(count_));
  s.p99_ns = percentile(0.99);
  s.p999_ns = percentile(0.999);
  s.overflow = overflow_;
  return s;
}

}  // namespace trocar::rt
