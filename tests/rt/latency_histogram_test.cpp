#include "trocar/rt/latency_histogram.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <type_traits>
#include <vector>

#include "trocar/testing/allocation_counter.hpp"

namespace trocar::rt {
namespace {

static_assert(std::is_trivially_copyable_v<LatencyHistogram>,
              "a histogram must be copyable through a TripleBuffer without allocation");
static_assert(std::is_trivially_copyable_v<WindowedLatency>);
static_assert(sizeof(LatencyHistogram) <= 8 * 1024 + 64, "a histogram stays small");

// The stated resolution: a reported percentile is at most this factor above the true sample.
constexpr double kMaxRelativeError = 1.0 / 32.0;

// Exact nearest-rank q-quantile of `v` (sorted copy).
std::int64_t exact_percentile(std::vector<std::int64_t> v, double q) {
  std::sort(v.begin(), v.end());
  const auto rank = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size()) - 1e-9));
  return v[std::max<std::size_t>(rank, 1) - 1];
}

TEST(LatencyHistogramTest, EmptyHistogramSummarisesToZeros) {
  const LatencyHistogram h;
  const LatencySummary s = h.summary();
  EXPECT_EQ(s.count, 0u);
  EXPECT_EQ(s.min_ns, 0);
  EXPECT_EQ(s.max_ns, 0);
  EXPECT_EQ(s.p50_ns, 0);
  EXPECT_EQ(s.p99_ns, 0);
  EXPECT_EQ(h.percentile(0.5), 0);
}

