// Validation of incoming samples: each class of malformed sample is refused with its reason.

#include "trocar/dds/convert.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

namespace trocar::dds {
namespace {

using trajectory::Reason;

constexpr const char* kArm = "arm-a";

TrajectoryRequest three_joint_request(bool velocities = true, bool accelerations = true) {
  TrajectoryRequest r;
  r.trajectory_id = "console/17";
  r.trajectory.joint_names = {"j9", "j10", "j11"};
  for (int i = 1; i <= 3; ++i) {
    trajectory::TrajectoryPoint p;
    p.positions = {0.1 * i, 0.2 * i, 0.3 * i};
    if (velocities) p.velocities = {0.01, 0.02, 0.03};
    if (accelerations) p.accelerations = {0.0, -0.1, 0.1};
    p.time_from_start = 0.5 * i;
    r.trajectory.points.push_back(p);
  }
  return r;
}

class ConvertTest : public ::testing::Test {
 protected:
  void SetUp() override {
    options_.arm_id = kArm;
    options_.realtime_minus_monotonic_ns = 1'000'000'000'000;  // realtime is 1000 s ahead
    options_.now_realtime_ns = 1'700'000'000'000'000'000;
    to_sample(kArm, three_joint_request(), *sample_, 0);
  }

  void expect_refused(std::uint16_t code, const std::string& text_part) {
    const Result<TrajectoryRequest> r = from_sample(*sample_, options_);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.rejection().code, code) << r.rejection().text;
    EXPECT_NE(r.rejection().text.find(text_part), std::string::npos) << r.rejection().text;
  }

