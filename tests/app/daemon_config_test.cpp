#include "trocar/app/daemon_config.hpp"

#include <gtest/gtest.h>

#include <initializer_list>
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
  const std::string with_k =
      edit("    kd: 8\n", "    kd: 8\n    transmission: {stiffness: 30.0, damping: 0.03}\n");
  const DaemonConfig c = parse_daemon_config(with_k, "test.yaml");
  ASSERT_EQ(c.controller.joints.size(), 2u);
  EXPECT_TRUE(c.controller.joints[0].transmission.flexible);
  EXPECT_EQ(c.controller.joints[0].transmission.stiffness, 30.0);
  EXPECT_EQ(c.controller.joints[0].transmission.damping, 0.03);
  EXPECT_FALSE(c.controller.joints[1].transmission.flexible);
  EXPECT_EQ(c.controller.joints[0].torque_limit, 5.0);  // limits.max_torque
  EXPECT_EQ(error_of(edit("    kd: 8\n", "    kd: 8\n    transmission: {stiffness: 0}\n")),
            "test.yaml: joints[0].transmission.stiffness: 0 must be a finite number > 0");
  EXPECT_EQ(error_of(edit("    kd: 8\n", "    kd: 8\n    transmission: {stiffness: -2}\n")),
            "test.yaml: joints[0].transmission.stiffness: -2 must be a finite number > 0");
  // The YAML reader refuses non-finite numbers itself, naming the key and the text.
  EXPECT_EQ(error_of(edit("    kd: 8\n", "    kd: 8\n    transmission: {stiffness: .inf}\n")),
            "test.yaml: joints[0].transmission.stiffness: '.inf' is not a number");
  EXPECT_EQ(error_of(edit("    kd: 8\n", "    kd: 8\n    transmission: {stiffness: .nan}\n")),
            "test.yaml: joints[0].transmission.stiffness: '.nan' is not a number");
  EXPECT_NE(error_of(edit("    kd: 8\n", "    kd: 8\n    transmission: {damping: 0.03}\n"))
                .find("joints[0].transmission"),
            std::string::npos);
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
