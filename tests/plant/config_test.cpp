// The plant configuration: the shipped YAML is the documented default, and the strict loader
// refuses bad files naming the key path and the value.

#include "trocar/plant/config.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include "trocar/plant/plant.hpp"

namespace trocar::plant {
namespace {

const std::string kShipped = std::string(TROCAR_PLANT_CONFIG_DIR) + "/laparoscopic_arm.yaml";

std::string shipped_text() {
  std::ifstream in(kShipped);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

/// The shipped file with `from` replaced by `to` (which must occur).
std::string edited(const std::string& from, const std::string& to) {
  std::string t = shipped_text();
  const auto pos = t.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  if (pos != std::string::npos) t.replace(pos, from.size(), to);
  return t;
}

/// Expects parse_plant_config(text) to throw with every fragment in the message.
void expect_refused(const std::string& text, std::initializer_list<const char*> fragments) {
  try {
    (void)parse_plant_config(text, "test.yaml");
    ADD_FAILURE() << "accepted; expected an error containing " << *fragments.begin();
  } catch (const PlantConfigError& e) {
    const std::string what = e.what();
    for (const char* f : fragments)
      EXPECT_NE(what.find(f), std::string::npos) << "'" << f << "' not in: " << what;
  }
}

void expect_same_friction(const FrictionConfig& a, const FrictionConfig& b, const std::string& w) {
  EXPECT_EQ(a.viscous, b.viscous) << w;
  EXPECT_EQ(a.coulomb, b.coulomb) << w;
  EXPECT_EQ(a.coulomb_velocity, b.coulomb_velocity) << w;
  EXPECT_EQ(a.stribeck, b.stribeck) << w;
  EXPECT_EQ(a.stribeck_velocity, b.stribeck_velocity) << w;
}

TEST(PlantConfigTest, ShippedYamlIsTheDocumentedDefault) {
  const PlantConfig f = load_plant_config(kShipped);
  const PlantConfig d;
  EXPECT_EQ(f.lengths.a1, d.lengths.a1);
  EXPECT_EQ(f.lengths.a2, d.lengths.a2);
  EXPECT_EQ(f.lengths.b1, d.lengths.b1);
  EXPECT_EQ(f.lengths.b2, d.lengths.b2);
  EXPECT_EQ(f.lengths.b3, d.lengths.b3);
  for (std::size_t k = 0; k < d.joints.size(); ++k) {
    const std::string w = "joint " + std::to_string(k + 1);
    const JointConfig& a = f.joints[k];
    const JointConfig& b = d.joints[k];
    EXPECT_EQ(a.body.mass, b.body.mass) << w;
    EXPECT_EQ(a.body.com, b.body.com) << w;
    EXPECT_EQ(a.body.inertia, b.body.inertia) << w;
    expect_same_friction(a.friction, b.friction, w);
    if (kTable1[k].active) {
      EXPECT_EQ(a.motor.inertia, b.motor.inertia) << w;
      expect_same_friction(a.motor.friction, b.motor.friction, w + " motor");
      EXPECT_EQ(a.motor.torque_limit, b.motor.torque_limit) << w;
      EXPECT_EQ(a.motor.gear_ratio, b.motor.gear_ratio) << w;
      EXPECT_EQ(a.motor.counts_per_rev, b.motor.counts_per_rev) << w;
      if (kTable1[k].prismatic) {
        EXPECT_EQ(a.motor.screw_lead, b.motor.screw_lead) << w;
      }
      EXPECT_EQ(a.hold.kp, b.hold.kp) << w;
      EXPECT_EQ(a.hold.kd, b.hold.kd) << w;
    }
    EXPECT_EQ(a.transmission.flexible, b.transmission.flexible) << w;
    EXPECT_EQ(a.transmission.stiffness, b.transmission.stiffness) << w;
    EXPECT_EQ(a.transmission.damping, b.transmission.damping) << w;
    EXPECT_EQ(a.hold.position, b.hold.position) << w;
    EXPECT_EQ(a.brake.stiffness, b.brake.stiffness) << w;
    EXPECT_EQ(a.brake.damping, b.brake.damping) << w;
  }
  EXPECT_EQ(f.scenario.gravity, d.scenario.gravity);
  EXPECT_EQ(f.scenario.hold_mode, d.scenario.hold_mode);
  EXPECT_EQ(f.scenario.passive, d.scenario.passive);
  EXPECT_EQ(f.sensors.passive_counts_per_rev, d.sensors.passive_counts_per_rev);
  EXPECT_EQ(f.scenario.tracked, d.scenario.tracked);
  EXPECT_EQ(f.sensors.noise_counts, d.sensors.noise_counts);
  EXPECT_EQ(f.sensors.seed, d.sensors.seed);
  EXPECT_EQ(f.integration.control_period, d.integration.control_period);
  EXPECT_EQ(f.integration.substeps, d.integration.substeps);
  EXPECT_TRUE(f.disturbances.empty());
}

TEST(PlantConfigTest, DefaultsArePhysicallyPlausible) {
  const PlantConfig d;
  EXPECT_NO_THROW(validate(d));
  // Section 4: the instrument inside the abdomen reaches 0.24–0.30 m from the incision.
  EXPECT_GE(d.lengths.b3, 0.24);
  EXPECT_LE(d.lengths.b3, 0.30);
  // The sampled velocity loop of the paper's PD gains (kd ≤ 12) stays stable at 1 kHz.
  for (int j : d.scenario.tracked) {
    EXPECT_LT(12.0 * d.integration.control_period /
                  d.joints[static_cast<std::size_t>(j - 1)].motor.inertia,
              0.5);
  }
  Plant p(d);
  // The instrument points into the abdomen (downwards) at the hold pose.
  EXPECT_LT(p.end_effector_pose().linear().col(2).z(), -0.8);
}

TEST(PlantConfigTest, RefusesNegativeMassNamingKeyAndValue) {
  expect_refused(edited("j3:\n    body: {mass: 2.2", "j3:\n    body: {mass: -2.2"),
                 {"test.yaml", "joints.j3.body.mass", "-2.2"});
}

TEST(PlantConfigTest, RefusesNonPositiveDefiniteInertiaNamingKeyAndValue) {
  expect_refused(edited("inertia: [0.0013475, 0.017174, 0.017174, 0, 0, 0]",
                        "inertia: [0.0013475, -0.017174, 0.017174, 0, 0, 0]"),
                 {"joints.j3.body.inertia", "-0.017174", "positive definite"});
  // Positive eigenvalues but not a mass distribution (I1 + I2 < I3).
  expect_refused(edited("inertia: [0.0013475, 0.017174, 0.017174, 0, 0, 0]",
                        "inertia: [0.001, 0.001, 0.017174, 0, 0, 0]"),
                 {"joints.j3.body.inertia", "triangle inequality"});
}

TEST(PlantConfigTest, RefusesUnknownKeyNamingPathAndValue) {
  expect_refused(
      edited("friction: {viscous: 50.0, coulomb: 5.0", "friction: {viscous: 50.0, colomb: 5.0"),
      {"joints.j1.friction.colomb", "unknown key", "'5.0'"});
  expect_refused(shipped_text() + "\nextra_section: 3\n", {"extra_section", "unknown key", "'3'"});
}

TEST(PlantConfigTest, RefusesMissingJoint) {
  const std::string t = shipped_text();
  const auto a = t.find("  j9:\n");
  const auto b = t.find("  # End effector");
  ASSERT_NE(a, std::string::npos);
  ASSERT_NE(b, std::string::npos);
  std::string cut = t;
  cut.erase(a, b - a);
  expect_refused(cut, {"joints.j9", "missing"});
}

TEST(PlantConfigTest, RefusesJointsOutsideTable1) {
  expect_refused(
      edited("joints:\n",
             "joints:\n  j12:\n    body: {mass: 1, com: [0, 0, 0], inertia: [1, 1, 1, 0, 0, 0]}\n"),
      {"joints.j12", "unknown joint"});
}

TEST(PlantConfigTest, RefusesAMotorOnAPassiveJoint) {
  expect_refused(edited("    hold: {position: 0.3}\n    brake:",
                        "    motor: {inertia: 0.1}\n    hold: {position: 0.3}\n    brake:"),
                 {"joints.j4.motor", "passive"});
}

TEST(PlantConfigTest, RefusesABrakeOnAnActiveJoint) {
  expect_refused(edited("    hold: {position: 0.5, kp: 3000.0, kd: 80.0}",
                        "    hold: {position: 0.5, kp: 3000.0, kd: 80.0}\n"
                        "    brake: {stiffness: 100.0}"),
                 {"joints.j2.brake", "active"});
}

TEST(PlantConfigTest, RefusesABrakeWithoutStiffnessWhenPassiveJointsAreBraked) {
  std::string t = edited("passive: locked     ", "passive: braked     ");
  const std::string from = "brake: {stiffness: 2.0e4, damping: 20.0}";
  t.replace(t.find(from), from.size(), "brake: {stiffness: 0.0, damping: 20.0}");
  expect_refused(t, {"joints.j4.brake.stiffness", "0", "braked"});
  // Locked passive joints never use their brake model: the same file is accepted.
  std::string locked = shipped_text();
  locked.replace(locked.find(from), from.size(), "brake: {stiffness: 0.0, damping: 20.0}");
  EXPECT_NO_THROW((void)parse_plant_config(locked, "test.yaml"));
}

TEST(PlantConfigTest, RefusesAnUnknownPassiveModeAndBadEncoderCounts) {
  expect_refused(edited("passive: locked     ", "passive: free     "),
                 {"scenario.passive", "free", "locked | braked"});
  expect_refused(edited("passive_counts_per_rev: 1048576", "passive_counts_per_rev: 0"),
                 {"sensors.passive_counts_per_rev", "0"});
}

TEST(PlantConfigTest, ReadsPassiveModeBrakesAndThePassiveEncoder) {
  std::string t = edited("passive: locked     ", "passive: braked     ");
  const std::string from = "hold: {position: -0.3}\n    brake: {stiffness: 2.0e4, damping: 20.0}";
  t.replace(t.find(from), from.size(),
            "hold: {position: -0.3}\n    brake: {stiffness: 1.5e4, damping: 7.0}");
  const PlantConfig c = parse_plant_config(t, "test.yaml");
  EXPECT_EQ(c.scenario.passive, PassiveMode::kBraked);
  EXPECT_EQ(c.joints[5].brake.stiffness, 1.5e4);
  EXPECT_EQ(c.joints[5].brake.damping, 7.0);
  EXPECT_EQ(c.joints[3].brake.stiffness, 2.0e4);
  // A passive joint's encoder is its own (joint side, 2^20 counts per turn), not a motor's.
  EXPECT_DOUBLE_EQ(encoder_resolution(c, 4), 2.0 * 3.141592653589793 / 1048576.0);
  EXPECT_DOUBLE_EQ(encoder_resolution(c, 10), 2.0 * 3.141592653589793 / (4096.0 * 100.0));
}

TEST(PlantConfigTest, RefusesBadScalarsWithTheirValue) {
  expect_refused(edited("B3: 0.27", "B3: long"), {"lengths.B3", "'long'", "not a number"});
  expect_refused(edited("substeps: 10", "substeps: 0"), {"integration.substeps", "0"});
  expect_refused(edited("tracked: [10, 11]", "tracked: [10, 5]"),
                 {"scenario.tracked[1]", "5", "passive"});
  expect_refused(edited("hold_mode: locked", "hold_mode: loose"),
                 {"scenario.hold_mode", "'loose'"});
  expect_refused(edited("transmission: {stiffness: 30.0", "transmission: {stiffness: -30.0"),
                 {"joints.j10.transmission.stiffness", "-30"});
  expect_refused(
      edited("disturbances: []", "disturbances:\n  - {type: sinusoid, joint: 2, amplitude: 1}"),
      {"disturbances[0].joint", "2", "locked"});
  expect_refused(edited("disturbances: []", "disturbances:\n  - {type: gust}"),
                 {"disturbances[0].type", "'gust'"});
}

TEST(PlantConfigTest, ReportsYamlSyntaxErrorsWithTheirPosition) {
  expect_refused("lengths: {A1: [\n", {"test.yaml", "line"});
}

TEST(PlantConfigTest, ReportsAnUnreadableFile) {
  try {
    (void)load_plant_config("/nonexistent/plant.yaml");
    FAIL();
  } catch (const PlantConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/plant.yaml"), std::string::npos);
  }
}

TEST(PlantConfigTest, AcceptsDisturbancesFromYaml) {
  const PlantConfig c = parse_plant_config(edited(
      "disturbances: []",
      "disturbances:\n  - {type: sinusoid, joint: 10, amplitude: 0.05, frequency: 0.7}\n"
      "  - {type: payload, mass: 0.02, start: 6.0}\n"
      "  - {type: contact, anchor: [0.7, -0.16, -0.63], normal: [0, 0, 1], stiffness: 300}\n"));
  ASSERT_EQ(c.disturbances.size(), 3u);
  EXPECT_EQ(c.disturbances[1].type, DisturbanceConfig::Type::kPayload);
  EXPECT_EQ(c.disturbances[2].stiffness, 300.0);
}

}  // namespace
}  // namespace trocar::plant
