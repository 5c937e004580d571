#include "trocar/sim_bus/sim_bus.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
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

}  // namespace
}  // namespace trocar::sim_bus
