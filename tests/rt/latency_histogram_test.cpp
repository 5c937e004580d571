#include "trocar/rt/latency_histogram.hpp"

#include <gtest/gtest.h>

#include <type_traits>

#include "trocar/testing/allocation_counter.hpp"

namespace trocar::rt {
namespace {

static_assert(std::is_trivially_copyable_v<LatencyHistogram>,
              "a histogram must be copyable through a TripleBuffer without allocation");

TEST(LatencyHistogramTest, EmptyHistogramSummarisesToZeros) {
  const LatencyHistogram h;
  const LatencySummary s = h.summary();
  EXPECT_EQ(s.count, 0u);
  EXPECT_EQ(s.min_ns, 0);
  EXPECT_EQ(s.max_ns, 0);
  EXPECT_EQ(s.p99_ns, 0);
}

TEST(LatencyHistogramTest, UniformSamplesGiveMinMeanAndPercentilesWithinOneBucket) {
  LatencyHistogram h(1000);                                                      // 1 µs buckets
  for (int i = 1; i <= 1000; ++i) h.record(static_cast<std::int64_t>(i) * 500);  // 0.5 … 500 µs
  const LatencySummary s = h.summary();
  EXPECT_EQ(s.count, 1000u);
  EXPECT_EQ(s.min_ns, 500);
  EXPECT_EQ(s.max_ns, 500'000);
  EXPECT_DOUBLE_EQ(s.mean_ns, 250'250.0);
  // Exact p99 is sample 990 = 495 µs; the bucket's upper edge is within 1 µs above it.
  EXPECT_GE(s.p99_ns, 495'000);
  EXPECT_LE(s.p99_ns, 496'000);
  // Exact p99.9 is sample 999 = 499.5 µs.
  EXPECT_GE(s.p999_ns, 499'500);
  EXPECT_LE(s.p999_ns, 500'000);
  EXPECT_EQ(s.overflow, 0u);
}

TEST(LatencyHistogramTest, RareSpikeShowsInP999AndMaxButNotP99) {
  LatencyHistogram h(1000);
  for (int i = 0; i < 9990; ++i) h.record(20'000);  // 20 µs
  for (int i = 0; i < 10; ++i) h.record(900'000);   // 0.1 % at 900 µs
  const LatencySummary s = h.summary();
  EXPECT_EQ(s.p99_ns, 21'000);   // upper edge of the 20 µs bucket
  EXPECT_EQ(s.p999_ns, 21'000);  // rank 9990 is still a 20 µs sample
  EXPECT_EQ(h.percentile(0.9995), 900'000);
  EXPECT_EQ(s.max_ns, 900'000);
}

TEST(LatencyHistogramTest, SamplesBeyondTheLastBucketCountAsOverflowWithExactMax) {
  LatencyHistogram h(1000);
  h.record(10'000);
  h.record(5'000'000);  // 5 ms, beyond the 1 ms range
  const LatencySummary s = h.summary();
  EXPECT_EQ(s.overflow, 1u);
  EXPECT_EQ(s.max_ns, 5'000'000);
  EXPECT_EQ(h.percentile(1.0), 5'000'000);
  EXPECT_EQ(h.percentile(0.99), 5'000'000);  // the rank falls in the overflow bucket
}

TEST(LatencyHistogramTest, NegativeDurationsCountAsZeroAndResetForgetsSamples) {
  LatencyHistogram h(1000);
  h.record(-50);
  EXPECT_EQ(h.summary().min_ns, 0);
  EXPECT_EQ(h.bucket(0), 1u);
  h.reset();
  EXPECT_EQ(h.count(), 0u);
  EXPECT_EQ(h.bucket(0), 0u);
  EXPECT_EQ(h.bucket_width_ns(), 1000);
}

TEST(LatencyHistogramTest, RecordAndSummaryDoNotAllocate) {
  LatencyHistogram h(1000);
  testing::ScopedAllocationCounter counter;
  for (int i = 0; i < 100'000; ++i) h.record(i % 2000 * 700);
  const LatencySummary s = h.summary();
  LatencyHistogram copy = h;  // what a TripleBuffer handoff does
  EXPECT_EQ(counter.count(), 0u);
  EXPECT_EQ(s.count, 100'000u);
  EXPECT_EQ(copy.count(), 100'000u);
}

}  // namespace
}  // namespace trocar::rt
