#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <regex>

#include "trocar/ctl/teleop.hpp"

namespace trocar::ctl {
namespace {

constexpr std::int64_t kClutch = 1'700'000'000'000'000'000;
constexpr std::int64_t kPeriod = 1'000'000;  // 1 ms ticks

// A made-up recording of a 1 kHz loop following a 500 Hz stream of `hand` for `seconds`: the link
// side is hand(t − delay) + noise, the stream's sample k is written 0.3 ms after its instant and
// followed from the next tick on; after the last sample the ticks follow it for `hold_ticks`,
// then none.
struct Recording {
  std::vector<TelemetryRow> rows;
  std::vector<SentSample> sent;
};

Recording make_recording(const MotionSource& hand, double seconds, double delay, double noise,
                         int hold_ticks) {
  Recording r;
  const auto samples = static_cast<std::uint64_t>(seconds * 500);
  for (std::uint64_t k = 1; k <= samples; ++k) {
    const std::int64_t stamp = kClutch + static_cast<std::int64_t>(k - 1) * 2 * kPeriod;
    r.sent.push_back({k, stamp, stamp + 300'000});
  }
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, noise);
  std::vector<double> p(2), v(2);
  const std::int64_t last_written = r.sent.back().written_ns;
  std::uint64_t following = 0;
  for (std::uint64_t tick = 1000;; ++tick) {
    const std::int64_t t =
        kClutch - 10 * kPeriod + static_cast<std::int64_t>(tick - 1000) * kPeriod;
    // The newest sample written before this tick.
    for (const auto& s : r.sent) {
      if (s.written_ns <= t) following = s.sequence;
    }
    const bool holding = t > last_written + hold_ticks * kPeriod;
    TelemetryRow row;
    row.tick = tick;
    row.stamp_ns = t;
    row.stream_sequence_number = holding ? 0 : following;
    hand.sample(std::max(0.0, static_cast<double>(t - kClutch) * 1e-9 - delay), p, v);
    row.desired = p;
    row.link_position = {p[0] + n(rng), p[1] + n(rng)};
    row.link_source = {1, 2};
    r.rows.push_back(std::move(row));
    if (holding && t > last_written + (hold_ticks + 50) * kPeriod) break;
  }
  return r;
}

TEST(StreamAnalysisTest, FitsTheDelayAndMeasuresTheLinkRmsWithoutIt) {
  HandConfig c;
  SyntheticHand hand(c, {0.0, 0.1});
  const Recording rec = make_recording(hand, 3.0, 0.0024, 2e-5, 20);
  const StreamAnalysis a =
      analyze_stream(rec.rows, {"joint_10", "joint_11"}, {"joint_10", "joint_11"}, hand, rec.sent,
                     kClutch, 0.0, 0.2, 0.05);
  EXPECT_NEAR(a.fitted_delay_s, 0.0024, 0.1e-3);
  EXPECT_NEAR(a.rms_at_fitted, 2e-5, 0.3e-5);
  EXPECT_GT(a.rms_at_stated, 3 * a.rms_at_fitted);  // the 2.4 ms lag is not removed there
  ASSERT_EQ(a.link_joints, (std::vector<std::string>{"joint_10", "joint_11"}));
  EXPECT_NEAR(a.link_rms_joint[1], 2e-5, 0.3e-5);
  EXPECT_GT(a.rms_ticks, 2700u);
}

TEST(StreamAnalysisTest, MeasuresWriteToFirstTickLatencyAndCountsSamplesNoTickUsed) {
  SyntheticHand hand(HandConfig{}, {0.0, 0.0});
  const Recording rec = make_recording(hand, 1.0, 0.0, 0.0, 20);
  const StreamAnalysis a =
      analyze_stream(rec.rows, {"joint_10", "joint_11"}, {"joint_10", "joint_11"}, hand, rec.sent,
                     kClutch, 0.0, 0.2, 0.01);
  // Written 0.3 ms after a sample instant that falls on a tick: the next tick, 0.7 ms later.
  ASSERT_EQ(a.latency_us.size(), rec.sent.size());
  EXPECT_NEAR(quantile(a.latency_us, 0.5), 700.0, 1e-6);
  EXPECT_NEAR(quantile(a.latency_us, 0.99), 700.0, 1e-6);
  EXPECT_EQ(a.unused, 0u);
  // A sample no tick followed (as one superseded within a period) is counted, not timed.
  std::vector<SentSample> extra = rec.sent;
  extra.push_back({999999, kClutch, kClutch});
  const StreamAnalysis b =
      analyze_stream(rec.rows, {"joint_10", "joint_11"}, {"joint_10", "joint_11"}, hand, extra,
                     kClutch, 0.0, 0.2, 0.01);
  EXPECT_EQ(b.unused, 1u);
}

TEST(StreamAnalysisTest, FindsTheHoldTickAfterTheLastSampleAndTheLargestSetpointStep) {
  SyntheticHand hand(HandConfig{}, {0.0, 0.0});
  Recording rec = make_recording(hand, 1.0, 0.0, 0.0, 20);
  // One jump of θd in the middle.
  rec.rows[400].desired[1] += 0.01;
  const StreamAnalysis a =
      analyze_stream(rec.rows, {"joint_10", "joint_11"}, {"joint_10", "joint_11"}, hand, rec.sent,
                     kClutch, 0.0, 0.2, 0.01);
  ASSERT_TRUE(a.hold_s.has_value());
  // The last write is 0.3 ms after a tick; 20 ticks after it the arm follows, the 21st holds.
  EXPECT_NEAR(*a.hold_s, 20.7e-3, 1e-9);
  EXPECT_EQ(a.hold_ticks_after_use, 20u);  // the daemon's count, from the tick that used it
  EXPECT_EQ(a.max_step_joint, "joint_11");
  // The larger of the two steps (up into row 400, down out of it).
  EXPECT_TRUE(a.max_step_tick == rec.rows[400].tick || a.max_step_tick == rec.rows[401].tick)
      << a.max_step_tick;
  EXPECT_GT(a.max_step, 0.0099);
  // Far from the clutch and from the hold: not theirs.
  EXPECT_LT(a.max_step_start, 3e-3);
  EXPECT_LT(a.max_step_stop, 3e-3);
  Recording jumps = rec;
  jumps.rows[15].desired[0] += 0.02;  // just after the clutch
  const StreamAnalysis j =
      analyze_stream(jumps.rows, {"joint_10", "joint_11"}, {"joint_10", "joint_11"}, hand,
                     jumps.sent, kClutch, 0.0, 0.2, 0.01);
  EXPECT_GT(j.max_step_start, 0.019);
  EXPECT_LT(j.max_step_stop, 3e-3);
  // A lost tick right at the hold: not measured rather than measured wrong.
  const auto hold = std::find_if(rec.rows.begin(), rec.rows.end(),
                                 [&](const TelemetryRow& r) { return r.tick == a.hold_tick; });
  ASSERT_NE(hold, rec.rows.end());
  rec.rows.erase(hold);
  const StreamAnalysis lost =
      analyze_stream(rec.rows, {"joint_10", "joint_11"}, {"joint_10", "joint_11"}, hand, rec.sent,
                     kClutch, 0.0, 0.2, 0.01);
  EXPECT_FALSE(lost.hold_s.has_value());
}

// The integration test and scripts read these words: the result keeps them.
TEST(StreamAnalysisTest, TheResultTextNamesEveryFigure) {
  SyntheticHand hand(HandConfig{}, {0.0, 0.0});
  const Recording rec = make_recording(hand, 1.0, 0.001, 1e-5, 20);
  ServoResult r;
  r.planned = 501;
  r.written = rec.sent.size();
  r.status = StreamStatusInfo{};
  r.counts.received = r.counts.accepted = r.written;
  r.analysis = analyze_stream(rec.rows, {"joint_10", "joint_11"}, {"joint_10", "joint_11"}, hand,
                              rec.sent, kClutch, 0.0, 0.2, 0.01);
  const std::string text = format_servo_result(r);
  std::smatch m;
  ASSERT_TRUE(std::regex_search(text, m, std::regex(R"(samples: sent (\d+))"))) << text;
  EXPECT_EQ(std::stoul(m[1]), r.written);
  ASSERT_TRUE(std::regex_search(text, m, std::regex(R"(accepted (\d+), refused (\d+), skipped)")))
      << text;
  EXPECT_EQ(std::stoul(m[1]), r.written);
  ASSERT_TRUE(std::regex_search(text, m, std::regex(R"(link RMS: ([0-9.eE+-]+) rad)"))) << text;
  EXPECT_NEAR(std::stod(m[1]), 1e-5, 0.3e-5);
  ASSERT_TRUE(std::regex_search(text, m, std::regex(R"(hold: ([0-9.]+) ms \(([0-9.]+) periods\))")))
      << text;
  EXPECT_NEAR(std::stod(m[1]), 20.7, 0.05);
  EXPECT_NEAR(std::stod(m[2]), 20.7, 0.05);
  EXPECT_NE(text.find("write -> first tick using it: median 700.0 us"), std::string::npos) << text;
}

}  // namespace
}  // namespace trocar::ctl
