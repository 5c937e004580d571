// The ROS 2 profile adds no work to the control thread: the real loop (shipped config and models,
// sim backend, simulated time) beside the real DDS bridge with the profile off and on, a ROS 2
// subscriber reading measured_js in the second run. The RT tick allocates nothing in either, and
// its records — every value it computed, its compute-time field included — are the same tick for
// tick: the profile lives entirely in the bridge on the service thread.

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <string>
#include <vector>

#include "trocar/app/daemon_config.hpp"
#include "trocar/bridge/dds_bridge.hpp"
#include "trocar/dds/loopback_config.hpp"
#include "trocar/ros2/ros2_config.hpp"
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

}  // namespace
}  // namespace trocar::ros2
