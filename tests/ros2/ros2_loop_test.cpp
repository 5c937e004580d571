// The ROS 2 profile adds no work to the control thread: the real loop (shipped config and models,
// sim backend, simulated time) beside the real DDS bridge with the profile off and on, a ROS 2
// subscriber reading measured_js in the second run. The RT tick allocates nothing in either, and
// its records — every value it computed, its compute-time field included — are the same tick for
// tick: the profile lives entirely in the bridge on the service thread.

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "trocar/app/daemon_config.hpp"
#include "trocar/bridge/dds_bridge.hpp"
#include "trocar/dds/loopback_config.hpp"
#include "trocar/plant/tool_tip.hpp"
#include "trocar/ros2/ros2_config.hpp"
#include "trocar/ros2/ros2_profile.hpp"
#include "trocar/ros2/ros2_topics.hpp"
#include "trocar/runtime/control_loop.hpp"
#include "trocar/sim_bus/sim_bus.hpp"
#include "trocar/testing/allocation_counter.hpp"

namespace trocar::ros2 {
namespace {

// Per test process, within the DDS tests' range (idl/README.md, Network scope).
int test_domain() { return 10 + static_cast<int>(getpid() % 80); }

struct LoopRun {
  std::uint64_t tick_allocations = 0;
  std::vector<tick::TickRecord> records;
  std::uint64_t ros_samples = 0;  // measured_js samples the ROS subscriber took
};

LoopRun run(bool profile) {
  app::DaemonConfig c = app::parse_daemon_config(app::default_config_yaml(), "shipped");
  c.sim.real_time = false;
  c.ros2.enabled = profile;
  c.arm_id = "ros2loop" + std::to_string(getpid());
  c.dds.domain_id = test_domain();
  sim_bus::SimBus bus(c.sim);
  const auto models = app::make_models(c);
  runtime::ControlLoop loop(c, bus, models->model, models->link_model);
  bus.configure();
  bus.activate();
  bridge::BridgeOptions options;
  if (profile) options.tool_pose = app::make_tool_pose(c);
  bridge::DdsBridge bridge(app::bridge_config(c), options);

  dds::Participant ros(dds::ParticipantOptions{static_cast<dds_domainid_t>(c.dds.domain_id),
                                               dds::loopback_config_xml()});
  dds::Topic<JointStateSample> topic(ros, dds_topic_name(default_namespace(c.arm_id), kMeasuredJs));
  dds::Reader<JointStateSample> reader(
      ros, topic, std::move(default_qos(std::chrono::milliseconds(100)).keep_last(100000)));

  LoopRun out;
  bridge.on_start(loop);
  std::int64_t now = 1'000'000'000;
  // Each tick as the service runs them: the RT tick (counted), then the service's work.
  auto step = [&](int n) {
    for (int k = 0; k < n; ++k) {
      {
        testing::ScopedAllocationCounter counter;
        loop.tick(now, 0, false);
        out.tick_allocations += counter.count();
      }
      now += loop.period_ns();
      runtime::TelemetryRecord rec;
      while (loop.poll_telemetry(rec)) {
        bridge.on_telemetry(rec);
        out.records.push_back(rec);
      }
      if (k % 5 == 0) (void)bridge.poll(loop);
    }
  };
  step(5);
  (void)loop.send_command(safety::Command::kEnable);
  step(50);
  EXPECT_EQ(loop.status().state, safety::State::kEnabled);
  trajectory::JointTrajectory tr;
  tr.joint_names = {"joint_10", "joint_11"};
  for (int k = 1; k <= 10; ++k) {
    trajectory::TrajectoryPoint p;
    p.positions = {0.3 * std::sin(0.3 * k), 0.2 * std::sin(0.2 * k)};
    p.time_from_start = 0.1 * k;
    tr.points.push_back(p);
  }
  EXPECT_TRUE(loop.submit(tr).accepted);
  step(1500);
  if (profile) {
    // Discovery and delivery take real time; the loop is not waiting for them.
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (out.ros_samples < 100 && std::chrono::steady_clock::now() < end) {
      step(5);
      out.ros_samples += static_cast<std::uint64_t>(std::max<dds_return_t>(
          0, reader.take([](const JointStateSample&, const dds_sample_info_t&) {}, 100000)));
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  }
  return out;
}

TEST(Ros2LoopTest, TheRtTickAllocatesNothingAndComputesTheSameWithTheProfileOn) {
  const LoopRun off = run(false);
  const LoopRun on = run(true);
  EXPECT_EQ(off.tick_allocations, 0u);
  EXPECT_EQ(on.tick_allocations, 0u);
  EXPECT_GE(on.ros_samples, 100u) << "the profile published while the loop ran";
  const std::size_t n = std::min(off.records.size(), on.records.size());
  ASSERT_GE(n, 1500u);
  for (std::size_t i = 0; i < n; ++i) {
    const tick::TickRecord& a = off.records[i];
    const tick::TickRecord& b = on.records[i];
    ASSERT_EQ(a.tick, b.tick);
    EXPECT_EQ(a.compute_ns, b.compute_ns) << "tick " << a.tick;
    EXPECT_EQ(a.state, b.state) << "tick " << a.tick;
    for (std::uint32_t j = 0; j < a.joint_count; ++j) {
      ASSERT_EQ(a.joints[j].desired_position, b.joints[j].desired_position) << "tick " << a.tick;
      ASSERT_EQ(a.joints[j].position, b.joints[j].position) << "tick " << a.tick;
      ASSERT_EQ(a.joints[j].torque, b.joints[j].torque) << "tick " << a.tick;
      ASSERT_EQ(a.joints[j].nn_torque, b.joints[j].nn_torque) << "tick " << a.tick;
    }
  }
}

// The whole arm's chain: the loop's joints (tracked order), then the passive joints 4-6.
struct ArmChain {
  app::DaemonConfig config = app::parse_daemon_config(app::sim_arm_config_yaml(), "sim-arm");
  std::vector<int> driven = config.sim.plant.scenario.tracked;
  std::vector<int> passive{4, 5, 6};
  /// Every joint at its hold position, loop order then passive.
  [[nodiscard]] std::vector<double> hold() const {
    std::vector<double> q;
    for (int n : driven)
      q.push_back(config.sim.plant.joints[static_cast<std::size_t>(n - 1)].hold.position);
    for (int n : passive)
      q.push_back(config.sim.plant.joints[static_cast<std::size_t>(n - 1)].hold.position);
    return q;
  }
};

TEST(Ros2ToolPoseTest, MeasuredCpPutsThePassiveJointsAtTheirMeasuredAnglesAsTheFullChainsFkSays) {
  const ArmChain arm;
  const ToolPoseFn tool = app::make_tool_pose(arm.config);
  ASSERT_TRUE(tool);
  std::vector<double> q = arm.hold();
  ASSERT_EQ(q.size(), 11u);
  Pose p;
  EXPECT_FALSE(tool(std::span<const double>(q).first(8), p)) << "the passive angles are needed";
  // At their hold positions: exactly the pose of the chain that holds them (the former pose).
  plant::ToolTip held(arm.config.sim.plant);
  const Eigen::Vector3d at_hold = held.position(std::span<const double>(q).first(8));
  ASSERT_TRUE(tool(q, p));
  EXPECT_NEAR(p.x, at_hold.x(), 1e-12);
  EXPECT_NEAR(p.y, at_hold.y(), 1e-12);
  EXPECT_NEAR(p.z, at_hold.z(), 1e-12);
  // The set-up joints moved: the pose of the whole chain's FK at those angles.
  q[8] += 0.05;
  q[9] -= 0.03;
  q[10] += 0.02;
  std::vector<int> all = arm.driven;
  all.insert(all.end(), arm.passive.begin(), arm.passive.end());
  plant::ToolTip full(arm.config.sim.plant, all);
  const Eigen::Isometry3d want = full.pose(q);
  ASSERT_TRUE(tool(q, p));
  EXPECT_NEAR(p.x, want.translation().x(), 1e-12);
  EXPECT_NEAR(p.y, want.translation().y(), 1e-12);
  EXPECT_NEAR(p.z, want.translation().z(), 1e-12);
  const Eigen::Quaterniond r(want.rotation());
  EXPECT_NEAR(std::abs(p.qx * r.x() + p.qy * r.y() + p.qz * r.z() + p.qw * r.w()), 1.0, 1e-12);
  const double moved_mm = 1e3 * (want.translation() - at_hold).norm();
  EXPECT_GT(moved_mm, 10.0) << "tens of mrad on the set-up wrist move the tip by centimetres";
  std::printf("set-up joints +0.05/-0.03/+0.02 rad: tip moved %.1f mm\n", moved_mm);
}

TEST(Ros2ToolPoseTest, AStalePassiveReadingSuppressesMeasuredCpAndIsCounted) {
  const ArmChain arm;
  ASSERT_EQ(app::bridge_config(arm.config).passive_joint_names,
            (std::vector<std::string>{"joint_4", "joint_5", "joint_6"}));
  ASSERT_EQ(app::bridge_config(arm.config).max_passive_age_cycles, 3u);
  dds::Participant participant(dds::ParticipantOptions{static_cast<dds_domainid_t>(test_domain()),
                                                       dds::loopback_config_xml()});
  const std::string arm_id = "passive" + std::to_string(getpid());
  const bridge::BridgeConfig bc = app::bridge_config(arm.config);
  Ros2Profile profile(participant, arm.config.ros2, arm_id, bc.joint_names,
                      app::make_tool_pose(arm.config),
                      PassiveJoints{bc.passive_joint_names, bc.max_passive_age_cycles});
  dds::Topic<JointStateSample> topic(participant,
                                     dds_topic_name(default_namespace(arm_id), kMeasuredJs));
  dds::Reader<JointStateSample> reader(participant, topic,
                                       default_qos(std::chrono::milliseconds(100)));
  tick::TickRecord rec;
  rec.time_ns = 1'000'000'000;
  rec.joint_count = 8;
  rec.passive_count = 3;
  const std::vector<double> q = arm.hold();
  for (std::size_t j = 0; j < 8; ++j) rec.joints[j].position = q[j];
  for (std::size_t k = 0; k < 3; ++k) rec.passive[k] = {q[8 + k], 0};

  profile.publish_tick(rec, 0);  // measured_js, setpoint_js, measured_cp
  EXPECT_EQ(profile.published(), 3u);
  rec.passive[1].age_cycles = 3;  // at the bound: still used
  profile.publish_tick(rec, 0);
  EXPECT_EQ(profile.published(), 6u);
  EXPECT_EQ(profile.measured_cp_stale(), 0u);
  rec.passive[1].age_cycles = 4;  // beyond it: no pose from an old set-up angle
  profile.publish_tick(rec, 0);
  EXPECT_EQ(profile.published(), 8u) << "measured_js and setpoint_js only";
  EXPECT_EQ(profile.measured_cp_stale(), 1u);
  tick::TickRecord other = rec;
  other.passive_count = 0;  // another loop's record: nothing
  profile.publish_tick(other, 0);
  EXPECT_EQ(profile.published(), 8u);

  // measured_js: 8 + 3 names, passive last, the stale reading's position NaN, velocity and effort
  // NaN on every passive joint (same length as name, as sensor_msgs/JointState asks).
  // The reader may have matched in time for the fresh ones: judge the last sample taken.
  bool seen = false;
  std::vector<std::string> names;
  std::vector<double> pos, vel, eff;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (!seen && std::chrono::steady_clock::now() < end) {
    profile.publish_tick(rec, 0);
    (void)reader.take(
        [&](const JointStateSample& s, const dds_sample_info_t&) {
          seen = true;
          names.assign(s.name._buffer, s.name._buffer + s.name._length);
          pos.assign(s.position._buffer, s.position._buffer + s.position._length);
          vel.assign(s.velocity._buffer, s.velocity._buffer + s.velocity._length);
          eff.assign(s.effort._buffer, s.effort._buffer + s.effort._length);
        },
        100);
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_TRUE(seen) << "no measured_js delivered";
  ASSERT_EQ(names.size(), 11u);
  ASSERT_EQ(pos.size(), 11u);
  ASSERT_EQ(vel.size(), 11u);
  ASSERT_EQ(eff.size(), 11u);
  EXPECT_EQ(names[7], "joint_11");
  EXPECT_EQ(names[8], "joint_4");
  EXPECT_EQ(names[9], "joint_5");
  EXPECT_EQ(names[10], "joint_6");
  EXPECT_EQ(pos[8], q[8]);
  EXPECT_TRUE(std::isnan(pos[9])) << "joint_5's reading is 4 cycles old";
  EXPECT_EQ(pos[10], q[10]);
  for (std::size_t i = 8; i < 11; ++i) {
    EXPECT_TRUE(std::isnan(vel[i])) << names[i];
    EXPECT_TRUE(std::isnan(eff[i])) << names[i];
  }
  EXPECT_FALSE(std::isnan(vel[0]));
  EXPECT_GT(profile.measured_cp_stale(), 1u);
}

}  // namespace
}  // namespace trocar::ros2
