#include "trocar/ctl/stream_schedule.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "trocar/ctl/client.hpp"

namespace trocar::ctl {
namespace {

TEST(StreamScheduleTest, OneSamplePerPeriodNumberedFromOneWithoutJitter) {
  ScheduleConfig c;
  c.rate_hz = 500;
  c.duration_s = 3;
  const auto plan = plan_stream(c);
  ASSERT_EQ(plan.size(), 1501u);
  for (std::size_t k = 0; k < plan.size(); ++k) {
    EXPECT_EQ(plan[k].sequence, k + 1);
    EXPECT_NEAR(plan[k].sample_s, static_cast<double>(k) * 0.002, 1e-12);
    EXPECT_EQ(plan[k].send_s, plan[k].sample_s);
    EXPECT_FALSE(plan[k].dropped);
  }
}

TEST(StreamScheduleTest, UniformJitterStaysWithinItsBoundAndTheInstantsStayOrdered) {
  ScheduleConfig c;
  c.rate_hz = 500;
  c.duration_s = 20;
  c.jitter_s = 1e-3;
  const auto plan = plan_stream(c);
  double max_abs = 0;
  for (std::size_t k = 1; k < plan.size(); ++k) {
    const double j = plan[k].sample_s - static_cast<double>(k) * 0.002;
    max_abs = std::max(max_abs, std::fabs(j));
    EXPECT_LE(j, 1e-3 + 1e-12) << k;
    // Earlier than its bound only where it keeps its distance to the sample before.
    EXPECT_TRUE(j >= -1e-3 - 1e-12 ||
                plan[k].sample_s - plan[k - 1].sample_s < kMinSpacingS + 1e-12)
        << k;
    EXPECT_GE(plan[k].sample_s, plan[k - 1].sample_s + kMinSpacingS - 1e-12) << k;
    EXPECT_GE(plan[k].send_s, plan[k - 1].send_s) << k;
    EXPECT_GT(plan[k].sequence, plan[k - 1].sequence) << k;
  }
  EXPECT_GT(max_abs, 0.9e-3);  // the jitter really is there
}

TEST(StreamScheduleTest, GaussianJitterIsClampedAtThreeSigmaAndHasItsSigma) {
  ScheduleConfig c;
  c.rate_hz = 200;
  c.duration_s = 100;
  c.jitter_s = 0.5e-3;
  c.jitter = JitterKind::kGaussian;
  const auto plan = plan_stream(c);
  double ss = 0;
  for (std::size_t k = 1; k < plan.size(); ++k) {
    const double j = plan[k].sample_s - static_cast<double>(k) * 0.005;
    EXPECT_LE(std::fabs(j), 1.5e-3 + 1e-12);
    ss += j * j;
  }
  EXPECT_NEAR(std::sqrt(ss / static_cast<double>(plan.size() - 1)), 0.5e-3, 0.05e-3);
}

TEST(StreamScheduleTest, DropsDropTheirFractionNeverTheFirstSampleAndAreSeeded) {
  ScheduleConfig c;
  c.rate_hz = 1000;
  c.duration_s = 50;
  c.drop = 0.02;
  const auto plan = plan_stream(c);
  std::size_t dropped = 0;
  std::uint64_t last_written = 0;
  for (const auto& s : plan) {
    if (s.dropped) {
      ++dropped;
      continue;
    }
    EXPECT_GT(s.sequence, last_written);  // what is written never goes back
    last_written = s.sequence;
  }
  EXPECT_FALSE(plan.front().dropped);
  // Whatever the seed, even at the largest drop fraction, the clutch goes out.
  ScheduleConfig half = c;
  half.drop = 0.5;
  half.duration_s = 0.01;
  for (std::uint64_t seed = 1; seed <= 64; ++seed) {
    half.seed = seed;
    EXPECT_FALSE(plan_stream(half).front().dropped) << seed;
  }
  EXPECT_NEAR(static_cast<double>(dropped) / static_cast<double>(plan.size()), 0.02, 0.003);
  const auto again = plan_stream(c);
  ASSERT_EQ(again.size(), plan.size());
  for (std::size_t k = 0; k < plan.size(); ++k) ASSERT_EQ(again[k].dropped, plan[k].dropped);
  c.seed = 2;
  const auto other = plan_stream(c);
  std::size_t differ = 0;
  for (std::size_t k = 0; k < plan.size(); ++k) differ += other[k].dropped != plan[k].dropped;
  EXPECT_GT(differ, 100u);
}

TEST(StreamScheduleTest, BurstsWriteNSamplesBackToBackEveryMWithTheirOwnStamps) {
  ScheduleConfig c;
  c.rate_hz = 500;
  c.duration_s = 1.0;
  parse_burst("5@100", c);
  EXPECT_EQ(c.burst_count, 5);
  EXPECT_DOUBLE_EQ(c.burst_every_s, 0.1);
  const auto plan = plan_stream(c);
  std::size_t bursts = 0;
  for (std::size_t k = 0; k < plan.size(); ++k) {
    EXPECT_GE(plan[k].send_s, plan[k].sample_s);
    EXPECT_NEAR(plan[k].sample_s, static_cast<double>(k) * 0.002, 1e-12);  // stamps unchanged
    if (k > 0) {
      EXPECT_GE(plan[k].send_s, plan[k - 1].send_s);
    }
    if (plan[k].burst && (k == 0 || !plan[k - 1].burst)) {
      ++bursts;
      ASSERT_LT(k + 4, plan.size());
      for (std::size_t i = k; i < k + 5; ++i) {
        EXPECT_TRUE(plan[i].burst);
        EXPECT_EQ(plan[i].send_s, plan[k + 4].sample_s) << i;
      }
      if (k + 5 < plan.size()) {
        EXPECT_FALSE(plan[k + 5].burst);
      }
      EXPECT_NEAR(plan[k].sample_s, 0.1 * static_cast<double>(bursts), 1e-9);
    }
  }
  EXPECT_EQ(bursts, 9u);  // at 0.1 ... 0.9 s; the one at 1.0 s has only one sample left
}

TEST(StreamScheduleTest, RefusesBadOptionsNamingThem) {
  auto message = [](const ScheduleConfig& c) {
    try {
      (void)plan_stream(c);
    } catch (const CtlError& e) {
      EXPECT_EQ(e.code(), kExitUsage);
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  ScheduleConfig c;
  c.rate_hz = 0;
  EXPECT_NE(message(c).find("--rate: 0"), std::string::npos) << message(c);
  c = ScheduleConfig{};
  c.drop = 0.6;
  EXPECT_NE(message(c).find("--drop: 0.6"), std::string::npos) << message(c);
  c = ScheduleConfig{};
  c.jitter_s = -1e-3;
  EXPECT_NE(message(c).find("--jitter-ms: -1"), std::string::npos) << message(c);
  c = ScheduleConfig{};
  c.burst_count = 10;
  c.burst_every_s = 0.01;  // 10 samples of 2 ms do not fit in 10 ms
  EXPECT_NE(message(c).find("--burst M"), std::string::npos) << message(c);
  for (const char* text : {"5", "5@", "@100", "x@100", "5@1O0", "1@100", "5@-3"}) {
    ScheduleConfig b;
    EXPECT_THROW(parse_burst(text, b), CtlError) << text;
  }
}

}  // namespace
}  // namespace trocar::ctl
