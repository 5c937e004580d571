#include "trocar/sim_bus/sim_bus.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include "trocar/plant/plant.hpp"

namespace trocar::sim_bus {
namespace {

std::vector<hal::JointFeedback> read_once(SimBus& bus) {
  std::vector<hal::JointFeedback> fb(bus.joint_names().size());
  EXPECT_EQ(bus.read(fb), hal::HalStatus::kOk);
  return fb;
}

TEST(SimBusTest, LinkEncoderReadsTheQuantisedLinkAngleOfFlexibleJoints) {
  SimBusConfig c;
  c.link_encoder_resolution = 1e-5;
  c.initial_positions = {0.3, -0.2};
  SimBus bus(c);
  bus.configure();
  bus.activate();
  const auto fb = read_once(bus);
  ASSERT_EQ(fb.size(), 2u);
  for (int i = 0; i < 2; ++i) {
    const auto& f = fb[static_cast<std::size_t>(i)];
    ASSERT_TRUE(f.has_link_position) << "joint " << i;
    // Its own quantisation, the link angle itself (not the motor's).
    EXPECT_NEAR(f.link_position, bus.plant().link_position(i), 0.5e-5 + 1e-15);
    EXPECT_NEAR(std::remainder(f.link_position, 1e-5), 0.0, 1e-12);
  }
  // At rest the spring of joint 10 carries its link's gravity torque: motor and link differ by
  // the static deflection, many counts of either encoder.
  EXPECT_GT(std::abs(fb[0].position - fb[0].link_position), 1e-4);
  EXPECT_NEAR(fb[0].link_position, 0.3, 0.5e-5 + 1e-15);
}

TEST(SimBusTest, MotorEncoderOffsetDoesNotMoveTheLinkEncoder) {
  SimBusConfig c;
  c.link_encoder_resolution = 1e-5;
  SimBus bus(c);
  bus.configure();
  bus.activate();
  const auto before = read_once(bus);
  bus.inject_encoder_offset(0, 0.05);
  const auto after = read_once(bus);
  EXPECT_NEAR(after[0].position - before[0].position, 0.05, 1e-12);
  EXPECT_EQ(after[0].link_position, before[0].link_position);
}

TEST(SimBusTest, WithoutLinkEncoderTheFeedbackSaysSo) {
  SimBus bus(SimBusConfig{});
  bus.configure();
  bus.activate();
  for (const auto& f : read_once(bus)) EXPECT_FALSE(f.has_link_position);
}

TEST(SimBusTest, RefusesNegativeOrNonFiniteLinkEncoderResolutionNamingKeyAndValue) {
  for (double bad : {-1e-5, std::nan("")}) {
    SimBusConfig c;
    c.link_encoder_resolution = bad;
    try {
      SimBus bus(c);
      ADD_FAILURE() << "accepted " << bad;
    } catch (const std::runtime_error& e) {
      EXPECT_EQ(std::string(e.what()), "hal.sim.link_encoder_resolution: " +
                                           std::string(std::isnan(bad) ? "nan" : "-1e-05") +
                                           " must be a finite number >= 0 (0: no link encoder)");
    }
  }
}

// real_time: the periods between two cycles that the loop missed are stepped before the later
// cycle reads the plant, under the torque the drives held: exactly the physics of a loop that
// had written that torque again every missed period. No wall clock: the cycles' grid times
// alone decide, so however late a write comes, the plant stays on the loop's grid.
TEST(SimBusTest, RealTimePlantStepsTheMissedPeriodsUnderTheHeldTorqueBeforeTheNextRead) {
  SimBusConfig c;
  c.real_time = true;
  SimBus bus(c);
  SimBusConfig every_period = c;
  every_period.real_time = false;
  SimBus reference(every_period);  // written every period, missed ones included
  for (SimBus* b : {&bus, &reference}) {
    b->configure();
    b->activate();
  }
  const auto period_ns = static_cast<std::int64_t>(bus.period() * 1e9);
  const std::size_t n = bus.joint_names().size();
  std::vector<hal::JointCommand> cmd(n, {0.0, hal::DriveRequest::kEnable});
  // Cycles on the grid with 0, 1, 2, 0, 5 and 3 periods missed before them (none before the
  // first: there is nothing to catch up before a bus's first cycle).
  const std::vector<std::int64_t> missed = {0, 0, 1, 2, 0, 5, 3, 0};
  std::int64_t cycle = 1'000'000'000;
  std::uint64_t expected_catch_up = 0;
  for (std::size_t k = 0; k < missed.size(); ++k) {
    cycle += (missed[k] + 1) * period_ns;
    for (std::int64_t m = 0; m < missed[k]; ++m) {
      ASSERT_EQ(reference.write(cmd), hal::HalStatus::kOk);  // the torque held over it
    }
    expected_catch_up += static_cast<std::uint64_t>(missed[k]);
    bus.begin_cycle(cycle);
    const std::vector<hal::JointFeedback> got = read_once(bus);
    const std::vector<hal::JointFeedback> want = read_once(reference);
    for (std::size_t j = 0; j < n; ++j) {
      EXPECT_EQ(got[j].position, want[j].position) << "cycle " << k << ", joint " << j;
      EXPECT_EQ(got[j].velocity, want[j].velocity) << "cycle " << k << ", joint " << j;
    }
    EXPECT_EQ(bus.plant().time(), reference.plant().time()) << "cycle " << k;
    // A different torque every cycle: the held one is the last written, not a later one.
    for (std::size_t j = 0; j < n; ++j) cmd[j].torque = 0.01 * static_cast<double>(k + j);
    ASSERT_EQ(bus.write(cmd), hal::HalStatus::kOk);
    ASSERT_EQ(reference.write(cmd), hal::HalStatus::kOk);
  }
  EXPECT_EQ(bus.catch_up_steps(), expected_catch_up);
  EXPECT_EQ(bus.dropped_periods(), 0u);
}

TEST(SimBusTest, RealTimeStepsAtMostTheCapPerCycleAndCountsTheMissedPeriodsBeyond) {
  SimBusConfig c;
  c.real_time = true;
  SimBus bus(c);
  bus.configure();
  bus.activate();
  const auto period_ns = static_cast<std::int64_t>(bus.period() * 1e9);
  std::vector<hal::JointCommand> cmd(bus.joint_names().size(), {0.0, hal::DriveRequest::kEnable});
  bus.begin_cycle(period_ns);
  ASSERT_EQ(bus.write(cmd), hal::HalStatus::kOk);
  const double t0 = bus.plant().time();
  // A 100-period stall: 99 missed, 19 stepped (20 with the write), 80 dropped.
  bus.begin_cycle(101 * period_ns);
  EXPECT_EQ(bus.catch_up_steps(), static_cast<std::uint64_t>(SimBus::kMaxCatchUpPeriods - 1));
  EXPECT_EQ(bus.dropped_periods(), 99u - (SimBus::kMaxCatchUpPeriods - 1));
  EXPECT_NEAR((bus.plant().time() - t0) / bus.period(), 19.0, 1e-9);
  // A cycle given twice, or out of order, steps nothing.
  bus.begin_cycle(101 * period_ns);
  bus.begin_cycle(50 * period_ns);
  EXPECT_NEAR((bus.plant().time() - t0) / bus.period(), 19.0, 1e-9);
}

TEST(SimBusTest, SimulatedTimeStepsOnePeriodPerWriteWhateverTheCycles) {
  SimBus bus(SimBusConfig{});  // real_time off
  bus.configure();
  bus.activate();
  const auto period_ns = static_cast<std::int64_t>(bus.period() * 1e9);
  std::vector<hal::JointCommand> cmd(bus.joint_names().size(), {0.0, hal::DriveRequest::kEnable});
  const double t0 = bus.plant().time();
  for (std::int64_t k = 1; k <= 4; ++k) {
    bus.begin_cycle(k * 10 * period_ns);  // nine periods missed before each
    ASSERT_EQ(bus.write(cmd), hal::HalStatus::kOk);
  }
  EXPECT_NEAR((bus.plant().time() - t0) / bus.period(), 4.0, 1e-9);
  EXPECT_EQ(bus.catch_up_steps(), 0u);
}

/// The whole arm's plant: every active joint tracked, the passive joints 4–6 on their brakes.
SimBusConfig whole_arm() {
  SimBusConfig c;
  c.plant.scenario.tracked = {1, 2, 3, 7, 8, 9, 10, 11};
  c.plant.scenario.passive = plant::PassiveMode::kBraked;
  return c;
}

TEST(SimBusTest, ReadsThePassiveJointsEncodersWhenThePlantSimulatesThem) {
  SimBus locked{SimBusConfig{}};
  EXPECT_TRUE(locked.passive_joint_names().empty());
  SimBusConfig c = whole_arm();
  c.brakes.assign(8, BrakeModel{2.0e5, 4.0e3, 1000.0});
  SimBus bus(c);
  bus.configure();
  bus.activate();
  ASSERT_EQ(bus.passive_joint_names(), (std::vector<std::string>{"joint_4", "joint_5", "joint_6"}));
  std::vector<double> q(3);
  std::vector<double> wrong(2);
  EXPECT_FALSE(bus.read_passive(wrong));
  ASSERT_TRUE(bus.read_passive(q));
  const double count = plant::encoder_resolution(c.plant, 4);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(q[static_cast<std::size_t>(k)], bus.plant().passive_position(k),
                0.5 * count + 1e-15);
  }
  // Joint 4 sits below its hold (0.3 rad) by the deflection of its brake under the arm's weight.
  EXPECT_NEAR(q[0], 0.3 - 1.98e-4, 2 * count);
}

TEST(SimBusTest, ThePassiveChannelOfTheHalGivesTheBrakedPlantsEncodersFreshAndALockedPlantNone) {
  SimBus locked_bus{SimBusConfig{}};
  hal::JointBus& locked = locked_bus;
  locked.configure();
  locked.activate();
  EXPECT_EQ(locked.passive_joint_count(), 0);
  EXPECT_EQ(locked.read_passive({}), hal::HalStatus::kOk);

  SimBusConfig c = whole_arm();
  c.brakes.assign(8, BrakeModel{2.0e5, 4.0e3, 1000.0});
  SimBus sim(c);
  hal::JointBus& bus = sim;  // only through the HAL, as the loop sees it
  std::vector<hal::PassiveFeedback> p(3);
  EXPECT_EQ(bus.read_passive(p), hal::HalStatus::kNotActive);
  bus.configure();
  bus.activate();
  ASSERT_EQ(bus.passive_joint_names(), (std::vector<std::string>{"joint_4", "joint_5", "joint_6"}));
  std::vector<hal::PassiveFeedback> wrong(2);
  EXPECT_EQ(bus.read_passive(wrong), hal::HalStatus::kSizeMismatch);
  std::vector<hal::JointFeedback> fb(8);
  std::vector<hal::JointCommand> cmd(8);
  std::vector<double> q(3);
  for (int tick = 0; tick < 50; ++tick) {
    ASSERT_EQ(bus.read(fb), hal::HalStatus::kOk);
    ASSERT_EQ(bus.read_passive(p), hal::HalStatus::kOk);
    ASSERT_TRUE(sim.read_passive(q));
    for (std::size_t k = 0; k < 3; ++k) {
      // Exactly the plant's encoder reading, fresh every cycle.
      EXPECT_EQ(p[k].position, q[k]) << "joint_" << k + 4 << " tick " << tick;
      EXPECT_EQ(p[k].position, sim.plant().passive_measured_position(static_cast<int>(k)));
      EXPECT_EQ(p[k].age_cycles, 0u);
    }
    ASSERT_EQ(bus.write(cmd), hal::HalStatus::kOk);
  }
  // Joint 4 sits below its hold (0.3 rad) by the deflection of its brake under the arm's weight.
  EXPECT_NEAR(p[0].position, 0.3 - 1.98e-4, 2 * plant::encoder_resolution(c.plant, 4));
}

TEST(SimBusTest, PerJointBrakesHoldTheColumnWhileTheDrivesAreDisabled) {
  // The column carries the arm's 139 N: one brake model for all joints (5 N·m) lets it drop,
  // one per joint (hal.sim.brakes) holds it within the brake's sag.
  auto drop_after_one_second = [](const SimBusConfig& c) {
    SimBus bus(c);
    bus.configure();
    bus.activate();
    const double start = bus.plant().link_position(0);
    std::vector<hal::JointCommand> cmd(8);  // every drive disabled: the brakes hold
    for (auto& k : cmd) k.request = hal::DriveRequest::kDisable;
    for (int k = 0; k < 1000; ++k) EXPECT_EQ(bus.write(cmd), hal::HalStatus::kOk);
    return start - bus.plant().link_position(0);
  };
  SimBusConfig one = whole_arm();
  EXPECT_GT(drop_after_one_second(one), 0.05) << "a 5 N brake held a 139 N column";
  SimBusConfig per_joint = whole_arm();
  per_joint.brakes.assign(8, BrakeModel{200.0, 5.0, 5.0});
  per_joint.brakes[0] = {2.0e5, 4.0e3, 1000.0};
  for (std::size_t j = 1; j < 6; ++j) per_joint.brakes[j] = {3000.0, 80.0, 60.0};
  const double sag = drop_after_one_second(per_joint);
  EXPECT_GT(sag, 0.0);
  EXPECT_LT(sag, 139.0 / 2.0e5 + 1e-4);
  per_joint.brakes.pop_back();
  EXPECT_THROW(SimBus{per_joint}, std::runtime_error);
}

}  // namespace
}  // namespace trocar::sim_bus
