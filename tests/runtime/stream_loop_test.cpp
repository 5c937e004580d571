// A console's stream through the real control loop: the shipped config and models on the sim
// backend, in simulated time (tick() driven by the test), with the gate the DDS bridge uses.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "trocar/app/backends.hpp"
#include "trocar/app/daemon_config.hpp"
#include "trocar/plant/plant.hpp"
#include "trocar/runtime/control_loop.hpp"
#include "trocar/sim_bus/sim_bus.hpp"
#include "trocar/stream/gate.hpp"
#include "trocar/stream/move.hpp"
#include "trocar/testing/allocation_counter.hpp"

namespace trocar::runtime {
namespace {

using app::DaemonConfig;
using stream::StreamKind;

DaemonConfig shipped() {
  DaemonConfig c = app::parse_daemon_config(app::default_config_yaml(), "shipped");
  c.rt.heap_prefault_bytes = 1 << 20;
  c.sim.real_time = false;
  return c;
}

// The hand: from `origin`, a smooth motion of both joints that starts at rest (zero velocity,
// acceleration and jerk): 0.05·(1 − cos 2π·0.8t)² rad.
double hand(double origin, double t, double scale) {
  return origin + scale * 0.05 * std::pow(1.0 - std::cos(2.0 * M_PI * 0.8 * t), 2);
}

class StreamLoopTest : public ::testing::Test {
 protected:
  StreamLoopTest()
      : config_(shipped()),
        bus_(config_.sim),
        models_(app::make_models(config_)),
        loop_(config_, bus_, models_->model, models_->link_model),
        gate_(config_.stream, config_.trajectory, config_.period_s) {
    bus_.configure();
    bus_.activate();
    tick(5);
    loop_.send_command(safety::Command::kEnable);
    tick(20);
    EXPECT_EQ(loop_.status().state, safety::State::kEnabled);
    origin_ = {last_.joints[0].desired_position, last_.joints[1].desired_position};
  }

  // One tick, and the check every test makes of every tick: θd never steps by more than one
  // tick at max_velocity, θ̇d never by more than one tick at max_acceleration.
  void tick(long n = 1) {
    for (long k = 0; k < n; ++k) {
      loop_.tick(now_, 0, false);
      now_ += loop_.period_ns();
      TelemetryRecord r;
      while (loop_.poll_telemetry(r)) {
        if (have_last_) {
          for (std::uint32_t j = 0; j < r.joint_count; ++j) {
            const trajectory::JointLimits& l = config_.trajectory.joints[j];
            const double dp =
                std::abs(r.joints[j].desired_position - last_.joints[j].desired_position);
            const double dv =
                std::abs(r.joints[j].desired_velocity - last_.joints[j].desired_velocity);
            max_dp_ = std::max(max_dp_, dp / (l.max_velocity * 1e-3));
            max_dv_ = std::max(max_dv_, dv / (l.max_acceleration * 1e-3));
          }
        }
        last_ = r;
        have_last_ = true;
        if (r.stream_sequence != 0) last_streamed_tick_ = r.tick;
      }
    }
  }

  // Sends the console's sample for the coming tick: the hand at `t` [s of stream time], stamped
  // half a tick before the tick, taken now.
  stream::Verdict send(const std::string& console, std::uint64_t seq, double t,
                       StreamKind kind = StreamKind::kServo, double scale = 1.0) {
    stream::StreamInput in;
    in.console_id = console;
    in.kind = kind;
    in.sequence = seq;
    in.stamp_ns = now_ - loop_.period_ns() / 2;
    in.received_ns = now_ - loop_.period_ns() / 4;
    in.names = {"joint_10", "joint_11"};
    in.position = {hand(origin_[0], t, scale), hand(origin_[1], t, -scale)};
    stream::StreamSample s;
    const stream::Verdict v = gate_.check(in, true, s);
    if (v.ok()) {
      EXPECT_TRUE(loop_.push_stream(s));
    }
    return v;
  }
  std::vector<stream::StreamEvent> events() {
    std::vector<stream::StreamEvent> out;
    stream::StreamEvent e;
    while (loop_.poll_stream_event(e)) {
      if (e.kind != stream::StreamEvent::Kind::kStarted) gate_.ended(e.stream);
      out.push_back(e);
    }
    return out;
  }

