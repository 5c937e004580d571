// The ROS 2 / CRTK profile's mappings: trocard's states as CRTK's, CRTK's commands as trocard's,
// ROS JointStates into the native samples (then judged by the native checks), and the ticks'
// JointStates.

#include "trocar/ros2/ros2_mapping.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "trocar/app/daemon_config.hpp"
#include "trocar/stream/gate.hpp"

namespace trocar::ros2 {
namespace {

runtime::StatusSnapshot status(safety::State s) {
  runtime::StatusSnapshot st;
  st.state = s;
  return st;
}

TEST(OperatingStateTest, MapsEverySupervisorStateOntoCrtk) {
  using safety::State;
  EXPECT_EQ(operating_state(status(State::kDisabled), false).state, CrtkState::kDisabled);
  EXPECT_EQ(operating_state(status(State::kEnabled), false).state, CrtkState::kEnabled);
  EXPECT_EQ(operating_state(status(State::kTracking), false).state, CrtkState::kEnabled);
  EXPECT_EQ(operating_state(status(State::kFault), false).state, CrtkState::kFault);
  EXPECT_EQ(operating_state(status(State::kEstop), false).state, CrtkState::kFault);
  // Paused only while enabled and holding: a pause does not survive a disable or a fault.
  EXPECT_EQ(operating_state(status(State::kEnabled), true).state, CrtkState::kPaused);
  EXPECT_EQ(operating_state(status(State::kDisabled), true).state, CrtkState::kDisabled);
  EXPECT_EQ(operating_state(status(State::kFault), true).state, CrtkState::kFault);
  EXPECT_STREQ(to_string(CrtkState::kDisabled), "DISABLED");
  EXPECT_STREQ(to_string(CrtkState::kEnabled), "ENABLED");
  EXPECT_STREQ(to_string(CrtkState::kPaused), "PAUSED");
  EXPECT_STREQ(to_string(CrtkState::kFault), "FAULT");
}

TEST(OperatingStateTest, IsHomedAlwaysAndBusyWhileATrajectoryOrAStreamDrivesTheArm) {
  runtime::StatusSnapshot s = status(safety::State::kEnabled);
  EXPECT_TRUE(operating_state(s, false).is_homed);
  EXPECT_FALSE(operating_state(s, false).is_busy);
  s.streaming = true;
  EXPECT_TRUE(operating_state(s, false).is_busy);
  s.streaming = false;
  s.state = safety::State::kTracking;
  s.tracking = true;
  s.trajectory_id = 7;
  EXPECT_TRUE(operating_state(s, false).is_busy);
  EXPECT_TRUE(operating_state(status(safety::State::kDisabled), false).is_homed);
}

TEST(CrtkCommandTest, ParsesCrtksSixCommandsAndRefusesAnythingElseNamingIt) {
  const char* names[] = {"enable", "disable", "pause", "resume", "home", "unhome"};
  for (const char* n : names) {
    const auto r = parse_command(n);
    ASSERT_TRUE(r) << n;
    EXPECT_STREQ(to_string(r.value()), n);
  }
  for (const char* bad : {"Enable", "enable ", "", "estop", "ENABLED"}) {
    const auto r = parse_command(bad);
    ASSERT_FALSE(r) << bad;
    EXPECT_EQ(r.rejection().code, 110);
    EXPECT_EQ(r.rejection().text.rfind("unknown_command: state_command.string: ", 0), 0u)
        << r.rejection().text;
  }
  EXPECT_NE(parse_command("power\x01").rejection().text.find("\\x01"), std::string::npos)
      << "the text is printable";
  EXPECT_FALSE(parse_command(nullptr));
}

TEST(CrtkCommandTest, PlansEachCommandAsTrocardsCounterpart) {
  using safety::State;
  auto p = plan(CrtkCommand::kEnable, State::kDisabled);
  EXPECT_EQ(p.action, CommandAction::kNative);
  EXPECT_EQ(p.native, dds::CommandKind::kEnable);
  p = plan(CrtkCommand::kDisable, State::kEnabled);
  EXPECT_EQ(p.action, CommandAction::kNative);
  EXPECT_EQ(p.native, dds::CommandKind::kDisable);
  p = plan(CrtkCommand::kPause, State::kTracking);
  EXPECT_EQ(p.action, CommandAction::kNative);
  EXPECT_EQ(p.native, dds::CommandKind::kHold);
  EXPECT_EQ(plan(CrtkCommand::kResume, State::kEnabled).action, CommandAction::kResume);
  // home powers a disabled arm (as a CRTK client expects) and is nothing to do on an enabled one.
  p = plan(CrtkCommand::kHome, State::kDisabled);
  EXPECT_EQ(p.action, CommandAction::kNative);
  EXPECT_EQ(p.native, dds::CommandKind::kEnable);
  EXPECT_EQ(plan(CrtkCommand::kHome, State::kEnabled).action, CommandAction::kSucceed);
  EXPECT_EQ(plan(CrtkCommand::kHome, State::kFault).action, CommandAction::kNative);
  p = plan(CrtkCommand::kUnhome, State::kEnabled);
  EXPECT_EQ(p.action, CommandAction::kRefuse);
  EXPECT_EQ(p.text.rfind("not_supported: unhome", 0), 0u) << p.text;
}

TEST(Ros2IdsTest, RequestAndConsoleIdsFollowTheDocumentedScheme) {
  EXPECT_EQ(request_id("state_command", 3), "ros2/state_command/3");
  EXPECT_EQ(request_id("move_jp", 12), "ros2/move_jp/12");
  dds::ParticipantKey k;
  for (std::size_t i = 0; i < sizeof k.guid.v; ++i)
    k.guid.v[i] = static_cast<unsigned char>(i * 17);
  const std::string c = console_id(k);
  EXPECT_EQ(c, "ros2/00112233445566778899aabbccddeeff");
  EXPECT_LE(c.size(), dds::kMaxIdLength);
  EXPECT_EQ(console_id(std::nullopt), "ros2/unknown");
}

// A ROS JointState built as a decoder would hand it over (heap strings and buffers).
class RosJointState {
 public:
  RosJointState(const std::vector<std::string>& names, const std::vector<double>& position,
                const std::vector<double>& velocity = {}, const std::vector<double>& effort = {}) {
    std::memset(&s_, 0, sizeof s_);
    dds::resize_sequence(s_.name, static_cast<std::uint32_t>(names.size()));
    for (std::size_t i = 0; i < names.size(); ++i)
      s_.name._buffer[i] = dds_string_dup(names[i].c_str());
    dds::assign_sequence(s_.position, position);
    dds::assign_sequence(s_.velocity, velocity);
    dds::assign_sequence(s_.effort, effort);
    s_.header.frame_id = dds_string_dup("");
  }
  ~RosJointState() {
    dds_sample_free(&s_, &sensor_msgs_msg_dds__JointState__desc, DDS_FREE_CONTENTS);
  }
  RosJointState(const RosJointState&) = delete;
  RosJointState& operator=(const RosJointState&) = delete;
  JointStateSample& get() { return s_; }

