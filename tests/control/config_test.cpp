#include "trocar/control/config.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

namespace trocar::control {
namespace {

std::string error_of(const ControllerConfig& c) {
  try {
    validate(c);
  } catch (const base::ConfigError& e) {
    return e.what();
  }
  return "";
}

ControllerConfig valid() {
  ControllerConfig c;
  JointControllerConfig j;
  j.name = "joint_10";
  c.joints.push_back(j);
  j.name = "joint_11";
  c.joints.push_back(j);
  return c;
}

TEST(ConfigTest, DefaultTwoJointConfigIsValid) { EXPECT_EQ(error_of(valid()), ""); }

TEST(ConfigTest, RejectsEmptyJointList) {
  ControllerConfig c;
  EXPECT_NE(error_of(c).find("controller.joints"), std::string::npos);
}

TEST(ConfigTest, RejectsDuplicateJointNameWithPathAndValue) {
  auto c = valid();
  c.joints[1].name = "joint_10";
  EXPECT_EQ(error_of(c), "controller.joints[1].name: \"joint_10\" is a duplicate");
}

TEST(ConfigTest, RejectsNonPositiveGainWithPathAndValue) {
  auto c = valid();
  c.joints[0].kd = -8.0;
  EXPECT_EQ(error_of(c), "controller.joints[0].kd: -8 must be a finite number > 0");
  c = valid();
  c.joints[1].kp = std::nan("");
  EXPECT_NE(error_of(c).find("controller.joints[1].kp"), std::string::npos);
}

TEST(ConfigTest, RejectsNonPositiveOrNonFiniteStiffnessWithPathAndValue) {
  auto c = valid();
  c.joints[1].transmission = {true, 2.0, 6.4e-4};
  EXPECT_EQ(error_of(c), "");
  c.joints[1].transmission.stiffness = 0.0;
  EXPECT_EQ(error_of(c),
            "controller.joints[1].transmission.stiffness: 0 must be a finite number > 0");
  c.joints[1].transmission.stiffness = -30.0;
  EXPECT_EQ(error_of(c),
            "controller.joints[1].transmission.stiffness: -30 must be a finite number > 0");
  c.joints[1].transmission.stiffness = std::numeric_limits<double>::infinity();
  EXPECT_EQ(error_of(c),
            "controller.joints[1].transmission.stiffness: inf must be a finite number > 0");
  c.joints[1].transmission.stiffness = std::nan("");
  EXPECT_NE(error_of(c).find("controller.joints[1].transmission.stiffness: nan"),
            std::string::npos);
  c.joints[1].transmission = {true, 2.0, -1.0};
  EXPECT_EQ(error_of(c),
            "controller.joints[1].transmission.damping: -1 must be a finite number >= 0");
  c.joints[1].transmission = {true, 2.0, 0.0, 1.0};
  EXPECT_EQ(error_of(c), "controller.joints[1].transmission.compliance_rate: 1 must be in [0, 1)");
  // A rigid joint's unused stiffness is not checked.
  c.joints[1].transmission = {false, 0.0, 0.0};
  EXPECT_EQ(error_of(c), "");
}

TEST(ConfigTest, RejectsDelta3AboveTheoremBoundNamingDeltaHAndBound) {
  auto c = valid();
  c.joints[1].drnn.hidden = 8;
  c.joints[1].drnn.delta3 = 0.3;
  EXPECT_EQ(error_of(c),
            "controller.joints[1].drnn.delta3: 0.3 must be < 2/h = 0.25 (h = 8, Theorem 1 eq 38)");
}

TEST(ConfigTest, RejectsRateSafetyOutsideOpenUnitInterval) {
  auto c = valid();
  c.joints[0].drnn.rate_safety = 1.0;
  EXPECT_NE(error_of(c).find("rate_safety: 1 must be in (0, 1)"), std::string::npos);
}

TEST(ConfigTest, RejectsInitialOutputWeightOfOneOrMore) {
  auto c = valid();
  c.joints[0].drnn.init_output_weight = 1.0;
  EXPECT_NE(error_of(c).find("init_output_weight"), std::string::npos);
}

TEST(ConfigTest, ParsesModesAndInputsAndRejectsUnknown) {
  ControlMode m{};
  EXPECT_TRUE(parse("computed_torque", m));
  EXPECT_EQ(m, ControlMode::kComputedTorque);
  EXPECT_FALSE(parse("pid", m));
  NetworkInputs in{};
  EXPECT_TRUE(parse("measured", in));
  EXPECT_EQ(in, NetworkInputs::kMeasured);
  EXPECT_FALSE(parse("Desired", in));
  EXPECT_STREQ(to_string(ControlMode::kAdaptive), "adaptive");
}

}  // namespace
}  // namespace trocar::control
