#include "trocar/app/daemon_config.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <initializer_list>
#include <sstream>
#include <string>

namespace trocar::app {
namespace {

std::string shipped() { return default_config_yaml(); }

// Replaces the first occurrence of `from` in the shipped config.
std::string edit(const std::string& from, const std::string& to) {
  std::string s = shipped();
  const auto pos = s.find(from);
  EXPECT_NE(pos, std::string::npos) << "fixture text not found: " << from;
  if (pos != std::string::npos) s.replace(pos, from.size(), to);
  return s;
}

std::string error_of(const std::string& yaml) {
  try {
    parse_daemon_config(yaml, "test.yaml");
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

TEST(DaemonConfigTest, ShippedConfigIsValidAndDescribesJointsTenAndEleven) {
  const DaemonConfig c = parse_daemon_config(shipped(), "shipped");
  ASSERT_EQ(c.joint_names(), (std::vector<std::string>{"joint_10", "joint_11"}));
  EXPECT_EQ(c.backend, "sim");
  EXPECT_DOUBLE_EQ(c.period_s, 0.001);
  // The paper's adaptive gains (section 4.2): Kd = diag(8, 7), Kp = diag(120, 179).
  EXPECT_DOUBLE_EQ(c.controller.joints[0].kp, 120);
  EXPECT_DOUBLE_EQ(c.controller.joints[1].kp, 179);
  EXPECT_DOUBLE_EQ(c.controller.joints[0].kd, 8);
  EXPECT_DOUBLE_EQ(c.controller.joints[1].kd, 7);
  EXPECT_EQ(c.controller.mode, control::ControlMode::kAdaptive);
  EXPECT_EQ(c.safety.initial_mode, control::ControlMode::kAdaptive);
  // One joint block feeds all three sections.
  EXPECT_EQ(c.trajectory.joints[1].name, "joint_11");
  EXPECT_EQ(c.safety.joints[1].name, "joint_11");
  EXPECT_DOUBLE_EQ(c.safety.joints[0].max_torque, 5.0);
}

// Issue 9: the preallocations are sized to what can use them (the RSS under mlockall). The
// longest trajectory of the shipped config is the in-process paper run (6 periods of 2 s at 5 ms:
// 2400 points after the approach point); the telemetry ring rides out 1 s of service stall.
TEST(DaemonConfigTest, ShippedConfigSizesPreallocationsToTheirUse) {
  const DaemonConfig c = parse_daemon_config(shipped(), "shipped");
  EXPECT_GE(c.trajectory.max_points, 2401u);
  EXPECT_EQ(c.trajectory.max_points, 2560u);
  EXPECT_EQ(c.trajectory.submission_slots, 4u);
  EXPECT_EQ(c.telemetry_ring, 1024u);
  EXPECT_GE(static_cast<double>(c.telemetry_ring) * c.period_s, 1.0);
  EXPECT_EQ(c.rt.heap_prefault_bytes, 1024u * 1024u);
  EXPECT_TRUE(c.rt.lock_memory);
  EXPECT_EQ(DaemonConfig{}.telemetry_ring, 1024u);
  EXPECT_EQ(rt::RtThreadConfig{}.heap_prefault_bytes, 1024u * 1024u);
  // Thread stacks: 1 MiB, or twice a larger stack prefault (prefault_stack needs half a stack);
  // sanitizer builds keep glibc's 8 MiB (instrumented frames overflowed 1 MiB under TSan).
#if defined(TROCAR_SANITIZED)
  EXPECT_EQ(rt::thread_stack_bytes(c.rt), 8u * 1024u * 1024u);
#else
  EXPECT_EQ(rt::thread_stack_bytes(c.rt), 1024u * 1024u);
#endif
  rt::RtThreadConfig big;
  big.stack_prefault_bytes = 2 * 1024 * 1024;
  EXPECT_GE(rt::thread_stack_bytes(big), 2 * big.stack_prefault_bytes);
}

TEST(DaemonConfigTest, RejectsUnknownTopLevelKey) {
  EXPECT_EQ(error_of(shipped() + "colour: blue\n"), "test.yaml: colour: unknown key");
}

TEST(DaemonConfigTest, RejectsUnknownNestedKeyWithItsPath) {
  const auto e = error_of(edit("      hidden: 10\n", "      hidden: 10\n      hiden: 12\n"));
  EXPECT_EQ(e, "test.yaml: joints[0].drnn.hiden: unknown key");
}

TEST(DaemonConfigTest, RejectsWrongTypeWithValue) {
  EXPECT_EQ(error_of(edit("period_s: 0.001", "period_s: fast")),
            "test.yaml: period_s: 'fast' is not a number");
  EXPECT_EQ(error_of(edit("learning: true", "learning: 1")),
            "test.yaml: learning: '1' is not true or false");
}

TEST(DaemonConfigTest, ReadsTrajectoryMaxDurationAndRejectsNonPositiveOrHuge) {
  EXPECT_EQ(parse_daemon_config(shipped(), "shipped").trajectory.max_duration_s, 3600.0);
  EXPECT_EQ(DaemonConfig{}.trajectory.max_duration_s, 3600.0);
  EXPECT_EQ(parse_daemon_config(edit("max_duration_s: 3600", "max_duration_s: 90"), "t.yaml")
                .trajectory.max_duration_s,
            90.0);
  EXPECT_EQ(error_of(edit("max_duration_s: 3600", "max_duration_s: 0")),
            "test.yaml: trajectory.max_duration_s: 0 must be in (0, 86400] s");
  EXPECT_EQ(error_of(edit("max_duration_s: 3600", "max_duration_s: -1")),
            "test.yaml: trajectory.max_duration_s: -1 must be in (0, 86400] s");
  EXPECT_EQ(error_of(edit("max_duration_s: 3600", "max_duration_s: 2147483648")),
            "test.yaml: trajectory.max_duration_s: 2147483648 must be in (0, 86400] s");
  EXPECT_EQ(error_of(edit("max_duration_s: 3600", "max_duration_s: .nan")),
            "test.yaml: trajectory.max_duration_s: '.nan' is not a number");
}

// Every domain id the loader accepts is one Cyclone can join (trocar::dds::kMaxDomainId; the
// process test starts trocard on them).
TEST(DaemonConfigTest, AcceptsDomainIdsUpTo232AndRejectsOthersNamingKeyAndRange) {
  for (const int d : {0, 230, 231, 232}) {
    const std::string yaml = edit("  domain_id: 0\n", "  domain_id: " + std::to_string(d) + "\n");
    EXPECT_EQ(parse_daemon_config(yaml, "t.yaml").dds.domain_id, d);
  }
  EXPECT_EQ(error_of(edit("  domain_id: 0\n", "  domain_id: 233\n")),
            "test.yaml: dds.domain_id: 233 must be in [0, 232]");
  EXPECT_EQ(error_of(edit("  domain_id: 0\n", "  domain_id: -1\n")),
            "test.yaml: dds.domain_id: -1 must be in [0, 232]");
}

TEST(DaemonConfigTest, RejectsOutOfRangePeriod) {
  EXPECT_EQ(error_of(edit("period_s: 0.001", "period_s: 0.05")),
            "test.yaml: period_s: 0.05 must be in [0.00025, 0.01] s");
}

TEST(DaemonConfigTest, RejectsUnknownModeListingChoices) {
  EXPECT_EQ(error_of(edit("mode: adaptive", "mode: pid")),
            "test.yaml: mode: 'pid' is not one of pd, adaptive, computed_torque");
}

TEST(DaemonConfigTest, RejectsDelta3AtTheoremBound) {
  const auto e = error_of(edit("      delta3: 0.19", "      delta3: 0.2"));
  EXPECT_EQ(e,
            "test.yaml: joints[0].drnn.delta3: 0.2 must be < 2/h = 0.2 (h = 10, Theorem 1 eq 38)");
}

TEST(DaemonConfigTest, ReadsTransmissionStiffnessAndRejectsNonPositiveOrNonFinite) {
  const std::string k10 = "    transmission: {stiffness: 30.0, damping: 0.03}\n";
  const DaemonConfig c = parse_daemon_config(shipped(), "test.yaml");
  ASSERT_EQ(c.controller.joints.size(), 2u);
  EXPECT_TRUE(c.controller.joints[0].transmission.flexible);
  EXPECT_EQ(c.controller.joints[0].transmission.stiffness, 30.0);
  EXPECT_EQ(c.controller.joints[0].transmission.damping, 0.03);
  EXPECT_EQ(c.controller.joints[1].transmission.stiffness, 2.0);
  EXPECT_EQ(c.controller.joints[0].torque_limit, 5.0);  // limits.max_torque
  const DaemonConfig rigid = parse_daemon_config(edit(k10, ""), "test.yaml");
  EXPECT_FALSE(rigid.controller.joints[0].transmission.flexible);
  EXPECT_EQ(error_of(edit(k10, "    transmission: {stiffness: 0}\n")),
            "test.yaml: joints[0].transmission.stiffness: 0 must be a finite number > 0");
  EXPECT_EQ(error_of(edit(k10, "    transmission: {stiffness: -2}\n")),
            "test.yaml: joints[0].transmission.stiffness: -2 must be a finite number > 0");
  // The YAML reader refuses non-finite numbers itself, naming the key and the text.
  EXPECT_EQ(error_of(edit(k10, "    transmission: {stiffness: .inf}\n")),
            "test.yaml: joints[0].transmission.stiffness: '.inf' is not a number");
  EXPECT_EQ(error_of(edit(k10, "    transmission: {stiffness: .nan}\n")),
            "test.yaml: joints[0].transmission.stiffness: '.nan' is not a number");
  EXPECT_NE(
      error_of(edit(k10, "    transmission: {damping: 0.03}\n")).find("joints[0].transmission"),
      std::string::npos);
}

// The shipped sim config runs the instrument-side law of the bench (adaptive_deflection): shaping,
// anti-windup, |ω3| ≤ 0.99, and the plant's own stiffness on both flexible joints.
TEST(DaemonConfigTest, ShippedConfigRunsTheInstrumentSideLawWithThePlantsStiffness) {
  const DaemonConfig c = parse_daemon_config(shipped(), "shipped");
  EXPECT_TRUE(c.controller.deflection_compensation);
  EXPECT_TRUE(c.controller.anti_windup);
  EXPECT_EQ(c.model.file, "");
  const plant::PlantConfig plant = plant::laparoscopic_arm_defaults();
  for (std::size_t i = 0; i < 2; ++i) {
    const control::JointControllerConfig& j = c.controller.joints[i];
    EXPECT_EQ(j.drnn.output_weight_limit, 0.99) << j.name;
    const plant::TransmissionConfig& t = plant.joints[9 + i].transmission;
    ASSERT_TRUE(t.flexible);
    EXPECT_EQ(j.transmission.stiffness, t.stiffness) << j.name;
    EXPECT_EQ(j.transmission.damping, t.damping) << j.name;
  }
  EXPECT_EQ(c.controller.joints[0].transmission.stiffness, 30.0);
  EXPECT_EQ(c.controller.joints[1].transmission.stiffness, 2.0);
  EXPECT_EQ(describe_models(c),
            "rigid + link-side model of joint_10, joint_11 from the sim plant (built-in default "
            "arm)");
  const auto models = make_models(c);
  ASSERT_NE(models, nullptr);
  ASSERT_NE(models->model, nullptr);
  ASSERT_NE(models->link_model, nullptr);
  EXPECT_EQ(models->model->dof(), 2);
  EXPECT_EQ(models->link_model->dof(), 2);
}

// The link-side model is the plant's minus the rotor: at rest its inverse dynamics is gravity
// alone, the rigid model adds the rotor's inertia (0.03 kg·m² reflected) under acceleration.
TEST(DaemonConfigTest, ModelsAreTheRigidAndLinkSideModelsOfThePlant) {
  const auto models = make_models(parse_daemon_config(shipped(), "shipped"));
  ASSERT_NE(models, nullptr);
  const std::vector<double> q{0.0, 0.0}, qd{0.0, 0.0}, qdd{1.0, 0.0};
  std::vector<double> rigid(2), link(2);
  models->model->inverse_dynamics(q, qd, qdd, rigid);
  models->link_model->inverse_dynamics(q, qd, qdd, link);
  EXPECT_NEAR(rigid[0] - link[0], 0.03, 1e-9);
}

TEST(DaemonConfigTest, ModelJointsFollowTheLoopsNamesAndRefuseAJointTheModelLacks) {
  // An explicit model file maps by name, in the loop's order.
  const std::string arm = std::string(TROCAR_PLANT_CONFIG_PATH);
  const std::string with_file = edit("  file: \"\"\n", "  file: \"" + arm + "\"\n");
  const DaemonConfig c = parse_daemon_config(with_file, "test.yaml");
  EXPECT_EQ(c.model.file, arm);
  EXPECT_EQ(describe_models(c),
            "rigid + link-side model of joint_10, joint_11 from model.file '" + arm + "'");
  // A joint the model does not have: refused, naming it and what the model has.
  std::string renamed = with_file;
  renamed.replace(renamed.find("name: joint_11"), 14, "name: wrist_roll");
  EXPECT_EQ(error_of(renamed),
            "test.yaml: joints[1].name: 'wrist_roll' is not a joint of the "
            "model (model.file '" +
                arm + "' tracks joint_10, joint_11)");
  // The sim's own plant drives its tracked joints in order: a shaping config whose names are
  // another joint there is refused; without anything that needs a model it runs without one.
  std::string swapped = shipped();
  swapped.replace(swapped.find("name: joint_10"), 14, "name: joint_xx");
  EXPECT_EQ(error_of(swapped),
            "test.yaml: deflection_compensation: true (joints[0] 'joint_xx' has a transmission) "
            "needs a dynamics model, but joints[0].name: 'joint_xx' is not a joint of the model "
            "(the sim plant (built-in default arm) tracks joint_10, joint_11)");
  std::string paper_law = swapped;
  paper_law.replace(paper_law.find("deflection_compensation: true"), 29,
                    "deflection_compensation: false");
  const DaemonConfig pc = parse_daemon_config(paper_law, "test.yaml");
  EXPECT_EQ(make_models(pc), nullptr);
  EXPECT_EQ(error_of(edit("  file: \"\"\n", "  file: /nonexistent/arm.yaml\n")).find("test.yaml: "),
            0u);
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void replace_once(std::string& s, const std::string& from, const std::string& to) {
  const auto pos = s.find(from);
  ASSERT_NE(pos, std::string::npos) << from;
  s.replace(pos, from.size(), to);
}

TEST(DaemonConfigTest, RefusesShapingOrComputedTorqueWithoutAModelNamingTheKey) {
  // The canopen backend has no default model: its example runs the paper's law without one.
  const std::string example = read_text(TROCAR_CANOPEN_EXAMPLE_PATH);
  const DaemonConfig plain = parse_daemon_config(example, "test.yaml");
  EXPECT_EQ(make_models(plain), nullptr);
  std::string shaping = example;
  replace_once(shaping, "anti_windup: true\n",
               "anti_windup: true\ndeflection_compensation: true\n");
  replace_once(shaping, "    kd: 8\n", "    kd: 8\n    transmission: {stiffness: 30.0}\n");
  EXPECT_EQ(error_of(shaping),
            "test.yaml: deflection_compensation: true (joints[0] 'joint_10' has a transmission) "
            "needs a dynamics model: set model.file (backend 'canopen' has no default model)");
  // Shaping without a flexible joint needs nothing.
  std::string no_flex = example;
  replace_once(no_flex, "anti_windup: true\n",
               "anti_windup: true\ndeflection_compensation: true\n");
  EXPECT_NO_THROW(parse_daemon_config(no_flex, "test.yaml"));
  std::string ct = example;
  replace_once(ct, "mode: adaptive\n", "mode: computed_torque\n");
  EXPECT_EQ(error_of(ct),
            "test.yaml: mode: computed_torque needs a dynamics model: set model.file "
            "(backend 'canopen' has no default model)");
  // With a model file both are accepted.
  replace_once(shaping, "dds:\n",
               "model:\n  file: " + std::string(TROCAR_PLANT_CONFIG_PATH) + "\ndds:\n");
  const DaemonConfig with_model = parse_daemon_config(shaping, "test.yaml");
  EXPECT_NE(make_models(with_model), nullptr);
}

TEST(DaemonConfigTest, RefusesATransmissionOnAJointTheModelSaysIsRigid) {
  const std::string plant = std::string(TROCAR_PLANT_CONFIG_PATH);
  // The same arm with joint 11 rigid (a stiff transmission taken out).
  std::string text;
  {
    std::ifstream in(plant);
    std::stringstream ss;
    ss << in.rdbuf();
    text = ss.str();
  }
  const std::string k11 = "    transmission: {stiffness: 2.0, damping: 6.4e-4}\n";
  const auto pos = text.find(k11);
  ASSERT_NE(pos, std::string::npos);
  text.erase(pos, k11.size());
  const std::string path = ::testing::TempDir() + "rigid_j11.yaml";
  {
    std::ofstream out(path);
    out << text;
  }
  EXPECT_EQ(error_of(edit("  file: \"\"\n", "  file: " + path + "\n")),
            "test.yaml: joints[1].transmission: stiffness 2 on 'joint_11', which model.file '" +
                path + "' says is rigid");
}

TEST(DaemonConfigTest, ReadsSimLinkEncoderResolutionAndRejectsNegative) {
  const DaemonConfig c = parse_daemon_config(
      edit("    real_time: true\n", "    real_time: true\n    link_encoder_resolution: 1.5e-5\n"),
      "test.yaml");
  EXPECT_EQ(c.sim.link_encoder_resolution, 1.5e-5);
  EXPECT_EQ(error_of(edit("    real_time: true\n",
                          "    real_time: true\n    link_encoder_resolution: -1\n")),
            "test.yaml: hal.sim.link_encoder_resolution: -1 must be a finite number >= 0 (0: no "
            "link encoder)");
}

TEST(DaemonConfigTest, RejectsDuplicateJointName) {
  const std::string s = shipped();
  std::string dup = s;
  dup.replace(dup.rfind("joint_11"), 8, "joint_10");
  EXPECT_NE(error_of(dup).find("\"joint_10\" is a duplicate"), std::string::npos) << error_of(dup);
}

TEST(DaemonConfigTest, RejectsJointCountThePlantDoesNotTrack) {
  std::string s = shipped();
  const auto pos = s.find("  - name: joint_11");
  s = s.substr(0, pos);  // only joint_10 left
  EXPECT_EQ(error_of(s), "test.yaml: joints: 1 joints configured but the plant tracks 2");
}

TEST(DaemonConfigTest, RejectsSoftLimitsOutsideHardLimits) {
  const auto e = error_of(edit("soft_max_position: 1.2", "soft_max_position: 1.6"));
  EXPECT_EQ(e,
            "test.yaml: joints[0].limits: soft limits [-1.2, 1.6] must lie inside the hard "
            "limits [-1.5, 1.5]");
}

TEST(DaemonConfigTest, RejectsMissingJoints) {
  EXPECT_EQ(error_of("arm_id: a\n"), "test.yaml: joints: is required");
}

TEST(DaemonConfigTest, RejectsNonMappingSection) {
  EXPECT_EQ(error_of(edit("rt:\n  fifo: true\n  priority: 80\n  lock_memory: true\n", "rt: 5\n")),
            "test.yaml: rt: '5' must be a mapping");
}

TEST(DaemonConfigTest, RejectsRtPriorityOutOfRange) {
  const auto e = error_of(edit("priority: 80", "priority: 120"));
  EXPECT_NE(e.find("rt.priority"), std::string::npos) << e;
  EXPECT_NE(e.find("120"), std::string::npos) << e;
}

TEST(DaemonConfigTest, ReadsReferenceTimingAndRejectsUnknown) {
  EXPECT_EQ(parse_daemon_config(shipped(), "s").reference_timing,
            runtime::ReferenceTiming::kSampled);
  const auto c =
      parse_daemon_config(edit("reference_timing: sampled", "reference_timing: instant"), "s");
  EXPECT_EQ(c.reference_timing, runtime::ReferenceTiming::kInstant);
  EXPECT_EQ(error_of(edit("reference_timing: sampled", "reference_timing: late")),
            "test.yaml: reference_timing: 'late' is not one of sampled, instant");
}

TEST(DaemonConfigTest, RejectsYamlSyntaxErrorWithLine) {
  const auto e = error_of("joints: [\n");
  EXPECT_EQ(e.rfind("test.yaml: line ", 0), 0u) << e;
}

// The config's enums print and parse from one table each: every value's name reads back as that
// value, and a name no row has is refused without touching the output.
template <class E>
void expect_round_trip(std::initializer_list<E> values, const char* unknown) {
  for (const E v : values) {
    E back = *values.begin() == v ? *(values.end() - 1) : *values.begin();
    ASSERT_TRUE(parse(to_string(v), back)) << to_string(v);
    EXPECT_EQ(back, v) << to_string(v);
  }
  E out = *values.begin();
  EXPECT_FALSE(parse(unknown, out));
  EXPECT_EQ(out, *values.begin());
}

TEST(DaemonConfigTest, EveryEnumNameParsesBackToItsValue) {
  using control::ControlMode;
  using control::NetworkInputs;
  expect_round_trip({ControlMode::kPd, ControlMode::kAdaptive, ControlMode::kComputedTorque}, "PD");
  EXPECT_STREQ(control::to_string(ControlMode::kComputedTorque), "computed_torque");
  expect_round_trip({NetworkInputs::kDesired, NetworkInputs::kMeasured}, "desire");
  expect_round_trip({runtime::ReferenceTiming::kSampled, runtime::ReferenceTiming::kInstant}, "");
  EXPECT_STREQ(runtime::to_string(runtime::ReferenceTiming::kSampled), "sampled");
  expect_round_trip({bridge::ClientLostPolicy::kHold, bridge::ClientLostPolicy::kContinue},
                    "hold ");
  EXPECT_STREQ(bridge::to_string(bridge::ClientLostPolicy::kHold), "hold");
}

}  // namespace
}  // namespace trocar::app

namespace trocar::app {
namespace {

// The second shipped config, the whole arm (daemon/app/config/trocard-sim-arm.yaml).
std::string arm_edit(const std::string& from, const std::string& to) {
  std::string s = sim_arm_config_yaml();
  const auto pos = s.find(from);
  EXPECT_NE(pos, std::string::npos) << "fixture text not found: " << from;
  if (pos != std::string::npos) s.replace(pos, from.size(), to);
  return s;
}

TEST(SimArmConfigTest, ShippedArmConfigDrivesEveryActiveJointAndBrakesThePassiveOnes) {
  const DaemonConfig c = parse_daemon_config(sim_arm_config_yaml(), "trocard-sim-arm.yaml");
  EXPECT_EQ(c.joint_names(),
            (std::vector<std::string>{"joint_1", "joint_2", "joint_3", "joint_7", "joint_8",
                                      "joint_9", "joint_10", "joint_11"}));
  EXPECT_EQ(c.sim.plant.scenario.tracked, (std::vector<int>{1, 2, 3, 7, 8, 9, 10, 11}));
  EXPECT_EQ(c.sim.plant.scenario.passive, plant::PassiveMode::kBraked);
  ASSERT_EQ(c.sim.brakes.size(), 8u);
  // The column's brake carries the arm's 139 N.
  EXPECT_GE(c.sim.brakes[0].torque_limit, 139.0);
  EXPECT_EQ(c.controller.mode, control::ControlMode::kAdaptive);
  // Joint 1 is the prismatic column: metres, newtons (600 N drive), a 10 mm following window.
  EXPECT_DOUBLE_EQ(c.safety.joints[0].max_torque, 600.0);
  EXPECT_DOUBLE_EQ(c.safety.joints[0].max_position, 0.1);
  EXPECT_DOUBLE_EQ(c.safety.joints[0].following_error_window, 0.01);
  EXPECT_DOUBLE_EQ(c.controller.joints[0].drnn.position_scale, 0.05);
  // The end effector is the shipped trocard-sim.yaml's, transmissions and gains unchanged.
  const DaemonConfig two = parse_daemon_config(default_config_yaml(), "trocard-sim.yaml");
  for (std::size_t j = 0; j < 2; ++j) {
    const auto& a = c.controller.joints[6 + j];
    const auto& b = two.controller.joints[j];
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.kp, b.kp);
    EXPECT_EQ(a.kd, b.kd);
    EXPECT_EQ(a.transmission.stiffness, b.transmission.stiffness);
    EXPECT_EQ(a.drnn.output_weight_limit, b.drnn.output_weight_limit);
  }
  // Every rigid joint: kd·T/J = 0.12 at the home pose (J from the plant: the bench's --gains),
  // i.e. kd/J = 120 s⁻¹ and kp/J = 3600 s⁻²: check the ratio kp/kd = ωn/2ζ = 30 s⁻¹ (±3 %).
  for (std::size_t j = 0; j < 6; ++j) {
    const auto& jc = c.controller.joints[j];
    EXPECT_NEAR(jc.kp / jc.kd, 30.0, 1.0) << jc.name;
    EXPECT_GT(jc.kd * jc.kd, jc.kp * (jc.kd / 120.0)) << jc.name;  // kd² > J·kp, J = kd/120
  }
  EXPECT_NE(describe_models(c).find("joint_1, joint_2, joint_3, joint_7"), std::string::npos)
      << describe_models(c);
}

TEST(SimArmConfigTest, TheShippedCanLayoutsDriveExactlyTheWholeArmConfigsJoints) {
  // One numbering (Table 1's η column) on both sides: the whole-arm config's joints on the
  // canopen backend of each shipped layout, whose drives must be exactly those joints (backends
  // checks canopen::validate_for_joints) and whose encoders are the passive 4-6. Deflection
  // shaping on 10-11 needs a model on canopen: the plant tracking the same joints.
  std::string plant = read_text(TROCAR_PLANT_CONFIG_PATH);
  replace_once(plant, "  tracked: [10, 11]\n", "  tracked: [1, 2, 3, 7, 8, 9, 10, 11]\n");
  const std::string model = ::testing::TempDir() + "whole_arm_plant.yaml";
  {
    std::ofstream out(model);
    out << plant;
  }
  for (const std::string file : {"arm-fd-2bus.layout.yaml", "arm-classic-3bus.layout.yaml"}) {
    const std::string layout = read_text(std::string(TROCAR_CANOPEN_CONFIG_DIR) + "/" + file);
    const auto period = layout.find("\nperiod_s: ");
    const auto hal = layout.find("\nhal:\n");
    ASSERT_NE(period, std::string::npos) << file;
    ASSERT_NE(hal, std::string::npos) << file;
    std::string s = sim_arm_config_yaml();
    const auto from = s.find("\nhal:\n");
    const auto to = s.find("\ntrajectory:\n");
    ASSERT_NE(from, std::string::npos);
    ASSERT_NE(to, std::string::npos);
    s.replace(from, to - from, layout.substr(hal, layout.size() - 1 - hal));
    replace_once(s, "\nperiod_s: 0.001\n", layout.substr(period, hal + 1 - period));
    replace_once(s, "model:\n  file: \"\"\n", "model:\n  file: " + model + "\n");
    const DaemonConfig c = parse_daemon_config(s, file);
    EXPECT_EQ(c.backend, "canopen") << file;
    EXPECT_EQ(c.joint_names(),
              (std::vector<std::string>{"joint_1", "joint_2", "joint_3", "joint_7", "joint_8",
                                        "joint_9", "joint_10", "joint_11"}))
        << file;
    std::vector<std::string> encoders;
    for (const canopen::CanBusConfig& b : c.canopen.buses) {
      for (const canopen::EncoderNodeConfig& e : b.encoders) encoders.push_back(e.joint);
    }
    EXPECT_EQ(encoders, (std::vector<std::string>{"joint_4", "joint_5", "joint_6"})) << file;
  }
}

TEST(SimArmConfigTest, RefusesSimTrackedJointsThatAreNotActiveTable1JointsNamingTheValue) {
  EXPECT_EQ(error_of(arm_edit("tracked: [1, 2, 3, 7,", "tracked: [1, 2, 4, 7,")),
            "test.yaml: hal.sim.tracked: 4 (element 2) is a passive joint (η = 0 in Table 1): "
            "it has no drive");
  EXPECT_EQ(error_of(arm_edit("tracked: [1, 2, 3, 7,", "tracked: [1, 2, 12, 7,")),
            "test.yaml: hal.sim.tracked: 12 (element 2) is not a joint of Table 1 (1..11)");
  EXPECT_EQ(error_of(arm_edit("tracked: [1, 2, 3, 7,", "tracked: [1, 2, 2.5, 7,")),
            "test.yaml: hal.sim.tracked: 2.5 (element 2) is not a joint of Table 1 (1..11)");
  EXPECT_EQ(error_of(arm_edit("tracked: [1, 2, 3, 7,", "tracked: [1, 2, 1, 7,")),
            "test.yaml: hal.sim.tracked: 1 (element 2) is listed twice");
  EXPECT_EQ(error_of(arm_edit("tracked: [1, 2, 3, 7, 8, 9, 10, 11]", "tracked: []")),
            "test.yaml: hal.sim.tracked: [] must name at least one joint");
  // A valid plant joint list that the joints: section does not match.
  EXPECT_EQ(error_of(arm_edit("tracked: [1, 2, 3, 7, 8, 9, 10, 11]", "tracked: [10, 11]")),
            "test.yaml: joints: 8 joints configured but the plant tracks 2");
}

TEST(SimArmConfigTest, RefusesAnUnknownPassiveModeAndBadBrakesNamingKeyAndValue) {
  EXPECT_EQ(error_of(arm_edit("    passive: braked\n", "    passive: floating\n")),
            "test.yaml: hal.sim.passive: 'floating' is not one of locked, braked");
  EXPECT_EQ(error_of(arm_edit("{stiffness: 2.0e5, damping: 4.0e3, torque_limit: 1000.0}",
                              "{stiffness: 0, damping: 4.0e3, torque_limit: 1000.0}")),
            "test.yaml: hal.sim.brakes[0].stiffness: 0 must be a finite number > 0");
  EXPECT_EQ(error_of(arm_edit("{stiffness: 2.0e5, damping: 4.0e3, torque_limit: 1000.0}",
                              "{stiffness: 2.0e5, damping: -1, torque_limit: 1000.0}")),
            "test.yaml: hal.sim.brakes[0].damping: -1 must be a finite number >= 0");
  EXPECT_EQ(error_of(arm_edit("{stiffness: 2.0e5, damping: 4.0e3, torque_limit: 1000.0}",
                              "{stiffness: 2.0e5, damping: 4.0e3, holding: 1000.0}")),
            "test.yaml: hal.sim.brakes[0].holding: unknown key");
  const std::string one =
      "      - {stiffness: 200.0, damping: 5.0, torque_limit: 5.0}       # joint_11\n";
  EXPECT_EQ(error_of(arm_edit(one, "")), "test.yaml: hal.sim.brakes: 7 brakes for 8 joints");
  // passive: locked is a valid whole arm too: the set-up joints rigid, none reported.
  const DaemonConfig locked =
      parse_daemon_config(arm_edit("    passive: braked\n", "    passive: locked\n"), "test.yaml");
  EXPECT_EQ(locked.sim.plant.scenario.passive, plant::PassiveMode::kLocked);
}

}  // namespace
}  // namespace trocar::app