 private:
  JointStateSample s_;
};

constexpr std::int64_t kNow = 1'700'000'000'123'456'789;

dds::IncomingOptions opts() {
  dds::IncomingOptions o;
  o.arm_id = "arm0";
  o.realtime_minus_monotonic_ns = kNow - 5'000'000'000;
  o.now_realtime_ns = kNow;
  o.now_monotonic_ns = 5'000'000'000;
  return o;
}

TEST(JointStateMappingTest, AServoSampleCarriesTheIdsNamesValuesAndAZeroStampBecomesTheReceipt) {
  RosJointState in({"joint_10", "joint_11"}, {0.1, -0.2}, {0.5, 0.6}, {0.01, 0.02});
  dds::Sample<dds::JointServoSample> out;
  ASSERT_FALSE(to_servo_sample(in.get(), "arm0", "ros2/abc", 42, kNow, *out));
  EXPECT_STREQ(out->arm_id, "arm0");
  EXPECT_STREQ(out->console_id, "ros2/abc");
  EXPECT_EQ(out->sequence_number, 42u);
  EXPECT_EQ(dds::to_ns(out->stamp), kNow);
  ASSERT_EQ(out->name._length, 2u);
  EXPECT_STREQ(out->name._buffer[1], "joint_11");
  EXPECT_EQ(out->position._buffer[1], -0.2);
  EXPECT_EQ(out->velocity._buffer[0], 0.5);
  EXPECT_EQ(out->effort._buffer[1], 0.02);
  // The native checks take it.
  const auto r = dds::from_sample(*out, stream::StreamKind::kServo, opts());
  ASSERT_TRUE(r) << r.rejection().text;
  EXPECT_EQ(r.value().console_id, "ros2/abc");
  EXPECT_EQ(r.value().sequence, 42u);
  EXPECT_EQ(r.value().received_ns, 5'000'000'000);
  EXPECT_EQ(r.value().stamp_ns, 5'000'000'000);

  // A stamp given is kept.
  in.get().header.stamp.sec = 1'700'000'000;
  in.get().header.stamp.nanosec = 100;
  ASSERT_FALSE(to_servo_sample(in.get(), "arm0", "ros2/abc", 43, kNow, *out));
  EXPECT_EQ(out->stamp.sec, 1'700'000'000);
  EXPECT_EQ(out->stamp.nanosec, 100u);
}

TEST(JointStateMappingTest, WhatANativeSampleCannotHoldIsRefusedWithTheWireCodes) {
  dds::Sample<dds::JointServoSample> out;
  const std::string long_name(dds::kMaxNameLength + 1, 'j');
  RosJointState long_one({"joint_10", long_name}, {0.1, 0.2});
  auto r = to_servo_sample(long_one.get(), "arm0", "c", 1, kNow, *out);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->code, 101);
  EXPECT_EQ(r->text, "bad_string: name[1]: 65 characters, more than 64");

  std::vector<std::string> many_names(dds::kMaxJoints + 1, "j");
  RosJointState too_many(many_names, {});
  r = to_servo_sample(too_many.get(), "arm0", "c", 1, kNow, *out);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->code, 104);
  EXPECT_EQ(r->text, "bad_sequence: name: 17 names, more than the 16 joints a sample can hold");

  for (int field = 0; field < 3; ++field) {
    std::vector<double> big(dds::kMaxJoints + 1, 0.0);
    RosJointState in({"joint_10"}, field == 0 ? big : std::vector<double>{0.0},
                     field == 1 ? big : std::vector<double>{},
                     field == 2 ? big : std::vector<double>{});
    r = to_servo_sample(in.get(), "arm0", "c", 1, kNow, *out);
    ASSERT_TRUE(r) << field;
    EXPECT_EQ(r->code, 104);
    const char* names[] = {"position", "velocity", "effort"};
    EXPECT_EQ(r->text, std::string("bad_sequence: ") + names[field] +
                           ": 17 values, more than the 16 joints a sample can hold");
  }
}

// What the bridge does with a mapped sample: the native wire checks, then the stream gate of the
// shipped config (torque on), as StreamPort does for a native JointServo.
std::uint16_t native_verdict(const dds::JointServoSample& sample) {
  static const app::DaemonConfig config =
      app::parse_daemon_config(app::default_config_yaml(), "shipped");
  stream::StreamGate gate(config.stream, config.trajectory, config.period_s);
  const auto r = dds::from_sample(sample, stream::StreamKind::kServo, opts());
  if (!r) return r.rejection().code;
  stream::StreamSample s;
  return gate.check(r.value(), true, s).code;
}

TEST(JointStateMappingTest, WrongLengthsAndNanGoThroughTheNativeChecksWithTheirCodes) {
  dds::Sample<dds::JointServoSample> out;
  RosJointState good({"joint_10", "joint_11"}, {0.0, 0.0});
  ASSERT_FALSE(to_servo_sample(good.get(), "arm0", "c", 1, kNow, *out));
  EXPECT_EQ(native_verdict(*out), 0u);

  RosJointState short_pos({"joint_10", "joint_11"}, {0.1});
  ASSERT_FALSE(to_servo_sample(short_pos.get(), "arm0", "c", 1, kNow, *out));
  EXPECT_EQ(native_verdict(*out), 6u);  // size_mismatch

  RosJointState nan({"joint_10", "joint_11"}, {0.0, std::numeric_limits<double>::quiet_NaN()});
  ASSERT_FALSE(to_servo_sample(nan.get(), "arm0", "c", 2, kNow, *out));
  EXPECT_EQ(native_verdict(*out), 7u);  // non_finite

  RosJointState short_vel({"joint_10", "joint_11"}, {0.0, 0.0}, {0.0});
  ASSERT_FALSE(to_servo_sample(short_vel.get(), "arm0", "c", 3, kNow, *out));
  EXPECT_EQ(native_verdict(*out), 6u);

  RosJointState unknown({"joint_10", "joint_12"}, {0.0, 0.0});
  ASSERT_FALSE(to_servo_sample(unknown.get(), "arm0", "c", 4, kNow, *out));
  EXPECT_EQ(native_verdict(*out), 4u);  // unknown_joint

  RosJointState one({"joint_10"}, {0.0});
  ASSERT_FALSE(to_servo_sample(one.get(), "arm0", "c", 5, kNow, *out));
  EXPECT_EQ(native_verdict(*out), 126u);  // wrong_joints: a stream names every joint
}

TEST(JointStateMappingTest, AMoveTakesNamesAndPositionsAndItsChecksAreTheNativeOnes) {
  RosJointState in({"joint_11", "joint_10"}, {0.3, -0.3}, {9.0}, {1.0});
  dds::Sample<dds::JointMoveSample> out;
  ASSERT_FALSE(to_move_sample(in.get(), "arm0", "ros2/move_jp/1", *out));
  EXPECT_STREQ(out->move_id, "ros2/move_jp/1");
  ASSERT_EQ(out->name._length, 2u);
  EXPECT_STREQ(out->name._buffer[0], "joint_11");
  EXPECT_EQ(out->position._buffer[1], -0.3);
  const auto r = dds::from_sample(*out, opts());
  ASSERT_TRUE(r) << r.rejection().text;
  EXPECT_EQ(r.value().move_id, "ros2/move_jp/1");

  RosJointState nan({"joint_10"}, {std::numeric_limits<double>::infinity()});
  ASSERT_FALSE(to_move_sample(nan.get(), "arm0", "ros2/move_jp/2", *out));
  const auto bad = dds::from_sample(*out, opts());
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.rejection().code, 7) << bad.rejection().text;

  RosJointState mismatch({"joint_10", "joint_11"}, {0.1});
  ASSERT_FALSE(to_move_sample(mismatch.get(), "arm0", "ros2/move_jp/3", *out));
  EXPECT_EQ(dds::from_sample(*out, opts()).rejection().code, 6);

  std::vector<double> big(dds::kMaxJoints + 1, 0.0);
  RosJointState too_many({"joint_10"}, big);
  const auto r2 = to_move_sample(too_many.get(), "arm0", "ros2/move_jp/4", *out);
  ASSERT_TRUE(r2);
  EXPECT_EQ(r2->code, 104);
}

TEST(JointStateFillTest, MeasuredAndSetpointJointStatesOfOneTick) {
  dds::Sample<JointStateSample> measured;
  dds::Sample<JointStateSample> setpoint;
  prepare_joint_state(*measured, "arm0_base", {"joint_10", "joint_11"});
  prepare_joint_state(*setpoint, "arm0_base", {"joint_10", "joint_11"});
  tick::TickRecord rec;
  rec.tick = 77;
  rec.time_ns = 2'000'000'500;
  rec.joint_count = 2;
  for (std::uint32_t j = 0; j < 2; ++j) {
    tick::JointTick& t = rec.joints[j];
    t.position = 1.0 + j;
    t.velocity = 2.0 + j;
    t.effort = 3.0 + j;
    t.desired_position = 4.0 + j;
    t.desired_velocity = 5.0 + j;
    t.torque = 6.0 + j;
  }
  const std::int64_t offset = 1'000'000'000'000'000'000;
  fill_joint_state(rec, offset, JointStateKind::kMeasured, *measured);
  fill_joint_state(rec, offset, JointStateKind::kSetpoint, *setpoint);
  const trocar_v1_Time native = dds::to_time(rec.time_ns + offset);  // JointTelemetry's stamp
  EXPECT_EQ(measured->header.stamp.sec, native.sec);
  EXPECT_EQ(measured->header.stamp.nanosec, native.nanosec);
  EXPECT_EQ(measured->header.stamp.nanosec, 500u);
  EXPECT_STREQ(measured->header.frame_id, "arm0_base");
  ASSERT_EQ(measured->name._length, 2u);
  EXPECT_STREQ(measured->name._buffer[1], "joint_11");
  EXPECT_EQ(measured->position._buffer[1], 2.0);
  EXPECT_EQ(measured->velocity._buffer[1], 3.0);
  EXPECT_EQ(measured->effort._buffer[1], 4.0);
  EXPECT_EQ(setpoint->position._buffer[0], 4.0);
  EXPECT_EQ(setpoint->velocity._buffer[0], 5.0);
  EXPECT_EQ(setpoint->effort._buffer[0], 6.0);

  // The tool tip's joints: the link side where the tick has it.
  rec.joints[1].link_source = tick::LinkSource::kEstimated;
  rec.joints[1].link_position = 0.25;
  std::vector<double> q(2);
  tool_joint_positions(rec, q);
  EXPECT_EQ(q[0], 1.0);
  EXPECT_EQ(q[1], 0.25);
}

}  // namespace
}  // namespace trocar::ros2
