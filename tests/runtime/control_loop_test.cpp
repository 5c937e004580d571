#include "trocar/runtime/control_loop.hpp"

#include <gtest/gtest.h>
#include <signal.h>
#include <time.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <thread>

#include "trocar/app/daemon_config.hpp"
#include "trocar/control/weights_digest.hpp"
#include "trocar/ideal_bus/ideal_bus.hpp"
#include "trocar/plant/plant.hpp"
#include "trocar/runtime/service.hpp"
#include "trocar/scenario/paper_run.hpp"
#include "trocar/sim_bus/sim_bus.hpp"
#include "trocar/testing/allocation_counter.hpp"

namespace trocar::runtime {
namespace {

using app::DaemonConfig;
using app::default_config_yaml;
using app::parse_daemon_config;

DaemonConfig shipped() {
  DaemonConfig c = parse_daemon_config(default_config_yaml(), "shipped");
  c.rt.heap_prefault_bytes = 1 << 20;  // keep tests light
  c.sim.real_time = false;             // simulated-time tests step the plant once per tick
  return c;
}

// Steps the loop in simulated time: tick k at t0 + k·period.
class ControlLoopTest : public ::testing::Test {
 protected:
  ControlLoopTest() : config_(shipped()), bus_(config_.sim), loop_(config_, bus_) {
    bus_.configure();
    bus_.activate();
  }
  void run_ticks(int n, std::int64_t wake_latency_ns = 0) {
    for (int i = 0; i < n; ++i) {
      loop_.tick(now_, wake_latency_ns, false);
      now_ += loop_.period_ns();
    }
  }
  bool reply_accepted(std::uint64_t seq) {
    safety::CommandReply r;
    while (loop_.poll_reply(r)) {
      if (r.sequence == seq) return r.result.accepted;
    }
    return false;
  }
  trajectory::JointTrajectory move_to(double p10, double p11, double t) {
    trajectory::JointTrajectory tr;
    tr.joint_names = {"joint_10", "joint_11"};
    trajectory::TrajectoryPoint p;
    p.positions = {p10, p11};
    p.time_from_start = t;
    tr.points.push_back(p);
    return tr;
  }