  DaemonConfig config_;
  sim_bus::SimBus bus_;
  std::unique_ptr<LoopModels> models_;
  ControlLoop loop_;
  stream::StreamGate gate_;
  std::int64_t now_ = 1'000'000'000;
  TelemetryRecord last_;
  bool have_last_ = false;
  std::uint64_t last_streamed_tick_ = 0;
  double max_dp_ = 0.0;  // largest |Δθd| per tick, in ticks at max_velocity
  double max_dv_ = 0.0;  // largest |Δθ̇d| per tick, in ticks at max_acceleration
  std::vector<double> origin_;
};

TEST_F(StreamLoopTest, ServoStreamIsTrackedThenHeldWithinDeadlinePlusOnePeriodWithoutAStep) {
  double link_sq = 0.0;
  long n = 0;
  for (int k = 0; k < 2000; ++k) {
    const double t = k * 1e-3;
    ASSERT_TRUE(send("console", static_cast<std::uint64_t>(k + 1), t).ok());
    // The instrument at the tick's instant (the plant's state when the tick reads it) against
    // the hand then: sampled half a tick earlier at t, so at t + 0.5 ms.
    const double link[2] = {bus_.plant().link_position(0), bus_.plant().link_position(1)};
    tick();
    ASSERT_EQ(last_.stream_sequence, static_cast<std::uint64_t>(k + 1));
    if (k > 500) {
      for (std::size_t j = 0; j < 2; ++j) {
        const double e = hand(origin_[j], t + 0.5e-3, j == 0 ? 1.0 : -1.0) - link[j];
        link_sq += e * e;
      }
      ++n;
    }
  }
  EXPECT_EQ(loop_.status().state, safety::State::kTracking);
  EXPECT_TRUE(loop_.status().streaming);
  const double link_rms = std::sqrt(link_sq / (2.0 * static_cast<double>(n)));
  EXPECT_LT(link_rms, 2e-4) << "link-side RMS to the stream";
  std::printf("servo link RMS %g\n", link_rms);
  // The console goes quiet: the hold begins no later than deadline + 1 period after the last
  // sample was taken.
  const std::uint64_t last_tick = last_.tick;
  tick(60);
  const auto deadline_ticks =
      static_cast<std::uint64_t>(std::llround(config_.stream.deadline_s * 1e3));
  EXPECT_LE(last_streamed_tick_ - last_tick, deadline_ticks + 1);
  EXPECT_GE(last_streamed_tick_ - last_tick, deadline_ticks - 1);
  EXPECT_FALSE(loop_.status().streaming);
  EXPECT_EQ(loop_.status().state, safety::State::kEnabled);
  const std::vector<stream::StreamEvent> e = events();
  ASSERT_EQ(e.size(), 2u);
  EXPECT_EQ(e[1].reason, stream::StreamReason::kDeadline);
  EXPECT_LE(max_dp_, 1.0);
  EXPECT_LE(max_dv_, 1.0);
  // The hold brakes within max_acceleration and comes to rest.
  tick(500);
  EXPECT_TRUE(loop_.status().at_rest);
  EXPECT_NEAR(last_.joints[0].desired_velocity, 0.0, 1e-12);
}

TEST_F(StreamLoopTest, AStreamStartingAwayFromTheSetpointIsRefusedAndTheArmStays) {
  origin_[0] += 0.01;                         // the console's hand is 10 mrad off the set point
  ASSERT_TRUE(send("console", 1, 0.0).ok());  // the gate cannot know; the tick refuses it
  tick(5);
  const std::vector<stream::StreamEvent> e = events();
  ASSERT_GE(e.size(), 1u);
  EXPECT_EQ(e[0].kind, stream::StreamEvent::Kind::kRefused);
  EXPECT_EQ(e[0].reason, stream::StreamReason::kCapture);
  EXPECT_NEAR(e[0].value, 0.01, 1e-9);
  EXPECT_FALSE(loop_.status().streaming);
  EXPECT_NEAR(last_.joints[0].desired_position, origin_[0] - 0.01, 1e-12);
}

TEST_F(StreamLoopTest, TrajectoryAndMoveTakeOverFromTheStreamAndAStreamFromTheirEndWithoutAStep) {
  for (int k = 0; k < 400; ++k) {
    ASSERT_TRUE(send("console", static_cast<std::uint64_t>(k + 1), k * 1e-3).ok());
    tick();
  }
  ASSERT_TRUE(loop_.status().streaming);
  // A trajectory mid-stream (the hand is moving): stitched from the stream's desired state.
  trajectory::JointTrajectory tr;
  tr.joint_names = {"joint_10", "joint_11"};
  tr.points.push_back({{0.1, -0.1}, {}, {}, 0.6});
  const trajectory::SubmitResult r = loop_.submit(tr);
  ASSERT_TRUE(r.accepted) << r.text;
  tick(10);  // the status is published every 10 ticks
  {
    trajectory::Outcome early;
    if (loop_.poll_outcome(early)) ADD_FAILURE() << loop_.describe(early);
  }
  EXPECT_FALSE(loop_.status().streaming);
  EXPECT_TRUE(loop_.status().tracking);
  std::vector<stream::StreamEvent> e = events();
  ASSERT_EQ(e.size(), 2u);
  EXPECT_EQ(e[1].reason, stream::StreamReason::kPreempted);
  // The console's next samples belong to the ended stream: a new one must start at the set point.
  tick(800);
  trajectory::Outcome o;
  ASSERT_TRUE(loop_.poll_outcome(o));
  EXPECT_EQ(o.kind, trajectory::OutcomeKind::kSucceeded);
  // A move back, planned from the set point within every limit.
  stream::MoveGoal goal{{"joint_10", "joint_11"}, {0.0, 0.0}};
  const trajectory::JointTrajectory mv = stream::plan_move(
      goal, trajectory::stitch_origin(loop_.desired_snapshot()), config_.trajectory);
  const trajectory::SubmitResult m = loop_.submit(mv);
  ASSERT_TRUE(m.accepted) << m.text;
  tick(static_cast<long>(std::ceil(mv.points[0].time_from_start * 1e3)) + 300);
  ASSERT_TRUE(loop_.poll_outcome(o));
  EXPECT_EQ(o.id, m.id);
  EXPECT_EQ(o.kind, trajectory::OutcomeKind::kSucceeded);
  // A new stream from where the move ended.
  origin_ = {last_.joints[0].desired_position, last_.joints[1].desired_position};
  EXPECT_NEAR(origin_[0], 0.0, 1e-9);
  for (int k = 0; k < 100; ++k) {
    ASSERT_TRUE(send("console", static_cast<std::uint64_t>(1000 + k), k * 1e-3).ok());
    tick();
  }
  EXPECT_TRUE(loop_.status().streaming);
  e = events();
  ASSERT_EQ(e.size(), 1u);
  EXPECT_EQ(e[0].kind, stream::StreamEvent::Kind::kStarted);
  EXPECT_LE(max_dp_, 1.0);
  EXPECT_LE(max_dv_, 1.0);
}

TEST_F(StreamLoopTest, HoldEndsTheStreamAndTheArmBrakesFromWhereItWas) {
  for (int k = 0; k < 300; ++k) {
    ASSERT_TRUE(send("console", static_cast<std::uint64_t>(k + 1), k * 1e-3).ok());
    tick();
  }
  const double v = last_.joints[0].desired_velocity;
  ASSERT_GT(std::abs(v), 0.05);  // moving
  loop_.send_command(safety::Command::kHold);
  tick(2);
  EXPECT_FALSE(loop_.status().streaming);
  const std::vector<stream::StreamEvent> e = events();
  ASSERT_EQ(e.size(), 2u);
  EXPECT_EQ(e[1].reason, stream::StreamReason::kHeld);
  tick(300);
  EXPECT_TRUE(loop_.status().at_rest);
  EXPECT_LE(max_dp_, 1.0);
  EXPECT_LE(max_dv_, 1.0);
}

TEST_F(StreamLoopTest, InterpolateStreamAt500HzIsSmoothAndTracksTheLinkBehindTheStatedDelay) {
  double link_sq = 0.0;
  long n = 0;
  const double delay = config_.stream.interpolate_delay_s;
  for (int k = 0; k < 3000; ++k) {
    const double t = k * 1e-3;
    if (k % 2 == 0) {
      ASSERT_TRUE(
          send("console", static_cast<std::uint64_t>(k / 2 + 1), t, StreamKind::kInterpolate).ok());
    }
    const double link[2] = {bus_.plant().link_position(0), bus_.plant().link_position(1)};
    tick();
    if (k > 1000) {
      for (std::size_t j = 0; j < 2; ++j) {
        // Sampled half a tick before the tick at t, played `delay` later.
        const double e = hand(origin_[j], t + 0.5e-3 - delay, j == 0 ? 1.0 : -1.0) - link[j];
        link_sq += e * e;
      }
      ++n;
    }
  }
  const double link_rms = std::sqrt(link_sq / (2.0 * static_cast<double>(n)));
  EXPECT_LT(link_rms, 2e-4) << "link-side RMS to the stream, delay removed";
  std::printf("interpolate link RMS %g\n", link_rms);
  EXPECT_LE(max_dp_, 1.0);
  EXPECT_LE(max_dv_, 1.0);
}

TEST_F(StreamLoopTest, TickAllocatesNothingWhileStreaming) {
  for (int k = 0; k < 50; ++k) {
    ASSERT_TRUE(send("console", static_cast<std::uint64_t>(k + 1), k * 1e-3).ok());
    tick();
  }
  // Samples prepared ahead: the gate allocates (non-RT); the count covers push and tick only.
  std::vector<stream::StreamSample> samples;
  for (int k = 50; k < 2050; ++k) {
    stream::StreamInput in;
    in.console_id = "console";
    in.sequence = static_cast<std::uint64_t>(k + 1);
    in.stamp_ns = now_ + (k - 50) * loop_.period_ns() - loop_.period_ns() / 2;
    in.received_ns = in.stamp_ns;
    in.names = {"joint_10", "joint_11"};
    in.position = {hand(origin_[0], k * 1e-3, 1.0), hand(origin_[1], k * 1e-3, -1.0)};
    stream::StreamSample s;
    ASSERT_TRUE(gate_.check(in, true, s).ok());
    samples.push_back(s);
  }
  testing::ScopedAllocationCounter counter;
  for (const stream::StreamSample& s : samples) {
    (void)loop_.push_stream(s);
    loop_.tick(now_, 0, false);
    now_ += loop_.period_ns();
    TelemetryRecord r;
    while (loop_.poll_telemetry(r)) {
    }
  }
  EXPECT_EQ(counter.count(), 0u);
  EXPECT_TRUE(loop_.status().streaming);
}

}  // namespace
}  // namespace trocar::runtime