TEST(LatencyHistogramTest, CoversTenSecondsWithBucketsAtMostAThirtySecondWide) {
  EXPECT_GE(LatencyHistogram::kRangeNs, 10'000'000'000);
  EXPECT_EQ(LatencyHistogram::bucket_index(LatencyHistogram::kRangeNs),
            LatencyHistogram::kBucketCount);
  for (std::size_t i = 0; i < LatencyHistogram::kBucketCount; ++i) {
    const std::int64_t lo = LatencyHistogram::bucket_lowest_ns(i);
    const std::int64_t hi = LatencyHistogram::bucket_highest_ns(i);
    ASSERT_LE(lo, hi) << "bucket " << i;
    // Contiguous and each value in the bucket that bucket_index names.
    if (i + 1 < LatencyHistogram::kBucketCount) {
      ASSERT_EQ(LatencyHistogram::bucket_lowest_ns(i + 1), hi + 1) << "bucket " << i;
    }
    ASSERT_EQ(LatencyHistogram::bucket_index(lo), i);
    ASSERT_EQ(LatencyHistogram::bucket_index(hi), i);
    // Width relative to the smallest value it holds: 1 ns buckets below 64 ns, then ≤ 1/32.
    if (lo >= 64) {
      ASSERT_LE(static_cast<double>(hi - lo + 1) / static_cast<double>(lo), kMaxRelativeError)
          << "bucket " << i;
    } else {
      ASSERT_EQ(hi, lo) << "bucket " << i;
    }
  }
  EXPECT_EQ(LatencyHistogram::bucket_highest_ns(LatencyHistogram::kBucketCount - 1),
            LatencyHistogram::kRangeNs - 1);
}

// Wake-up stalls of 15 ms beside 200 µs ticks and a 3 s freeze: one histogram resolves all three
// (fixed 1 µs buckets up to 1 ms reported p99 = max = 3 s here).
TEST(LatencyHistogramTest, MicrosecondToSecondSamplesGivePercentilesWithinTheResolution) {
  LatencyHistogram h;
  for (int i = 0; i < 600; ++i) h.record(200'000);      // 200 µs
  for (int i = 0; i < 395; ++i) h.record(15'000'000);   // 15 ms
  for (int i = 0; i < 5; ++i) h.record(3'000'000'000);  // 3 s
  // Nearest ranks of 1000 samples: p50 = #500 (200 µs), p99 = #990 (15 ms), p99.9 = #999 (3 s).
  const std::int64_t p50 = h.percentile(0.5);
  const std::int64_t p99 = h.percentile(0.99);
  EXPECT_GE(p50, 200'000);
  EXPECT_LE(static_cast<double>(p50), 200'000 * (1.0 + kMaxRelativeError));
  EXPECT_GE(p99, 15'000'000);
  EXPECT_LE(static_cast<double>(p99), 15'000'000 * (1.0 + kMaxRelativeError));
  EXPECT_EQ(h.percentile(0.999), 3'000'000'000);  // clamped to the exact max
  const LatencySummary s = h.summary();
  EXPECT_EQ(s.p50_ns, p50);
  EXPECT_EQ(s.p99_ns, p99);
  EXPECT_EQ(s.p999_ns, 3'000'000'000);
  EXPECT_EQ(s.max_ns, 3'000'000'000);
  EXPECT_EQ(s.min_ns, 200'000);
  EXPECT_EQ(s.overflow, 0u);
}

TEST(LatencyHistogramTest, MedianIsTheMiddleSampleNotTheMean) {
  LatencyHistogram h;
  for (int i = 0; i < 60; ++i) h.record(20'000);
  for (int i = 0; i < 40; ++i) h.record(200'000);
  const LatencySummary s = h.summary();
  EXPECT_DOUBLE_EQ(s.mean_ns, 92'000.0);
  EXPECT_GE(s.p50_ns, 20'000);
  EXPECT_LE(static_cast<double>(s.p50_ns), 20'000 * (1.0 + kMaxRelativeError));
}

TEST(LatencyHistogramTest, UniformSamplesGiveExactMeanAndPercentilesWithinOneBucket) {
  LatencyHistogram h;
  for (int i = 1; i <= 1000; ++i) h.record(static_cast<std::int64_t>(i) * 500);  // 0.5 … 500 µs
  const LatencySummary s = h.summary();
  EXPECT_EQ(s.count, 1000u);
  EXPECT_EQ(s.min_ns, 500);
  EXPECT_EQ(s.max_ns, 500'000);
  EXPECT_DOUBLE_EQ(s.mean_ns, 250'250.0);
  // Exact p50 is sample 500 = 250 µs, p99 sample 990 = 495 µs, p99.9 sample 999 = 499.5 µs.
  EXPECT_GE(s.p50_ns, 250'000);
  EXPECT_LE(static_cast<double>(s.p50_ns), 250'000 * (1.0 + kMaxRelativeError));
  EXPECT_GE(s.p99_ns, 495'000);
  EXPECT_LE(static_cast<double>(s.p99_ns), 495'000 * (1.0 + kMaxRelativeError));
  EXPECT_GE(s.p999_ns, 499'500);
  EXPECT_LE(s.p999_ns, 500'000);  // clamped to the max
}

TEST(LatencyHistogramTest, PercentilesAreNeverBelowTheTrueSampleNorMoreThanAThirtySecondAbove) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> log10_ns(1.0, 10.0);  // 10 ns … 10 s, log-uniform
  std::vector<std::int64_t> samples;
  LatencyHistogram h;
  for (int i = 0; i < 20'000; ++i) {
    const auto d = static_cast<std::int64_t>(std::pow(10.0, log10_ns(rng)));
    samples.push_back(d);
    h.record(d);
  }
  for (const double q : {0.01, 0.25, 0.5, 0.9, 0.99, 0.999, 0.9999}) {
    const std::int64_t exact = exact_percentile(samples, q);
    const std::int64_t got = h.percentile(q);
    EXPECT_GE(got, exact) << "q " << q;
    EXPECT_LE(static_cast<double>(got), static_cast<double>(exact) * (1.0 + kMaxRelativeError))
        << "q " << q;
  }
  const LatencySummary s = h.summary();
  EXPECT_EQ(s.p50_ns, h.percentile(0.5));
  EXPECT_EQ(s.p99_ns, h.percentile(0.99));
  EXPECT_EQ(s.p999_ns, h.percentile(0.999));
  EXPECT_EQ(s.max_ns, *std::max_element(samples.begin(), samples.end()));
}

TEST(LatencyHistogramTest, RareSpikeShowsInP999AndMaxButNotP99) {
  LatencyHistogram h;
  for (int i = 0; i < 9990; ++i) h.record(20'000);  // 20 µs
  for (int i = 0; i < 10; ++i) h.record(900'000);   // 0.1 % at 900 µs
  const LatencySummary s = h.summary();
  // The 20 µs bucket holds [19 968, 20 479] ns (512 ns wide).
  EXPECT_EQ(s.p99_ns, 20'479);
  EXPECT_EQ(s.p999_ns, 20'479);  // rank 9990 is still a 20 µs sample
  EXPECT_EQ(h.percentile(0.9995), 900'000);
  EXPECT_EQ(s.max_ns, 900'000);
}

TEST(LatencyHistogramTest, SamplesBeyondTheRangeCountAsOverflowWithExactMax) {
  LatencyHistogram h;
  h.record(10'000);
  h.record(100'000'000'000);  // 100 s, beyond the 68.7 s range
  const LatencySummary s = h.summary();
  EXPECT_EQ(s.overflow, 1u);
  EXPECT_EQ(s.max_ns, 100'000'000'000);
  EXPECT_EQ(h.percentile(1.0), 100'000'000'000);
  EXPECT_EQ(h.percentile(0.99), 100'000'000'000);  // the rank falls in the overflow bucket
  EXPECT_EQ(s.p99_ns, 100'000'000'000);
  EXPECT_EQ(s.p50_ns, 10'239);  // the 10 µs sample's bucket holds [9 984, 10 239] ns
}

TEST(LatencyHistogramTest, NegativeDurationsCountAsZeroAndResetForgetsEverySample) {
  LatencyHistogram h;
  h.record(-50);
  EXPECT_EQ(h.summary().min_ns, 0);
  EXPECT_EQ(h.bucket(0), 1u);
  h.record(3'000'000'000);
  h.record(15'000'000);
  h.reset();
  EXPECT_EQ(h.count(), 0u);
  for (std::size_t i = 0; i < LatencyHistogram::kBucketCount; ++i) ASSERT_EQ(h.bucket(i), 0u);
  // What follows a reset is judged on its own samples only.
  for (int i = 0; i < 1000; ++i) h.record(5'000);
  const LatencySummary s = h.summary();
  EXPECT_EQ(s.count, 1000u);
  EXPECT_EQ(s.p99_ns, 5'000);
  EXPECT_EQ(s.max_ns, 5'000);
}

TEST(WindowedLatencyTest, WindowAfterAHugeSampleReportsItsOwnSmallP99AndLifetimeKeepsTheMax) {
  WindowedLatency w;
  EXPECT_EQ(w.last_window().count, 0u) << "nothing is reported before the first window ends";
  for (int i = 0; i < 99; ++i) w.record(200'000);
  w.record(15'000'000);  // one 15 ms stall in window 1
  EXPECT_EQ(w.lifetime().count, 0u);
  EXPECT_EQ(w.all_samples().count(), 100u);
  w.roll();
  EXPECT_EQ(w.last_window().count, 100u);
  EXPECT_EQ(w.last_window().max_ns, 15'000'000);
  EXPECT_EQ(w.lifetime().count, 100u);
  for (int i = 0; i < 100; ++i) w.record(20'000);  // window 2: only 20 µs ticks
  EXPECT_EQ(w.last_window().max_ns, 15'000'000) << "window 1 is reported until window 2 ends";
  EXPECT_EQ(w.lifetime().count, 100u) << "the lifetime is reported up to the end of window 1";
  w.roll();
  const LatencySummary& win = w.last_window();
  EXPECT_EQ(win.count, 100u);
  EXPECT_GE(win.p99_ns, 20'000);
  EXPECT_LE(static_cast<double>(win.p99_ns), 20'000 * (1.0 + kMaxRelativeError));
  EXPECT_EQ(win.max_ns, 20'000);
  const LatencySummary& life = w.lifetime();
  EXPECT_EQ(life.count, 200u);
  EXPECT_EQ(life.max_ns, 15'000'000);
  EXPECT_EQ(life.min_ns, 20'000);
  EXPECT_EQ(w.current_window().count(), 0u);
}

TEST(LatencyHistogramTest, RecordSummaryResetAndRollDoNotAllocate) {
  LatencyHistogram h;
  WindowedLatency w;
  testing::ScopedAllocationCounter counter;
  for (int i = 0; i < 100'000; ++i) {
    h.record(i % 2000 * 700);
    w.record(i % 3000 * 900);
    if (i % 1000 == 999) w.roll();
  }
  const LatencySummary s = h.summary();
  const LatencySummary life = w.lifetime();
  LatencyHistogram copy = h;  // what a TripleBuffer handoff does
  h.reset();
  EXPECT_EQ(counter.count(), 0u);
  EXPECT_EQ(s.count, 100'000u);
  EXPECT_EQ(life.count, 100'000u);  // the last roll came after the last sample
  EXPECT_EQ(w.last_window().count, 1000u);
  EXPECT_EQ(copy.count(), 100'000u);
}

}  // namespace
}  // namespace trocar::rt