  IncomingOptions options_;
  Sample<JointTrajectorySample> sample_;
};

TEST_F(ConvertTest, AcceptsWellFormedTrajectoryAndKeepsEveryValue) {
  const Result<TrajectoryRequest> r = from_sample(*sample_, options_);
  ASSERT_TRUE(r.ok()) << r.rejection().text;
  const TrajectoryRequest expected = three_joint_request();
  EXPECT_EQ(r.value().trajectory_id, expected.trajectory_id);
  EXPECT_EQ(r.value().trajectory.joint_names, expected.trajectory.joint_names);
  ASSERT_EQ(r.value().trajectory.points.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    const auto& got = r.value().trajectory.points[i];
    const auto& want = expected.trajectory.points[i];
    EXPECT_EQ(got.positions, want.positions);
    EXPECT_EQ(got.velocities, want.velocities);
    EXPECT_EQ(got.accelerations, want.accelerations);
    EXPECT_NEAR(got.time_from_start, want.time_from_start, 1e-9);
  }
  EXPECT_FALSE(r.value().trajectory.start_time_ns.has_value());
}

TEST_F(ConvertTest, AcceptsPositionsOnlyAndPositionsWithVelocities) {
  to_sample(kArm, three_joint_request(false, false), *sample_, 0);
  EXPECT_TRUE(from_sample(*sample_, options_).ok());
  to_sample(kArm, three_joint_request(true, false), *sample_, 0);
  EXPECT_TRUE(from_sample(*sample_, options_).ok());
}

TEST_F(ConvertTest, MapsAbsoluteStartFromRealtimeToMonotonic) {
  sample_->start = trocar_v1_START_AT;
  sample_->start_time = to_time(options_.now_realtime_ns + 2'000'000'000);
  const Result<TrajectoryRequest> r = from_sample(*sample_, options_);
  ASSERT_TRUE(r.ok()) << r.rejection().text;
  ASSERT_TRUE(r.value().trajectory.start_time_ns.has_value());
  EXPECT_EQ(*r.value().trajectory.start_time_ns,
            options_.now_realtime_ns + 2'000'000'000 - options_.realtime_minus_monotonic_ns);
}

TEST_F(ConvertTest, ClientBuilderSendsMonotonicStartAsRealtime) {
  TrajectoryRequest request = three_joint_request();
  request.trajectory.start_time_ns = 5'000'000'000;
  to_sample(kArm, request, *sample_, options_.realtime_minus_monotonic_ns);
  EXPECT_EQ(sample_->start, trocar_v1_START_AT);
  EXPECT_EQ(to_ns(sample_->start_time), 5'000'000'000 + options_.realtime_minus_monotonic_ns);
}

TEST_F(ConvertTest, RefusesAnotherArmsTrajectory) {
  ASSERT_TRUE(set_string(sample_->arm_id, "arm-b"));
  expect_refused(reason_code(WireReason::kWrongArm), "wrong_arm: arm_id: 'arm-b'");
}

TEST_F(ConvertTest, RefusesEmptyTrajectoryId) {
  sample_->trajectory_id[0] = '\0';
  expect_refused(reason_code(WireReason::kBadString), "trajectory_id: empty");
}

TEST_F(ConvertTest, RefusesUnterminatedString) {
  std::memset(sample_->trajectory_id, 'x', sizeof sample_->trajectory_id);
  expect_refused(reason_code(WireReason::kBadString), "trajectory_id: not terminated within 64");
}

TEST_F(ConvertTest, RefusesEmptyJointName) {
  sample_->joint_names._buffer[1][0] = '\0';
  expect_refused(reason_code(WireReason::kBadString), "joint_names[1]: empty");
}

TEST_F(ConvertTest, RefusesOverlongJointName) {
  std::memset(sample_->joint_names._buffer[2], 'j', sizeof sample_->joint_names._buffer[2]);
  expect_refused(reason_code(WireReason::kBadString), "joint_names[2]: not terminated");
}

TEST_F(ConvertTest, RefusesControlCharacterInJointName) {
  sample_->joint_names._buffer[0][1] = '\n';
  expect_refused(reason_code(WireReason::kBadString), "joint_names[0]: control character 10");
}

TEST_F(ConvertTest, RefusesUnknownStartKind) {
  const std::int32_t bogus = 7;
  std::memcpy(&sample_->start, &bogus, sizeof bogus);
  expect_refused(reason_code(WireReason::kUnknownEnum), "start: 7 is not a StartKind");
}

TEST_F(ConvertTest, RefusesNanosecondsOutOfRange) {
  sample_->start = trocar_v1_START_AT;
  sample_->start_time = to_time(options_.now_realtime_ns);
  sample_->start_time.nanosec = 1'000'000'000;
  expect_refused(reason_code(WireReason::kBadTime), "start_time: nanosec 1000000000");
  sample_->start_time.nanosec = 0;
  sample_->points._buffer[1].time_from_start.nanosec = 2'000'000'000;
  expect_refused(reason_code(WireReason::kBadTime), "points[1].time_from_start");
}

TEST_F(ConvertTest, RefusesStartFarInTheFuture) {
  sample_->start = trocar_v1_START_AT;
  sample_->start_time = to_time(options_.now_realtime_ns + 7200LL * 1'000'000'000);
  expect_refused(reason_code(WireReason::kBadTime), "start_time: 7200 s in the future");
}

TEST_F(ConvertTest, RefusesNegativeStartTime) {
  sample_->start = trocar_v1_START_AT;
  sample_->start_time.sec = -5;
  expect_refused(reason_code(WireReason::kBadTime), "start_time: negative");
}

TEST_F(ConvertTest, RefusesNoJointNames) {
  sample_->joint_names._length = 0;
  expect_refused(reason_code(Reason::kNoJoints), "no_joints: joint_names: empty");
}

TEST_F(ConvertTest, RefusesNoPoints) {
  const std::uint32_t points = sample_->points._length;
  sample_->points._length = 0;
  expect_refused(reason_code(Reason::kEmpty), "points: empty");
  sample_->points._length = points;  // the sample is freed by its length
}

TEST_F(ConvertTest, RefusesSequenceBeyondItsBound) {
  const std::uint32_t length = sample_->joint_names._length;
  sample_->joint_names._length = kMaxJoints + 1;
  expect_refused(reason_code(WireReason::kBadSequence),
                 "joint_names: 17 elements, the bound is 16");
  sample_->joint_names._length = length;
  const std::uint32_t points = sample_->points._length;
  sample_->points._length = kMaxPoints + 1;
  expect_refused(reason_code(Reason::kTooManyPoints), "points: 1025 points");
  sample_->points._length = points;  // the sample is freed by its length
}

TEST_F(ConvertTest, RefusesSequenceWithoutBuffer) {
  double* buffer = sample_->points._buffer[0].positions._buffer;
  sample_->points._buffer[0].positions._buffer = nullptr;
  expect_refused(reason_code(WireReason::kBadSequence),
                 "points[0].positions: 3 elements but no buffer");
  sample_->points._buffer[0].positions._buffer = buffer;
}

TEST_F(ConvertTest, RefusesPositionsOfWrongLength) {
  sample_->points._buffer[2].positions._length = 2;
  expect_refused(reason_code(Reason::kSizeMismatch),
                 "points[2].positions: 2 values for 3 joint names");
}

TEST_F(ConvertTest, RefusesOptionalVelocitiesOfWrongLength) {
  sample_->points._buffer[1].velocities._length = 2;
  expect_refused(reason_code(Reason::kSizeMismatch),
                 "points[1].velocities: 2 values for 3 joint names (give none or one per joint)");
}

TEST_F(ConvertTest, RefusesOptionalAccelerationsOfWrongLength) {
  sample_->points._buffer[0].accelerations._length = 1;
  expect_refused(reason_code(Reason::kSizeMismatch), "points[0].accelerations: 1 values");
}

TEST_F(ConvertTest, RefusesAccelerationsWithoutVelocities) {
  for (std::uint32_t i = 0; i < sample_->points._length; ++i)
    sample_->points._buffer[i].velocities._length = 0;
  expect_refused(reason_code(Reason::kSizeMismatch),
                 "points[0].accelerations: given without velocities");
}

TEST_F(ConvertTest, RefusesFieldsMixedAcrossPoints) {
  sample_->points._buffer[2].accelerations._length = 0;
  expect_refused(reason_code(Reason::kSizeMismatch), "points[2].accelerations: fields mixed");
}

TEST_F(ConvertTest, RefusesNonFiniteValues) {
  sample_->points._buffer[1].positions._buffer[2] = std::numeric_limits<double>::quiet_NaN();
  expect_refused(reason_code(Reason::kNonFinite), "non_finite: points[1].positions[2]: nan");
  sample_->points._buffer[1].positions._buffer[2] = 0.0;
  sample_->points._buffer[0].velocities._buffer[0] = std::numeric_limits<double>::infinity();
  expect_refused(reason_code(Reason::kNonFinite), "points[0].velocities[0]: inf");
  sample_->points._buffer[0].velocities._buffer[0] = 0.0;
  sample_->points._buffer[2].accelerations._buffer[1] = -std::numeric_limits<double>::infinity();
  expect_refused(reason_code(Reason::kNonFinite), "points[2].accelerations[1]: -inf");
}

TEST_F(ConvertTest, ClientBuilderRefusesWhatDoesNotFit) {
  TrajectoryRequest r = three_joint_request();
  r.trajectory.joint_names[0] = std::string(kMaxNameLength + 1, 'n');
  EXPECT_THROW(to_sample(kArm, r, *sample_, 0), std::invalid_argument);
  r = three_joint_request();
  r.trajectory.joint_names.resize(kMaxJoints + 1, "x");
  EXPECT_THROW(to_sample(kArm, r, *sample_, 0), std::invalid_argument);
  EXPECT_THROW(to_sample(std::string(kMaxArmIdLength + 1, 'a'), three_joint_request(), *sample_, 0),
               std::invalid_argument);
}

// ----- commands --------------------------------------------------------------------------------

class CommandConvertTest : public ::testing::Test {
 protected:
  void SetUp() override {
    options_.arm_id = kArm;
    to_sample(kArm, CommandRequest{"ctl/1", CommandKind::kSetMode, control::ControlMode::kAdaptive},
              *sample_);
  }
  IncomingOptions options_;
  Sample<CommandSample> sample_;
};

TEST_F(CommandConvertTest, AcceptsEveryKindAndMode) {
  for (int k = trocar_v1_COMMAND_ENABLE; k <= trocar_v1_COMMAND_SET_MODE; ++k) {
    for (int m = trocar_v1_MODE_PD; m <= trocar_v1_MODE_COMPUTED_TORQUE; ++m) {
      sample_->kind = static_cast<trocar_v1_CommandKind>(k);
      sample_->mode = static_cast<trocar_v1_ControlMode>(m);
      const Result<CommandRequest> r = from_sample(*sample_, options_);
      ASSERT_TRUE(r.ok()) << r.rejection().text;
      EXPECT_EQ(static_cast<int>(r.value().kind), k);
      EXPECT_EQ(to_idl(r.value().mode), m);
      EXPECT_EQ(r.value().request_id, "ctl/1");
    }
  }
}

TEST_F(CommandConvertTest, RefusesUnknownKindAndMode) {
  std::int32_t bogus = 42;
  std::memcpy(&sample_->kind, &bogus, sizeof bogus);
  Result<CommandRequest> r = from_sample(*sample_, options_);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.rejection().code, reason_code(WireReason::kUnknownEnum));
  EXPECT_EQ(r.rejection().text, "unknown_enum: kind: 42 is not a CommandKind");

  sample_->kind = trocar_v1_COMMAND_SET_MODE;
  bogus = -1;
  std::memcpy(&sample_->mode, &bogus, sizeof bogus);
  r = from_sample(*sample_, options_);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.rejection().text, "unknown_enum: mode: -1 is not a ControlMode");
}

TEST_F(CommandConvertTest, RefusesAnotherArmsCommandAndEmptyRequestId) {
  ASSERT_TRUE(set_string(sample_->arm_id, "arm-b"));
  Result<CommandRequest> r = from_sample(*sample_, options_);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.rejection().code, reason_code(WireReason::kWrongArm));

  ASSERT_TRUE(set_string(sample_->arm_id, kArm));
  sample_->request_id[0] = '\0';
  r = from_sample(*sample_, options_);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.rejection().text, "bad_string: request_id: empty");
}

// ----- outgoing --------------------------------------------------------------------------------

TEST(ReplyConvertTest, RejectionCarriesCodeAndTextAndLongTextIsCutAtCharacterBoundary) {
  Rejection rejection{reason_code(Reason::kVelocityLimit),
                      "velocity_limit: " + std::string(300, 'v')};
  Sample<CommandReplySample> out;
  to_sample(kArm, rejected("ctl/9", rejection, 123), *out);
  EXPECT_EQ(out->outcome, trocar_v1_OUTCOME_REJECTED);
  EXPECT_EQ(out->reason_code, reason_code(Reason::kVelocityLimit));
  EXPECT_EQ(std::strlen(out->reason_text), kMaxTextLength);

  // "é" is two bytes; a cut in the middle of one must back off to the character before.
  std::string text(kMaxTextLength - 1, 'a');
  text += "\xC3\xA9";
  to_sample(kArm, Reply{"ctl/9", Outcome::kAborted, 1, text, 0.5, 0}, *out);
  EXPECT_EQ(std::strlen(out->reason_text), kMaxTextLength - 1);
}

TEST(ReplyConvertTest, ClientRefusesUnknownOutcomeAndNonFiniteProgress) {
  Sample<TrajectoryStatusSample> s;
  to_sample(kArm, Reply{"t/1", Outcome::kSucceeded, 0, "", 1.0, 5}, *s);
  ASSERT_TRUE(from_sample(*s).ok());
  const std::int32_t bogus = 6;
  std::memcpy(&s->outcome, &bogus, sizeof bogus);
  EXPECT_EQ(from_sample(*s).rejection().code, reason_code(WireReason::kUnknownEnum));
  s->outcome = trocar_v1_OUTCOME_ACCEPTED;
  s->progress = std::nan("");
  EXPECT_EQ(from_sample(*s).rejection().code, reason_code(Reason::kNonFinite));
}

TEST(ArmStatusConvertTest, KeepsWindowAndLifetimeTimingApart) {
  ArmState a;
  a.stamp_realtime_ns = 1'700'000'000'000'000'000;
  a.period_ns = 1'000'000;
  a.wakeup_latency = {100, 20'000, 30'000, 30'000, 30'000};
  a.compute_time = {100, 41'000, 52'000, 55'000, 55'000};
  a.overruns = 3;
  a.wakeup_latency_lifetime = {9'000'100, 21'000, 480'000, 1'900'000, 15'325'200};
  a.compute_time_lifetime = {9'000'100, 40'000, 62'000, 90'000, 2'000'000};
  a.window_ns = 100'000'000;
  Sample<ArmStatusSample> s;
  to_sample(kArm, a, *s);
  EXPECT_EQ(s->timing.wakeup_latency.p50_ns, 20'000);
  EXPECT_EQ(s->timing.wakeup_latency_lifetime.max_ns, 15'325'200);
  EXPECT_EQ(s->timing.window_ns, 100'000'000);
  const Result<ArmState> r = from_sample(*s);
  ASSERT_TRUE(r.ok()) << r.rejection().text;
  const ArmState& got = r.value();
  auto expect_same = [](const LatencyInfo& x, const LatencyInfo& y, const char* what) {
    EXPECT_EQ(x.count, y.count) << what;
    EXPECT_EQ(x.p50_ns, y.p50_ns) << what;
    EXPECT_EQ(x.p99_ns, y.p99_ns) << what;
    EXPECT_EQ(x.p999_ns, y.p999_ns) << what;
    EXPECT_EQ(x.max_ns, y.max_ns) << what;
  };
  expect_same(got.wakeup_latency, a.wakeup_latency, "wakeup_latency");
  expect_same(got.compute_time, a.compute_time, "compute_time");
  expect_same(got.wakeup_latency_lifetime, a.wakeup_latency_lifetime, "wakeup_latency_lifetime");
  expect_same(got.compute_time_lifetime, a.compute_time_lifetime, "compute_time_lifetime");
  EXPECT_EQ(got.window_ns, 100'000'000);
  EXPECT_EQ(got.overruns, 3u);

  s->timing.window_ns = -1;
  const Result<ArmState> bad = from_sample(*s);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.rejection().code, reason_code(WireReason::kBadTime));
  EXPECT_EQ(bad.rejection().text, "bad_time: timing.window_ns: -1 is negative (a window's length)");
}

TEST(TimeConvertTest, RoundTripsNegativeAndPositiveInstants) {
  for (std::int64_t ns :
       {0LL, 1LL, 999'999'999LL, 1'700'000'000'123'456'789LL, -1LL, -1'500'000'000LL}) {
    const trocar_v1_Time t = to_time(ns);
    EXPECT_LT(t.nanosec, 1'000'000'000u);
    EXPECT_EQ(to_ns(t), ns);
  }
  const trocar_v1_Duration d = to_duration_sample(1.9999999999);
  EXPECT_EQ(d.sec, 2);
  EXPECT_EQ(d.nanosec, 0u);
}

}  // namespace
}  // namespace trocar::dds
