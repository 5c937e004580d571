#include "trocar/plant/tool_tip.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "trocar/plant/plant.hpp"

namespace trocar::plant {
namespace {

// The tip of the tracked joints' link angles is where the simulated arm's end frame is, with the
// other joints locked (the default scenario) or held by their PD loops at the hold pose.
TEST(ToolTipTest, IsThePlantsEndFrameAtItsLinkAnglesInBothHoldModes) {
  for (const HoldMode mode : {HoldMode::kLocked, HoldMode::kPd}) {
    PlantConfig c = laparoscopic_arm_defaults();
    c.scenario.hold_mode = mode;
    Plant plant(c);
    ToolTip tip(c);
    ASSERT_EQ(tip.tracked_joints(), (std::vector<int>{10, 11}));
    EXPECT_DOUBLE_EQ(tip.instrument_length(), 0.27);
    const std::vector<double> start{0.3, -0.2};
    plant.reset(start);
    const std::vector<double> q{plant.link_position(0), plant.link_position(1)};
    const Eigen::Vector3d expected = plant.end_effector_pose().translation();
    EXPECT_LT((tip.position(q) - expected).norm(), 1e-12) << "hold mode " << static_cast<int>(mode);
    EXPECT_EQ(tip.distance_mm(q, q), 0.0);
  }
}

// Joint 10's lever to the tip is 0.15-0.27 m (about 0.5 mm at the tip for 3.7 mrad), so a
// milliradian there moves the tip by a fraction of a millimetre; joint 11 turns the instrument
// about its own shaft, on which the tip lies: its angle does not move the tip's position.
TEST(ToolTipTest, AMilliradianOnJoint10MovesTheTipByItsLeverAndJoint11RollsItInPlace) {
  ToolTip tip(laparoscopic_arm_defaults());
  const std::vector<double> q{0.2, 0.1};
  const double lever_mm = tip.distance_mm(std::vector<double>{0.2 + 1e-3, 0.1}, q);
  EXPECT_GT(lever_mm, 0.15);
  EXPECT_LT(lever_mm, 0.3);
  EXPECT_LT(tip.distance_mm(std::vector<double>{0.2, 0.1 + 1e-3}, q), 1e-9);
  EXPECT_TRUE(std::isnan(tip.position(std::vector<double>{0.1}).x()));
}

TEST(ToolTipTest, RefusesAnInvalidConfigNamingTheKey) {
  PlantConfig c = laparoscopic_arm_defaults();
  c.lengths.b3 = -0.1;
  try {
    ToolTip tip(c);
    FAIL() << "a negative instrument length was accepted";
  } catch (const PlantConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("lengths.B3: -0.1"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace trocar::plant