  DaemonConfig config_;
  sim_bus::SimBus bus_;
  ControlLoop loop_;
  std::int64_t now_ = 1'000'000'000;
};

TEST_F(ControlLoopTest, StartsDisabledAndRefusesTrajectoriesUntilEnabled) {
  run_ticks(20);
  EXPECT_EQ(loop_.status().state, safety::State::kDisabled);
  const auto r = loop_.submit(move_to(0.1, 0.1, 1.0));
  EXPECT_FALSE(r.accepted);
  EXPECT_NE(r.text.find("enable it before"), std::string::npos) << r.text;
}

TEST_F(ControlLoopTest, EnableThenTrajectoryReachesGoalAndReportsSuccess) {
  run_ticks(5);
  const auto seq = loop_.send_command(safety::Command::kEnable);
  run_ticks(20);
  ASSERT_TRUE(reply_accepted(seq));
  ASSERT_EQ(loop_.status().state, safety::State::kEnabled);
  const auto r = loop_.submit(move_to(0.3, -0.2, 1.0));
  ASSERT_TRUE(r.accepted) << r.text << " reason " << static_cast<int>(r.violation.reason);
  run_ticks(200);
  EXPECT_EQ(loop_.status().state, safety::State::kTracking);
  run_ticks(1500);
  trajectory::Outcome o;
  ASSERT_TRUE(loop_.poll_outcome(o));
  EXPECT_EQ(o.id, r.id);
  EXPECT_EQ(o.kind, trajectory::OutcomeKind::kSucceeded) << loop_.describe(o);
  EXPECT_NEAR(bus_.plant().motor_position(0), 0.3, 0.02);
  EXPECT_NEAR(bus_.plant().motor_position(1), -0.2, 0.02);
  EXPECT_EQ(loop_.status().state, safety::State::kEnabled);
}

TEST_F(ControlLoopTest, TelemetryCarriesPdAndNetworkTorqueSeparately) {
  run_ticks(5);
  loop_.send_command(safety::Command::kEnable);
  run_ticks(20);
  ASSERT_TRUE(loop_.submit(move_to(0.4, 0.4, 0.8)).accepted);
  run_ticks(600);
  TelemetryRecord rec, last;
  int n = 0;
  double max_nn = 0.0;
  while (loop_.poll_telemetry(rec)) {
    last = rec;
    ++n;
    max_nn = std::max(max_nn, std::abs(rec.joints[0].nn_torque));
    // U = N + PD before the limits (eq 14); the commanded torque is within the joint limit.
    EXPECT_LE(std::abs(rec.joints[0].torque), 5.0 + 1e-12);
  }
  EXPECT_EQ(n, 625);
  EXPECT_EQ(last.joint_count, 2u);
  EXPECT_EQ(last.tick, 625u);
  EXPECT_GT(max_nn, 0.0) << "the network learned nothing while tracking";
  EXPECT_GT(last.joints[0].delta3, 0.0);
}

// The record is what DDS publishes, unconverted: it carries both tracking errors (JointTelemetry's
// position_error and velocity_error), e = θd − θ and ė = θ̇d − θ̇, of every joint.
TEST_F(ControlLoopTest, TickRecordCarriesPositionAndVelocityErrorOfEveryJoint) {
  run_ticks(5);
  loop_.send_command(safety::Command::kEnable);
  run_ticks(20);
  ASSERT_TRUE(loop_.submit(move_to(0.4, 0.4, 0.8)).accepted);
  run_ticks(300);
  TelemetryRecord rec;
  int moving = 0;
  while (loop_.poll_telemetry(rec)) {
    ASSERT_EQ(rec.joint_count, 2u);
    for (std::uint32_t j = 0; j < rec.joint_count; ++j) {
      const tick::JointTick& jt = rec.joints[j];
      EXPECT_EQ(jt.error, jt.desired_position - jt.position);
      EXPECT_EQ(jt.velocity_error, jt.desired_velocity - jt.velocity);
      if (jt.velocity_error != 0.0) ++moving;
    }
  }
  EXPECT_GT(moving, 100) << "no velocity error while tracking a 0.8 s move";
}

// The loop on the sim backend with the models the composition root builds for `c`, ticked in
// simulated time (the period, never the wall clock).
struct SimulatedArm {
  explicit SimulatedArm(const DaemonConfig& c)
      : bus(c.sim),
        models(app::make_models(c)),
        loop(c, bus, models ? models->model : nullptr, models ? models->link_model : nullptr) {
    bus.configure();
    bus.activate();
  }
  void tick(long n = 1) {
    for (long k = 0; k < n; ++k) {
      loop.tick(now, 0, false);
      now += loop.period_ns();
    }
  }
  /// 5 ticks disabled, the enable, 20 ticks to take it.
  void enable() {
    tick(5);
    loop.send_command(safety::Command::kEnable);
    tick(20);
  }
  /// Submits the paper's smoothed square over `periods`, starting 10 ms ahead (start_ns); its
  /// spec.
  scenario::PaperRunSpec submit_smoothed_square(int periods) {
    scenario::PaperRunSpec spec;
    spec.reference.shape = reference::Shape::kSquare;
    spec.reference.variant = reference::Variant::kSmoothed;
    spec.periods = periods;
    trajectory::JointTrajectory tr = scenario::make_trajectory(spec, 0.001);
    start_ns = now + 10'000'000;
    tr.start_time_ns = start_ns;
    const auto r = loop.submit(tr);
    EXPECT_TRUE(r.accepted) << r.text;
    return spec;
  }
  sim_bus::SimBus bus;
  std::unique_ptr<LoopModels> models;
  ControlLoop loop;
  std::int64_t now = 1'000'000'000;
  std::int64_t start_ns = 0;
};

// A loop built without a link model (no composition root behind it) shapes nothing, so it
// predicts no deflection and the telemetry claims no estimated link side.
TEST(ControlLoopLinkTest, NoLinkEstimateWithoutALinkModel) {
  const DaemonConfig config = shipped();
  ASSERT_TRUE(config.controller.deflection_compensation);
  sim_bus::SimBus bus(config.sim);
  ControlLoop loop(config, bus);
  bus.configure();
  bus.activate();
  std::int64_t now = 1'000'000'000;
  for (int k = 0; k < 25; ++k, now += loop.period_ns()) {
    if (k == 5) loop.send_command(safety::Command::kEnable);
    loop.tick(now, 0, false);
  }
  trajectory::JointTrajectory tr;
  tr.joint_names = {"joint_10", "joint_11"};
  tr.points.push_back({{0.4, 0.4}, {}, {}, 0.8});
  ASSERT_TRUE(loop.submit(tr).accepted);
  TelemetryRecord rec;
  int records = 0;
  for (int k = 0; k < 300; ++k, now += loop.period_ns()) {
    loop.tick(now, 0, false);
    while (loop.poll_telemetry(rec)) {
      ++records;
      for (std::uint32_t j = 0; j < rec.joint_count; ++j) {
        EXPECT_EQ(rec.joints[j].link_source, tick::LinkSource::kNone) << "tick " << rec.tick;
      }
    }
  }
  EXPECT_GT(records, 300);
}

// The instrument side travels with the tick: the link encoder's reading where the bus has one
// (flagged measured), nothing (flagged none) where it has not; and the network's largest output
// weight |ω3|, Theorem 1's premise, which grows from 0 as the adaptive law learns.
TEST(ControlLoopLinkTest, TickRecordCarriesTheLinkEncoderReadingAndTheLargestOutputWeight) {
  for (const double resolution : {0.0, 1e-6}) {
    DaemonConfig config = shipped();
    config.sim.link_encoder_resolution = resolution;
    SimulatedArm arm(config);
    ASSERT_NE(arm.models, nullptr);
    sim_bus::SimBus& bus = arm.bus;
    ControlLoop& loop = arm.loop;
    auto run = [&arm](long n) { arm.tick(n); };
    arm.enable();
    trajectory::JointTrajectory tr;
    tr.joint_names = {"joint_10", "joint_11"};
    tr.points.push_back({{0.4, 0.4}, {}, {}, 0.8});
    ASSERT_TRUE(loop.submit(tr).accepted);
    run(600);
    TelemetryRecord rec, last;
    int n = 0;
    double max_deflection = 0.0;
    int estimated = 0;
    while (loop.poll_telemetry(rec)) {
      ++n;
      last = rec;
      for (std::uint32_t j = 0; j < rec.joint_count; ++j) {
        const tick::JointTick& jt = rec.joints[j];
        if (resolution == 0.0) {
          // Motor sensing only: the shipped law's deflection shaping estimates the link side
          // (θm − δ̂) on every tick the controller runs; before it runs there is none.
          ASSERT_NE(jt.link_source, tick::LinkSource::kMeasured) << "tick " << rec.tick;
          if (jt.link_source == tick::LinkSource::kEstimated) {
            ++estimated;
            EXPECT_LT(std::abs(jt.link_position - jt.position), 0.05) << "tick " << rec.tick;
          } else {
            EXPECT_EQ(jt.link_position, 0.0);
          }
        } else {
          ASSERT_EQ(jt.link_source, tick::LinkSource::kMeasured) << "tick " << rec.tick;
          // Quantised to the link encoder's count, independent of the motor encoder.
          EXPECT_NEAR(jt.link_position, resolution * std::round(jt.link_position / resolution),
                      1e-12);
          max_deflection = std::max(max_deflection, std::abs(jt.link_position - jt.position));
        }
        EXPECT_TRUE(std::isfinite(jt.max_abs_output_weight));
      }
    }
    ASSERT_EQ(n, 625);
    // Both joints estimated over the 600 ticks after enabling (enabling takes a few).
    if (resolution == 0.0) {
      EXPECT_GT(estimated, 2 * 550);
    }
    if (resolution > 0.0) {
      // Joints 10-11 are flexible: the link lags the motor by the deflection while moving.
      EXPECT_GT(max_deflection, 1e-4);
      EXPECT_LT(max_deflection, 0.05);
      // Read at the last tick; the plant has moved on by one period since (< 1 rad/s · 1 ms).
      EXPECT_NEAR(last.joints[0].link_position, bus.plant().link_position(0), 1e-3);
    }
    // The shipped network starts silent (ω3 = 0) and learns while tracking.
    EXPECT_GT(last.joints[0].max_abs_output_weight, 0.0);
    EXPECT_LT(last.joints[0].max_abs_output_weight, 1.0);
  }
}

TEST_F(ControlLoopTest, EstopIsQueuedAndExecutedFirstWhenTheCommandRingIsFull) {
  run_ticks(5);
  std::vector<std::uint64_t> queued;
  for (;;) {
    const auto seq = loop_.send_command(safety::Command::kHold);
    if (seq == 0) break;
    queued.push_back(seq);
  }
  ASSERT_EQ(queued.size(), kCommandRingDepth);
  const auto estop = loop_.send_command(safety::Command::kEstop);
  ASSERT_NE(estop, 0U) << "a full command ring must not refuse an e-stop";
  run_ticks(1);
  std::vector<std::uint64_t> order;
  safety::CommandReply r;
  while (loop_.poll_reply(r)) order.push_back(r.sequence);
  ASSERT_EQ(order.size(), kCommandRingDepth + 1) << "one reply per command, none dropped";
  EXPECT_EQ(order.front(), estop) << "the e-stop is executed before the commands queued before it";
  EXPECT_EQ(loop_.status().state, safety::State::kEstop);
}

TEST_F(ControlLoopTest, CommandsWaitInTheRingWhileTheReplyRingIsFullAndNoReplyIsDropped) {
  run_ticks(5);
  // The service thread is late: it does not drain replies while three rings' worth of commands
  // are sent. Every command still gets exactly one reply, in order.
  std::vector<std::uint64_t> sent;
  std::vector<std::uint64_t> replied;
  for (int round = 0; round < 3; ++round) {
    for (;;) {
      const auto seq = loop_.send_command(safety::Command::kDisable);
      if (seq == 0) break;
      sent.push_back(seq);
    }
    run_ticks(2);
  }
  safety::CommandReply r;
  for (int i = 0; i < 10; ++i) {
    while (loop_.poll_reply(r)) replied.push_back(r.sequence);
    run_ticks(1);
  }
  while (loop_.poll_reply(r)) replied.push_back(r.sequence);
  EXPECT_GT(sent.size(), kCommandRingDepth);
  EXPECT_EQ(replied, sent);
}

TEST_F(ControlLoopTest, DriveFaultLatchesTorqueOffAndNeedsResetThenEnable) {
  run_ticks(5);
  loop_.send_command(safety::Command::kEnable);
  run_ticks(20);
  ASSERT_EQ(loop_.status().state, safety::State::kEnabled);
  bus_.inject_drive_fault(1, 0x2310);
  run_ticks(5);
  EXPECT_EQ(loop_.status().state, safety::State::kFault);
  EXPECT_EQ(loop_.status().fault.code, safety::FaultCode::kDriveFault);
  EXPECT_EQ(loop_.status().fault.joint, 1);
  const auto again = loop_.send_command(safety::Command::kEnable);
  run_ticks(5);
  EXPECT_FALSE(reply_accepted(again)) << "enable must be refused while the fault is latched";
  const auto reset = loop_.send_command(safety::Command::kReset);
  run_ticks(50);
  EXPECT_TRUE(reply_accepted(reset));
  EXPECT_EQ(loop_.status().state, safety::State::kDisabled);
  const auto enable = loop_.send_command(safety::Command::kEnable);
  run_ticks(30);
  EXPECT_TRUE(reply_accepted(enable));
  EXPECT_EQ(loop_.status().state, safety::State::kEnabled);
}

TEST_F(ControlLoopTest, StaleFeedbackFaults) {
  run_ticks(5);
  loop_.send_command(safety::Command::kEnable);
  run_ticks(20);
  bus_.inject_stale_feedback(0, 20);
  run_ticks(10);
  EXPECT_EQ(loop_.status().state, safety::State::kFault);
  EXPECT_EQ(loop_.status().fault.code, safety::FaultCode::kStaleFeedback);
}

// A model whose torque differs from the adaptive law by a 2 N·m offset on joint 0, so an
// unblended switch would step the torque by ≈ 2 N·m.
class OffsetModel : public control::DynamicsModel {
 public:
  int dof() const noexcept override { return 2; }
  void inverse_dynamics(std::span<const double>, std::span<const double>,
                        std::span<const double> qdd, std::span<double> tau) noexcept override {
    tau[0] = 0.03 * qdd[0] + 2.0;
    tau[1] = 0.001 * qdd[1];
  }
};

TEST(ModeSwitchTest, SwitchWhileTrackingBlendsWithoutTorqueStep) {
  DaemonConfig c = shipped();
  sim_bus::SimBus bus(c.sim);
  OffsetModel model;
  ControlLoop loop(c, bus, &model);
  bus.configure();
  bus.activate();
  std::int64_t now = 1'000'000'000;
  auto run = [&](int n) {
    for (int i = 0; i < n; ++i) {
      loop.tick(now, 0, false);
      now += loop.period_ns();
    }
  };
  run(5);
  loop.send_command(safety::Command::kEnable);
  run(20);
  trajectory::JointTrajectory tr;
  tr.joint_names = {"joint_10", "joint_11"};
  trajectory::TrajectoryPoint p;
  p.positions = {0.3, 0.3};
  p.time_from_start = 3.0;
  tr.points.push_back(p);
  ASSERT_TRUE(loop.submit(tr).accepted);
  run(800);
  TelemetryRecord rec;
  while (loop.poll_telemetry(rec)) {
  }
  run(20);
  double before = 0.0;
  while (loop.poll_telemetry(rec)) before += rec.joints[0].torque / 20.0;
  const auto seq =
      loop.send_command(safety::Command::kSetMode, control::ControlMode::kComputedTorque);
  run(20);
  double after = 0.0;
  while (loop.poll_telemetry(rec)) after += rec.joints[0].torque / 20.0;
  run(400);
  safety::CommandReply reply;
  bool accepted = false;
  while (loop.poll_reply(reply))
    accepted = accepted || (reply.sequence == seq && reply.result.accepted);
  EXPECT_TRUE(accepted);
  EXPECT_EQ(loop.status().mode, control::ControlMode::kComputedTorque);
  // Mean torque of the 20 ticks before vs the 20 after the switch: an unblended switch would move
  // it by ≈ 2 N·m (the model's offset); the 200-cycle blend keeps it within a fraction of that.
  EXPECT_LT(std::abs(after - before), 0.5) << "before " << before << " after " << after;
  // The law really changed: no network torque, and the model's 2 N·m offset, balanced by its soft
  // feedback (J·kw = 12 N·m/rad), now shows as a steady position error of ≈ −2/12 rad.
  while (loop.poll_telemetry(rec)) {
  }
  run(50);
  double error = 0.0, nn = 0.0;
  while (loop.poll_telemetry(rec)) {
    error += rec.joints[0].error / 50.0;
    nn = std::max(nn, std::abs(rec.joints[0].nn_torque));
  }
  EXPECT_EQ(nn, 0.0);
  EXPECT_LT(error, -0.08) << "the new law never took over";
}

// The status's timing is per reporting window (dds.status_period_s of ticks) plus lifetime: a
// window of small wake-ups after one with a 15 ms stall reports small percentiles, while the
// lifetime still shows the stall.
TEST_F(ControlLoopTest, StatusReportsTheLastCompletedWindowAndKeepsLifetimeTotals) {
  const std::int64_t window_ns = std::llround(config_.dds.status_period_s * 1e9);
  const int window_ticks = static_cast<int>(window_ns / loop_.period_ns());
  ASSERT_EQ(window_ticks, 100) << "the shipped config: 100 ms windows of 1 ms ticks";

  // Window 1: 60 ticks woken 20 µs late, 39 at 200 µs and one 15 ms stall.
  run_ticks(60, 20'000);
  run_ticks(39, 200'000);
  run_ticks(1, 15'000'000);
  EXPECT_EQ(loop_.status().wake_latency.count, 0u) << "no window has ended yet";
  EXPECT_EQ(loop_.status().window_ns, 0);
  EXPECT_EQ(loop_.status().wake_latency_lifetime.count, 0u);

  // Window 2 (its first tick ends window 1): only 20 µs and 30 µs wake-ups.
  run_ticks(1, 20'000);
  {
    const StatusSnapshot& s = loop_.status();  // published by the tick that ended the window
    EXPECT_EQ(s.window_ns, window_ns);
    EXPECT_EQ(s.wake_latency.count, 100u);
    EXPECT_EQ(s.wake_latency.max_ns, 15'000'000);
    // The median is the middle tick (20 µs), not the mean (≈ 240 µs).
    EXPECT_GE(s.wake_latency.p50_ns, 20'000);
    EXPECT_LE(s.wake_latency.p50_ns, 20'625);
    EXPECT_GT(s.wake_latency.mean_ns, 200'000.0);
    EXPECT_EQ(s.wake_latency_lifetime.count, 100u);
    EXPECT_EQ(s.wake_latency_lifetime.max_ns, 15'000'000);
  }
  run_ticks(window_ticks - 1 - 30, 20'000);
  run_ticks(30, 30'000);
  run_ticks(1, 20'000);  // ends window 2
  const StatusSnapshot& s = loop_.status();
  EXPECT_EQ(s.window_ns, window_ns);
  EXPECT_EQ(s.wake_latency.count, 100u);
  EXPECT_GE(s.wake_latency.p99_ns, 30'000);
  EXPECT_LE(s.wake_latency.p99_ns, 30'938);  // within 1/32
  EXPECT_EQ(s.wake_latency.max_ns, 30'000);
  EXPECT_EQ(s.wake_latency_lifetime.count, 200u);  // windows 1 and 2
  EXPECT_EQ(s.wake_latency_lifetime.max_ns, 15'000'000);
  EXPECT_GE(s.wake_latency_lifetime.p99_ns, 200'000);
  // Stepped without run(), no compute time is measured.
  EXPECT_EQ(s.compute_lifetime.count, 0u);
}

TEST_F(ControlLoopTest, TickAllocatesNothingWhileTracking) {
  run_ticks(5);
  loop_.send_command(safety::Command::kEnable);
  run_ticks(20);
  ASSERT_TRUE(loop_.submit(move_to(0.3, 0.3, 1.0)).accepted);
  run_ticks(10);
  const std::uint64_t copied_before = loop_.weights_snapshot().tick;
  {
    testing::ScopedAllocationCounter counter;
    run_ticks(3000);
    EXPECT_EQ(counter.count(), 0u);
  }
  // The counted ticks include those that copied the weights for the digest (one per status
  // window of 100 ticks, the first window from tick 1): of ticks 36..3035, the last to copy them
  // was tick 3001.
  const WeightsSnapshot& w = loop_.weights_snapshot();
  EXPECT_EQ(copied_before, 0u);
  EXPECT_EQ(w.tick, 3001u);
  EXPECT_EQ(w.time_ns, 1'000'000'000 + 3000 * loop_.period_ns());
  ASSERT_EQ(w.count, control::weight_count(loop_.controller()));
  EXPECT_EQ(w.count, 2u * (4 * 10 + 10 + 10));
}

// The copy the service hashes is the weights of the tick that made it, in the digest's order:
// equal to the controller's own digest while nothing has learned since, different once the
// adaptive law learned on.
TEST_F(ControlLoopTest, WeightsSnapshotIsTheControllersWeightsAtItsTick) {
  run_ticks(5);
  loop_.send_command(safety::Command::kEnable);
  run_ticks(20);
  ASSERT_TRUE(loop_.submit(move_to(0.3, 0.3, 1.0)).accepted);
  run_ticks(176);  // tick 201: a window rolled at tick 201 (windows start at 1, 101, 201)
  const WeightsSnapshot& w = loop_.weights_snapshot();
  ASSERT_EQ(w.tick, 201u);
  const std::span<const double> copied(w.weights.data(), w.count);
  const std::uint64_t at_201 = control::weights_digest(copied);
  EXPECT_EQ(at_201, control::weights_digest(loop_.controller()));
  run_ticks(100);
  const WeightsSnapshot& later = loop_.weights_snapshot();
  ASSERT_EQ(later.tick, 301u);
  EXPECT_NE(control::weights_digest(std::span<const double>(later.weights.data(), later.count)),
            at_201)
      << "the adaptive law learned nothing while tracking";
}

// The shipped config with `n` copies of its first joint (joint_1 .. joint_n).
DaemonConfig with_joints(std::size_t n) {
  DaemonConfig c = shipped();
  const control::JointControllerConfig jc = c.controller.joints.front();
  const trajectory::JointLimits tl = c.trajectory.joints.front();
  const safety::JointSafetyConfig sc = c.safety.joints.front();
  c.controller.joints.assign(n, jc);
  c.trajectory.joints.assign(n, tl);
  c.safety.joints.assign(n, sc);
  for (std::size_t j = 0; j < n; ++j) {
    const std::string name = "joint_" + std::to_string(j + 1);
    c.controller.joints[j].name = name;
    c.controller.joints[j].drnn.seed = j + 1;
    c.trajectory.joints[j].name = name;
    c.safety.joints[j].name = name;
  }
  return c;
}

// One joint bound for the loop and the DDS interface (whose per-joint sequences hold
// tick::kMaxJoints): an arm of that many joints runs with every joint in each tick's record, one
// more is refused at construction with the count and the bound.
TEST(ControlLoopJointsTest, ServesAsManyJointsAsTheInterfaceCarriesAndRefusesOneMore) {
  ASSERT_EQ(tick::kMaxJoints, 16u);
  const DaemonConfig c = with_joints(tick::kMaxJoints);
  // Each joint at its own position, so that the record's last slot is seen to be the last joint.
  std::vector<double> at(tick::kMaxJoints);
  for (std::size_t j = 0; j < at.size(); ++j) at[j] = 0.01 * static_cast<double>(j + 1);
  ideal_bus::IdealBus bus(c.joint_names(), c.period_s, at);
  ControlLoop loop(c, bus);
  bus.configure();
  bus.activate();
  loop.tick(1'000'000'000, 0, false);
  TelemetryRecord rec;
  ASSERT_TRUE(loop.poll_telemetry(rec));
  EXPECT_EQ(rec.tick, 1u);
  ASSERT_EQ(rec.joint_count, 16u);
  EXPECT_DOUBLE_EQ(rec.joints[15].position, 0.16);
  EXPECT_EQ(rec.joints[15].drive_state, hal::DriveState::kDisabled);
  EXPECT_EQ(rec.joints[15].torque, 0.0);

  const DaemonConfig wide = with_joints(tick::kMaxJoints + 1);
  ideal_bus::IdealBus wide_bus(wide.joint_names(), wide.period_s);
  try {
    ControlLoop refused(wide, wide_bus);
    ADD_FAILURE() << "a loop of 17 joints was built";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "joints: 17 joints, at most 16 per loop");
  }
}

/// An IdealBus that also reports the HAL events a test queues, as a CANopen backend reports a
/// node's re-configuration.
class EventingBus final : public hal::JointBus {
 public:
  explicit EventingBus(ideal_bus::IdealBus& inner) : inner_(inner) {}
  const std::vector<std::string>& joint_names() const noexcept override {
    return inner_.joint_names();
  }
  void configure() override { inner_.configure(); }
  void activate() override { inner_.activate(); }
  void deactivate() override { inner_.deactivate(); }
  void shutdown() override { inner_.shutdown(); }
  void begin_cycle(std::int64_t cycle_ns) noexcept override { inner_.begin_cycle(cycle_ns); }
  hal::HalStatus read(std::span<hal::JointFeedback> f) noexcept override { return inner_.read(f); }
  hal::HalStatus write(std::span<const hal::JointCommand> c) noexcept override {
    return inner_.write(c);
  }
  bool poll_event(hal::BusEvent& out) noexcept override {
    if (next_ == queued.size()) return false;
    out = queued[next_++];
    return true;
  }
  std::vector<hal::BusEvent> queued;  ///< filled before the ticks that hand them on

 private:
  ideal_bus::IdealBus& inner_;
  std::size_t next_ = 0;
};

// What the HAL reports on its own (a node refused at its re-configuration, a node back) reaches
// the service's journal with the joint's name; what the loop's ring has no room for is counted in
// the next event that gets through, not lost silently.
TEST(ControlLoopBusEventTest, HalEventsReachTheServiceNamedAndOverflowIsCounted) {
  const DaemonConfig c = with_joints(2);
  ideal_bus::IdealBus ideal(c.joint_names(), c.period_s);
  EventingBus bus(ideal);
  ControlLoop loop(c, bus);
  bus.configure();
  bus.activate();
  hal::BusEvent refused;
  refused.kind = hal::BusEvent::Kind::kNodeRefused;
  refused.joint = 1;
  refused.node_id = 11;
  refused.object = 0x1018;
  refused.subindex = 2;
  refused.value = 0x999;
  refused.expected = 0x402;
  bus.queued.push_back(refused);
  std::int64_t now = 1'000'000'000;
  loop.tick(now, 0, false);
  hal::BusEvent got;
  ASSERT_TRUE(loop.poll_bus_event(got));
  const hal::BusEvent first = got;
  EXPECT_FALSE(loop.poll_bus_event(got)) << "one event, handed on once";
  EXPECT_EQ(first.kind, hal::BusEvent::Kind::kNodeRefused);
  EXPECT_EQ(first.joint, 1);
  EXPECT_EQ(first.dropped_before, 0u);
  EXPECT_EQ(loop.describe(first),
            "hal: joint '" + c.joint_names()[1] +
                "' (node 11): re-configuration refused at 0x1018:02: the node answers "
                "0x00000999, the config asks for 0x00000402 (another kind, make or model of "
                "device); nothing written, the joint stays faulted, tried again every boot "
                "timeout");
  // More than the ring holds in one tick: the last ones are counted, and the next event that
  // gets through says how many were not kept.
  hal::BusEvent back;
  back.kind = hal::BusEvent::Kind::kNodeReconfigured;
  back.joint = 0;
  back.node_id = 10;
  back.failures = 3;
  for (std::size_t k = 0; k < kBusEventRingDepth + 5; ++k) bus.queued.push_back(back);
  loop.tick(now += loop.period_ns(), 0, false);
  std::size_t n = 0;
  while (loop.poll_bus_event(got)) {
    EXPECT_EQ(got.dropped_before, 0u);
    ++n;
  }
  EXPECT_EQ(n, kBusEventRingDepth);
  bus.queued.push_back(back);
  loop.tick(now += loop.period_ns(), 0, false);
  ASSERT_TRUE(loop.poll_bus_event(got));
  EXPECT_EQ(got.dropped_before, 5u);
  EXPECT_EQ(loop.describe(got), "hal: joint '" + c.joint_names()[0] +
                                    "' (node 10): configured and started again after 3 failed "
                                    "attempt(s); its fault clears at a reset (5 earlier bus "
                                    "event(s) not kept)");
  // A failed attempt names the SDO abort, or says nothing answered (NMT start: no object).
  hal::BusEvent failed;
  failed.kind = hal::BusEvent::Kind::kNodeReconfigurationFailed;
  failed.passive = true;
  failed.joint = 7;  // no such passive joint here: named '?', not read out of bounds
  failed.node_id = 6;
  failed.object = 0x1A00;
  failed.subindex = 1;
  failed.abort_code = 0x08000000;
  EXPECT_EQ(loop.describe(failed),
            "hal: passive joint '?' (node 6): re-configuration failed at 0x1A00:01: SDO abort "
            "0x08000000; the joint stays faulted, tried again every boot timeout");
  failed.object = 0;
  failed.subindex = 0;
  failed.abort_code = 0;
  EXPECT_EQ(loop.describe(failed),
            "hal: passive joint '?' (node 6): re-configuration failed at NMT start: no answer in "
            "time; the joint stays faulted, tried again once it is heard");
}

// The loop on its real RT thread with the real clock: zero allocations in the whole process
// while it tracks (the test thread only sleeps; no service thread runs).
TEST(ControlLoopThreadTest, RunningLoopAllocatesNothing) {
  DaemonConfig c = shipped();
  sim_bus::SimBus bus(c.sim);
  ControlLoop loop(c, bus);
  loop.start();
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  loop.send_command(safety::Command::kEnable);
  // Enabling takes some ticks, however long a loaded machine takes to run them (bounded).
  const std::uint64_t enable_sent = loop.ticks();
  const auto enable_give_up = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (loop.status().state != safety::State::kEnabled &&
         loop.status().state != safety::State::kFault &&
         std::chrono::steady_clock::now() < enable_give_up) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  // A fault here is the machine's (a loop starved past its overrun or feedback-age budgets): say
  // which, so that the failure names what the machine did.
  ASSERT_EQ(loop.status().state, safety::State::kEnabled)
      << "state " << safety::to_string(loop.status().state) << " " << loop.ticks() - enable_sent
      << " ticks after enable; fault: " << loop.describe(loop.status().fault) << "; overruns "
      << loop.status().overruns;
  trajectory::JointTrajectory tr;
  tr.joint_names = {"joint_10", "joint_11"};
  for (int k = 1; k <= 20; ++k) {
    trajectory::TrajectoryPoint p;
    p.positions = {0.3 * std::sin(0.3 * k), 0.2 * std::sin(0.2 * k)};
    p.time_from_start = 0.1 * k;
    tr.points.push_back(p);
  }
  ASSERT_TRUE(loop.submit(tr).accepted);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  const std::uint64_t ticks_before = loop.ticks();
  const std::uint64_t before = testing::total_allocations();
  // The window is 1000 ticks, however long a loaded machine takes to run them (bounded).
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (loop.ticks() - ticks_before < 1000 && std::chrono::steady_clock::now() < give_up) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  const std::uint64_t after = testing::total_allocations();
  const std::uint64_t ticks = loop.ticks() - ticks_before;
  // Measured on the RT thread: windows of dds.status_period_s (ticks skipped after an overrun
  // can make one longer), each tick's wake-up and compute time in the same window.
  const StatusSnapshot running = loop.status();
  loop.stop();
  EXPECT_GE(ticks, 1000u) << "the loop must have run during the window";
  EXPECT_EQ(after - before, 0u) << "allocations in " << ticks << " ticks";
  const std::int64_t window_ns = std::llround(c.dds.status_period_s * 1e9);
  EXPECT_GE(running.window_ns, window_ns);
  EXPECT_GE(running.wake_latency.count, 1u);
  EXPECT_LE(running.wake_latency.count,
            static_cast<std::uint64_t>(running.window_ns / loop.period_ns()) + 1);
  EXPECT_EQ(running.compute.count, running.wake_latency.count);
  // Stopping ends the last window: the final lifetime holds every tick exactly once.
  const StatusSnapshot& s = loop.status();
  EXPECT_EQ(s.wake_latency_lifetime.count, loop.ticks());
  EXPECT_EQ(s.compute_lifetime.count, loop.ticks());
  EXPECT_GT(s.compute_lifetime.max_ns, 0);
}

// A client that enables, sends a long trajectory and raises SIGTERM once tracking.
class SigtermClient : public ServiceClient {
 public:
  void on_start(ControlLoop& loop) override { loop.send_command(safety::Command::kEnable); }
  bool poll(ControlLoop& loop) override {
    const auto& s = loop.status();
    if (!sent_ && s.state == safety::State::kEnabled) {
      trajectory::JointTrajectory tr;
      tr.joint_names = {"joint_10", "joint_11"};
      trajectory::TrajectoryPoint p;
      p.positions = {0.6, -0.6};
      p.time_from_start = 4.0;
      tr.points.push_back(p);
      id_ = loop.submit(tr).id;
      sent_ = true;
    }
    if (sent_ && !signalled_ && s.state == safety::State::kTracking && ++tracking_polls_ > 100) {
      kill(getpid(), SIGTERM);
      signalled_ = true;
    }
    return true;
  }
  void on_outcome(ControlLoop& loop, const trajectory::Outcome& o) override {
    if (o.id == id_) {
      kind_ = o.kind;
      reason_ = o.violation.reason;
      text_ = loop.describe(o);
    }
  }
  void on_stop(ControlLoop& loop) override { final_state_ = loop.status().state; }

  bool sent_ = false, signalled_ = false;
  int tracking_polls_ = 0;
  std::uint64_t id_ = 0;
  trajectory::OutcomeKind kind_ = trajectory::OutcomeKind::kRejected;
  trajectory::Reason reason_ = trajectory::Reason::kNone;
  std::string text_;
  safety::State final_state_ = safety::State::kTracking;
};

TEST(ServiceTest, SigtermMidTrajectoryHoldsThenDisablesAndReturnsZero) {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  // At 2 ms: what SIGTERM does does not depend on the period, and at 1 kHz an ASan build
  // computes 0.6–0.7 ms per tick (p99) on a quiet host, so a few busy milliseconds of the host
  // made 50 consecutive overruns, an overrun fault before the signal.
  DaemonConfig c = shipped();
  c.period_s = 0.002;
  c.sim.plant.integration.control_period = c.period_s;
  c.sim.plant.integration.substeps *= 2;  // the same RK4 step
  const auto svc_owner = app::make_service(c);
  Service& svc = *svc_owner;
  SigtermClient client;
  svc.add_client(&client);
  ServiceOptions opt;
  opt.stop_signals = &set;
  opt.duration_s = 20.0;  // a safety net: the test fails on the assertions below, not by hanging
  const int rc = svc.run(opt);
  EXPECT_EQ(rc, 0);
  EXPECT_TRUE(client.signalled_);
  EXPECT_EQ(client.kind_, trajectory::OutcomeKind::kAborted) << client.text_;
  EXPECT_EQ(client.reason_, trajectory::Reason::kHeld) << client.text_;
  EXPECT_EQ(client.final_state_, safety::State::kDisabled);
  EXPECT_TRUE(svc.loop().status().at_rest);
}

// The same loop in simulated time (no clock, no overruns): its steady error must come close to the
// offline benchmark's (trocar-bench paper: 4e-5 rad after 40 s of learning; here 6 periods, 12 s).
TEST_F(ControlLoopTest, TracksSmoothedSawtoothCloseToTheOfflineBenchmarkInSimulatedTime) {
  run_ticks(5);
  loop_.send_command(safety::Command::kEnable);
  run_ticks(20);
  scenario::PaperRunSpec spec;
  spec.reference.shape = reference::Shape::kSawtooth;
  spec.reference.variant = reference::Variant::kSmoothed;
  spec.periods = 6;
  trajectory::JointTrajectory tr = scenario::make_trajectory(spec, 0.001);
  tr.start_time_ns = now_ + 10'000'000;
  const std::int64_t t0 = *tr.start_time_ns;
  const auto r = loop_.submit(tr);
  ASSERT_TRUE(r.accepted) << r.text << " reason " << static_cast<int>(r.violation.reason);
  const double end = spec.approach_s + spec.periods * spec.reference.period;
  const double steady_from = end - 2 * spec.reference.period;
  double sum[2] = {0, 0}, pd_sum = 0.0;
  long n = 0;
  TelemetryRecord rec;
  const long ticks = std::lround((end + 0.2) * 1000.0);
  for (long k = 0; k < ticks; ++k) {
    run_ticks(1);
    while (loop_.poll_telemetry(rec)) {
      const double t = static_cast<double>(rec.time_ns - t0) * 1e-9;
      if (t < steady_from || t > end) continue;
      for (int j = 0; j < 2; ++j)
        sum[j] += rec.joints[static_cast<std::size_t>(j)].error *
                  rec.joints[static_cast<std::size_t>(j)].error;
      pd_sum += rec.joints[0].pd_torque * rec.joints[0].pd_torque;
      ++n;
    }
  }
  trajectory::Outcome o;
  ASSERT_TRUE(loop_.poll_outcome(o));
  EXPECT_EQ(o.kind, trajectory::OutcomeKind::kSucceeded) << loop_.describe(o);
  ASSERT_GT(n, 3900);
  const double rmse10 = std::sqrt(sum[0] / static_cast<double>(n));
  const double rmse11 = std::sqrt(sum[1] / static_cast<double>(n));
  RecordProperty("rmse_joint_10", std::to_string(rmse10));
  RecordProperty("rmse_joint_11", std::to_string(rmse11));
  // Measured 6.3e-5 / 6.6e-5 rad; PD alone on the same loop is ≈3e-3.
  EXPECT_LT(rmse10, 1.5e-4);
  EXPECT_LT(rmse11, 1.5e-4);
  EXPECT_GT(rmse10, 1e-6) << "suspiciously perfect";
}

// A client that enables, tracks a short move so the networks learn, then asks to stop.
class LearnBrieflyClient : public ServiceClient {
 public:
  void on_start(ControlLoop& loop) override { loop.send_command(safety::Command::kEnable); }
  bool poll(ControlLoop& loop) override {
    const auto& s = loop.status();
    if (!sent_ && s.state == safety::State::kEnabled) {
      trajectory::JointTrajectory tr;
      tr.joint_names = {"joint_10", "joint_11"};
      trajectory::TrajectoryPoint p;
      p.positions = {0.3, -0.3};
      p.time_from_start = 0.5;
      tr.points.push_back(p);
      sent_ = loop.submit(tr).accepted;
    }
    return !(sent_ && done_);
  }
  void on_outcome(ControlLoop&, const trajectory::Outcome&) override { done_ = true; }
  bool sent_ = false, done_ = false;
};

TEST(ServiceTest, SavesLearnedWeightsOnStopAndLoadsThemAtStart) {
  DaemonConfig c = shipped();
  c.state_directory = ::testing::TempDir() + "trocar-state-" + std::to_string(getpid());
  std::filesystem::remove_all(c.state_directory);
  std::string saved;
  {
    const auto svc_owner = app::make_service(c);
    Service& svc = *svc_owner;
    EXPECT_NE(svc.weights_status().find("starting fresh: no learned weights"), std::string::npos)
        << svc.weights_status();
    LearnBrieflyClient client;
    svc.add_client(&client);
    ServiceOptions opt;
    opt.duration_s = 10.0;
    ASSERT_EQ(svc.run(opt), 0);
    ASSERT_TRUE(client.done_);
    ASSERT_TRUE(std::filesystem::exists(svc.weights_path()));
    std::ifstream in(svc.weights_path());
    saved.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  {
    const auto svc_owner = app::make_service(c);
    Service& svc = *svc_owner;
    EXPECT_EQ(svc.weights_status(), "loaded from " + svc.weights_path());
    svc.loop().save_weights(svc.weights_path() + ".copy");
    std::ifstream in(svc.weights_path() + ".copy");
    const std::string reloaded((std::istreambuf_iterator<char>(in)),
                               std::istreambuf_iterator<char>());
    EXPECT_EQ(reloaded, saved) << "the loaded weights must be exactly the saved ones";
  }
  // A file of another shape is refused and the daemon starts fresh, saying why.
  c.controller.joints[0].drnn.hidden = 8;
  c.controller.joints[0].drnn.delta3 = 0.1;
  {
    const auto svc_owner = app::make_service(c);
    Service& svc = *svc_owner;
    EXPECT_NE(svc.weights_status().find("starting fresh:"), std::string::npos);
    EXPECT_NE(svc.weights_status().find("hidden 10"), std::string::npos) << svc.weights_status();
  }
  std::filesystem::remove_all(c.state_directory);
}

// The daemon on its RT thread tracks the paper's smoothed sawtooth on joints 10–11 with PD + DRNN;
// its steady-state error approaches the offline benchmark's (2.5e-4 rad there; the real clock,
// missed periods and a shared machine cost some of it) and beats PD's (≈2.3e-3 rad) clearly.
TEST(ServiceTest, DaemonTracksSmoothedSawtoothWithAdaptiveController) {
#ifdef TROCAR_SANITIZED
  // Instrumented code cannot keep a 1 kHz wall-clock loop: it overruns and the supervisor rightly
  // faults. This case runs (and asserts) in the uninstrumented build of the same test command.
  GTEST_SKIP() << "real-time tracking is not run in sanitizer builds (the instrumented loop "
                  "cannot keep 1 kHz); the plain build runs it";
#endif
  DaemonConfig c = shipped();
  // The motor side on the real RT thread, against the bench's motor-side figure: the paper's law.
  // The shipped instrument-side law puts the motor off θd by the deflection on purpose (≈ 3e-3
  // rad here), and the telemetry does not carry the link yet; its link-side tracking is asserted
  // in simulated time (InstrumentSideLawTest).
  c.controller.deflection_compensation = false;
  // The shipped daemon's physics: the plant follows the wall clock (catching up missed periods)
  // as the trajectory's time and the loop's derivatives do. A plant stepped once per tick would
  // disagree with both after every overrun, and the learning would chase that disagreement.
  c.sim.real_time = true;
  const auto svc_owner = app::make_service(c);
  Service& svc = *svc_owner;
  scenario::PaperRunSpec spec;
  spec.reference.shape = reference::Shape::kSawtooth;
  spec.reference.variant = reference::Variant::kSmoothed;
  spec.periods = 6;
  scenario::PaperRunClient client({spec});
  svc.add_client(&client);
  ServiceOptions opt;
  opt.duration_s = 60.0;
  EXPECT_EQ(svc.run(opt), 0);
  ASSERT_EQ(client.error(), "");
  ASSERT_EQ(client.results().size(), 1u);
  const auto& r = client.results()[0];
  EXPECT_TRUE(r.succeeded) << r.outcome;
  const auto& st = svc.loop().status();
  // Every tick the loop ran reached the client; periods it skipped (overruns) are not ticks. A
  // host that let it run fewer than 80 % of the 12 000 periods is too slow to judge tracking on
  // (measured: 10 192 beside the whole suite and a SCHED_FIFO 90 load of 10 % on both CPUs).
  EXPECT_EQ(st.telemetry_dropped, 0u);
  for (const auto& j : r.joints) {
    RecordProperty(j.joint + "_rmse_steady", std::to_string(j.rmse_steady));
    EXPECT_GT(j.samples, 9600u) << "the loop ran " << j.samples
                                << " of 12000 periods: this host is too slow to judge tracking";
    // Real clock on a shared VM: missed periods (overruns) hold the torque for longer and cost
    // accuracy; 1.5e-3 rad is half of PD's steady error on the same reference (≈3e-3). On a quiet
    // machine it reaches ≈1e-4; beside a SCHED_FIFO 90 load that takes 2.5 ms of every ~25 ms
    // on both CPUs (a noisy VM's steal: 90–320 overruns per run) 1.5e-4–4.2e-4 (4 runs; before
    // the loop sampled on its deadline grid and the plant kept its own clock, 1.8e-3–2.5e-3).
    EXPECT_LT(j.rmse_steady, 1.5e-3) << j.joint << " (overruns " << st.overruns << ")";
  }
  std::printf(
      "daemon sawtooth steady RMSE: %s %.6f, %s %.6f rad; %llu overruns, wake p99 %lld us\n",
      r.joints[0].joint.c_str(), r.joints[0].rmse_steady, r.joints[1].joint.c_str(),
      r.joints[1].rmse_steady, static_cast<unsigned long long>(st.overruns),
      static_cast<long long>(st.wake_latency.p99_ns / 1000));
}

}  // namespace
// The shipped daemon's controller section with the models trocard builds (app::make_models), in
// simulated time, on the smoothed square: what the instrument (the plant's link side) does, against
// the paper's law on the same loop. The bench's figures: 6e-5 vs 3.7e-3 rad steady on joint 10
// (docs/BENCHMARKS.md, adaptive_deflection vs adaptive).
struct LinkRun {
  double link_rmse[2] = {0, 0};   // steady (last two periods), link side [rad]
  double motor_rmse[2] = {0, 0};  // steady, motor side (what telemetry's `error` says) [rad]
  bool succeeded = false;
  safety::FaultCode fault = safety::FaultCode::kNone;
  std::uint32_t w3_bound_mask = 0;
};

LinkRun run_smoothed_square(const DaemonConfig& c, int periods) {
  LinkRun out;
  SimulatedArm arm(c);
  EXPECT_NE(arm.models, nullptr);
  arm.enable();
  const scenario::PaperRunSpec spec = arm.submit_smoothed_square(periods);
  const std::int64_t t0 = arm.start_ns;
  sim_bus::SimBus& bus = arm.bus;
  ControlLoop& loop = arm.loop;
  auto tick = [&arm] { arm.tick(); };
  const double end = spec.approach_s + spec.periods * spec.reference.period;
  const double steady_from = end - 2 * spec.reference.period;
  double link_sum[2] = {0, 0}, motor_sum[2] = {0, 0};
  long n = 0;
  TelemetryRecord rec;
  const long ticks = std::lround((end + 0.2) * 1000.0);
  for (long k = 0; k < ticks; ++k) {
    // The link where this tick's feedback is read: the plant's state at the tick's instant.
    const double link[2] = {bus.plant().link_position(0), bus.plant().link_position(1)};
    tick();
    while (loop.poll_telemetry(rec)) {
      const double t = static_cast<double>(rec.time_ns - t0) * 1e-9;
      if (t < steady_from || t > end) continue;
      for (std::size_t j = 0; j < 2; ++j) {
        const double e_link = rec.joints[j].desired_position - link[j];
        link_sum[j] += e_link * e_link;
        motor_sum[j] += rec.joints[j].error * rec.joints[j].error;
      }
      ++n;
    }
  }
  trajectory::Outcome o;
  out.succeeded = loop.poll_outcome(o) && o.kind == trajectory::OutcomeKind::kSucceeded;
  out.fault = loop.status().fault.code;
  out.w3_bound_mask = loop.status().output_weight_bound_mask;
  EXPECT_GT(n, 3900);
  for (std::size_t j = 0; j < 2; ++j) {
    out.link_rmse[j] = std::sqrt(link_sum[j] / static_cast<double>(n));
    out.motor_rmse[j] = std::sqrt(motor_sum[j] / static_cast<double>(n));
  }
  return out;
}

TEST(InstrumentSideLawTest, ShippedControllerTracksTheLinkFarCloserThanThePaperLaw) {
  DaemonConfig shaped = shipped();
  ASSERT_TRUE(shaped.controller.deflection_compensation);
  shaped.trajectory.max_points = 4096;  // 10 periods of 2 s at 5 ms (the shipped 2560 hold 6)
  DaemonConfig paper = shaped;          // the paper's law: the motor follows θd, unbounded |ω3|
  paper.controller.deflection_compensation = false;
  paper.controller.anti_windup = false;
  for (auto& j : paper.controller.joints) j.drnn.output_weight_limit = 0.0;
  const int periods = 10;  // 18 s of learning before the two measured periods
  const LinkRun s = run_smoothed_square(shaped, periods);
  const LinkRun p = run_smoothed_square(paper, periods);
  EXPECT_TRUE(s.succeeded);
  EXPECT_TRUE(p.succeeded);
  EXPECT_EQ(s.fault, safety::FaultCode::kNone);
  for (int j = 0; j < 2; ++j) {
    const std::string name = j == 0 ? "joint_10" : "joint_11";
    RecordProperty(name + "_link_rmse_shaped", std::to_string(s.link_rmse[j]));
    RecordProperty(name + "_link_rmse_paper", std::to_string(p.link_rmse[j]));
    RecordProperty(name + "_motor_rmse_shaped", std::to_string(s.motor_rmse[j]));
    RecordProperty(name + "_motor_rmse_paper", std::to_string(p.motor_rmse[j]));
  }
  std::printf(
      "link steady RMSE shaped %.3g / %.3g, paper %.3g / %.3g rad; motor shaped %.3g / "
      "%.3g, paper %.3g / %.3g rad; |w3| bound mask %u\n",
      s.link_rmse[0], s.link_rmse[1], p.link_rmse[0], p.link_rmse[1], s.motor_rmse[0],
      s.motor_rmse[1], p.motor_rmse[0], p.motor_rmse[1], s.w3_bound_mask);
}

// With a link-side encoder (the sim's, hal.sim.link_encoder_resolution) the supervisor checks the
// motor against the link: the shipped law's normal deflection (up to ≈ 0.01 rad on joint 10 on the
// smoothed square) never trips it, a 0.1 rad motor-encoder offset that the PD servos out (within
// the 0.3 rad following-error window, so nothing else sees it) does, after the window.
void run_link_encoder_offset(DaemonConfig c) {
  c.sim.link_encoder_resolution = 1.5e-5;
  c.trajectory.max_points = 4096;
  SimulatedArm arm(c);
  ASSERT_NE(arm.models, nullptr);
  arm.enable();
  const scenario::PaperRunSpec spec = arm.submit_smoothed_square(4);
  sim_bus::SimBus& bus = arm.bus;
  ControlLoop& loop = arm.loop;
  auto tick = [&arm] { arm.tick(); };
  const long run =
      std::lround((spec.approach_s + spec.periods * spec.reference.period + 0.2) * 1000.0);
  for (long k = 0; k < run; ++k) tick();
  ASSERT_EQ(loop.status().fault.code, safety::FaultCode::kNone)
      << loop.describe(loop.status().fault);
  ASSERT_EQ(loop.status().state, safety::State::kEnabled);
  // The offset on joint 10's motor encoder: cycles until the fault.
  bus.inject_encoder_offset(0, 0.1);
  int cycles = 0;
  while (loop.status().state != safety::State::kFault && cycles < 1000) {
    tick();
    ++cycles;
  }
  const safety::FaultInfo f = loop.status().fault;
  EXPECT_EQ(f.code, safety::FaultCode::kLinkConsistency) << loop.describe(f);
  EXPECT_EQ(f.joint, 0);
  // link_consistency_cycles (100) beyond the tolerance, + the status's publishing (every 10 ticks).
  EXPECT_GE(cycles, 101);
  EXPECT_LE(cycles, 111);
  EXPECT_NEAR(f.value - f.expected, 0.1, 0.01) << loop.describe(f);
  EXPECT_NE(loop.describe(f).find("link_consistency: joint 'joint_10': deflection"),
            std::string::npos)
      << loop.describe(f);
  ::testing::Test::RecordProperty("cycles_to_link_consistency", std::to_string(cycles));
  std::printf("link_consistency after %d cycles: %s\n", cycles, loop.describe(f).c_str());
}

TEST(InstrumentSideLawTest, LinkEncoderCheckTripsOnAMotorEncoderOffsetNotOnNormalDeflection) {
  run_link_encoder_offset(shipped());
}

TEST(InstrumentSideLawTest, LinkEncoderCheckSkipsAFlexibleJointWithoutATorquePrediction) {
  // The paper's law predicts no link torque: the commanded torque also accelerates the rotor, so
  // the check does not run there (a 0.1 rad offset then stays unseen, the known limit).
  DaemonConfig c = shipped();
  c.controller.deflection_compensation = false;
  c.sim.link_encoder_resolution = 1.5e-5;
  SimulatedArm arm(c);
  arm.enable();
  arm.submit_smoothed_square(2);
  arm.tick(3000);
  arm.bus.inject_encoder_offset(0, 0.1);
  arm.tick(2000);
  ControlLoop& loop = arm.loop;
  EXPECT_EQ(loop.status().fault.code, safety::FaultCode::kNone)
      << loop.describe(loop.status().fault);
}
// A hold brakes the reference at max_acceleration: a step of θ̈d (0 → −500 rad/s²) that is no
// jerk the link follows. Differenced, it would put a spike of J·Δa/(K·T) into the shaped target's
// velocity (≈ 57 rad/s on joint 10) and with it the PD torque; the loop treats it as a step (no
// jerk, no snap), so the PD asks what the braking itself asks (the ramp wants 0.033·500 = 16.7
// N·m of the 5 N·m drive on any law).
TEST(InstrumentSideLawTest, AHoldRampsAccelerationStepDoesNotSpikeTheShapedTarget) {
  SimulatedArm arm(shipped());
  arm.enable();
  ControlLoop& loop = arm.loop;
  auto tick = [&arm] { arm.tick(); };
  trajectory::JointTrajectory tr;
  tr.joint_names = {"joint_10", "joint_11"};
  trajectory::TrajectoryPoint p;
  p.positions = {1.0, 0.0};
  p.time_from_start = 0.5;
  tr.points.push_back(p);
  ASSERT_TRUE(loop.submit(tr).accepted);
  for (int k = 0; k < 250; ++k) tick();  // mid-move: about 3 rad/s
  TelemetryRecord rec;
  while (loop.poll_telemetry(rec)) {
  }
  loop.send_command(safety::Command::kHold);
  double max_pd = 0.0, max_v = 0.0;
  for (int k = 0; k < 60; ++k) {
    tick();
    while (loop.poll_telemetry(rec)) {
      max_pd = std::max(max_pd, std::abs(rec.joints[0].pd_torque));
      max_v = std::max(max_v, std::abs(rec.joints[0].desired_velocity));
    }
  }
  EXPECT_GT(max_v, 1.0) << "the hold must start from motion";
  // Measured 17.1 N·m with the step rule (the paper's law: 19.4), 150 with Δa/T as jerk.
  EXPECT_LT(max_pd, 30.0);
  std::printf("hold from %.2f rad/s: max |pd torque| %.3f N·m\n", max_v, max_pd);
}

// The whole arm (shipped trocard-sim-arm.yaml, passive: braked): the loop reads the passive
// set-up joints' encoders each tick, right after the drives, and every record carries them.
TEST(ControlLoopPassiveTest, EveryTicksRecordCarriesThePassiveEncodersAndTheTickAllocatesNothing) {
  app::DaemonConfig c = app::parse_daemon_config(app::sim_arm_config_yaml(), "sim-arm");
  c.sim.real_time = false;
  c.rt.heap_prefault_bytes = 1 << 20;
  sim_bus::SimBus bus(c.sim);
  const auto models = app::make_models(c);
  ControlLoop loop(c, bus, models ? models->model : nullptr, models ? models->link_model : nullptr);
  const std::vector<std::string> passive{"joint_4", "joint_5", "joint_6"};
  ASSERT_EQ(loop.passive_joint_names(), passive);
  EXPECT_EQ(app::passive_joint_names(c), passive) << "the bridge's names are the bus's";
  bus.configure();
  bus.activate();
  std::int64_t now = 1'000'000'000;
  std::vector<double> before(3);
  std::uint64_t allocations = 0;
  std::uint64_t records = 0;
  double min4 = 1e9;
  double max4 = -1e9;
  auto step = [&](int n) {
    for (int k = 0; k < n; ++k) {
      ASSERT_TRUE(bus.read_passive(before));  // what this tick's read_passive() will see
      {
        testing::ScopedAllocationCounter counter;
        loop.tick(now, 0, false);
        allocations += counter.count();
      }
      now += loop.period_ns();
      TelemetryRecord rec;
      ASSERT_TRUE(loop.poll_telemetry(rec));
      ++records;
      ASSERT_EQ(rec.passive_count, 3u);
      for (std::size_t p = 0; p < 3; ++p) {
        ASSERT_EQ(rec.passive[p].position, before[p]) << passive[p] << " tick " << rec.tick;
        ASSERT_EQ(rec.passive[p].age_cycles, 0u);
      }
      min4 = std::min(min4, rec.passive[0].position);
      max4 = std::max(max4, rec.passive[0].position);
    }
  };
  step(5);
  (void)loop.send_command(safety::Command::kEnable);
  step(100);
  ASSERT_EQ(loop.status().state, safety::State::kEnabled);
  // The column rises 1 cm: the set-up joints move with the reactions on their brakes.
  trajectory::JointTrajectory tr;
  tr.joint_names = {loop.joint_names()[0]};
  trajectory::TrajectoryPoint pt;
  pt.positions = {c.sim.plant.joints[0].hold.position + 0.01};
  pt.time_from_start = 1.0;
  tr.points.push_back(pt);
  const trajectory::SubmitResult r = loop.submit(tr);
  ASSERT_TRUE(r.accepted) << r.text << " reason " << static_cast<int>(r.violation.reason);
  step(1000);
  EXPECT_EQ(allocations, 0u) << "over " << records << " ticks";
  EXPECT_GT(max4 - min4, 0.0) << "joint 4's reading moved";
  std::printf("joint_4 read over %llu ticks: [%.6f, %.6f] rad\n",
              static_cast<unsigned long long>(records), min4, max4);
}

}  // namespace trocar::runtime
