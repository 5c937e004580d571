// Every IDL type written and read back through Cyclone DDS (serialised to CDR and back) with the
// project's loopback config, publisher and subscriber in this process, real discovery.

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <memory>

#include "dds_test_support.hpp"
#include "trocar/dds/convert.hpp"
#include "trocar/dds/tick_publisher.hpp"
#include "trocar/rt/spsc_ring.hpp"

namespace trocar::dds {
namespace {

using namespace testing;

class RoundTripTest : public ::testing::Test {
 protected:
  RoundTripTest()
      : arm_(test_arm_id()),
        writer_side_(test_participant_options()),
        reader_side_(test_participant_options()) {}

  /// Writes `sample` once both ends matched and calls check on what arrives.
  template <class T, class Check>
  void expect_round_trip(const T& sample, const Qos& qos, Check check) {
    Topic<T> wt(writer_side_);
    Topic<T> rt(reader_side_);
    Writer<T> writer(writer_side_, wt, qos);
    Reader<T> reader(reader_side_, rt, qos);
    ASSERT_TRUE(wait_for_readers(writer)) << "no reader matched " << wt.name() << " within 5 s";
    ASSERT_EQ(writer.write(sample), DDS_RETCODE_OK);
    ASSERT_EQ(take_within(reader, [&](const T& s, const dds_sample_info_t&) { check(s); }), 1)
        << "no " << wt.name() << " sample arrived within 5 s";
  }

  std::string arm_;
  Participant writer_side_;
  Participant reader_side_;
};

TEST_F(RoundTripTest, JointTrajectoryArrivesIntact) {
  TrajectoryRequest request;
  request.trajectory_id = "console/1";
  request.trajectory.joint_names = {"j10", "j11"};
  request.trajectory.points = {{{0.1, -0.2}, {0.5, 0.0}, {1.0, -1.0}, 0.25},
                               {{0.2, -0.1}, {0.0, 0.5}, {0.0, 0.0}, 1.5}};
  request.trajectory.start_time_ns = 123'456'789;
  Sample<JointTrajectorySample> sample;
  to_sample(arm_, request, *sample, 1'000'000'000'000'000'000);

  IncomingOptions options{arm_, 1'000'000'000'000'000'000, 3600.0, 1'000'000'000'000'000'000};
  expect_round_trip(*sample, trajectory_qos(arm_), [&](const JointTrajectorySample& s) {
    const Result<TrajectoryRequest> r = from_sample(s, options);
    ASSERT_TRUE(r.ok()) << r.rejection().text;
    EXPECT_EQ(r.value().trajectory_id, "console/1");
    EXPECT_EQ(r.value().trajectory.joint_names, request.trajectory.joint_names);
    EXPECT_EQ(r.value().trajectory.start_time_ns, request.trajectory.start_time_ns);
    ASSERT_EQ(r.value().trajectory.points.size(), 2u);
    for (std::size_t i = 0; i < 2; ++i) {
      EXPECT_EQ(r.value().trajectory.points[i].positions, request.trajectory.points[i].positions);
      EXPECT_EQ(r.value().trajectory.points[i].velocities, request.trajectory.points[i].velocities);
      EXPECT_EQ(r.value().trajectory.points[i].accelerations,
                request.trajectory.points[i].accelerations);
      EXPECT_DOUBLE_EQ(r.value().trajectory.points[i].time_from_start,
                       request.trajectory.points[i].time_from_start);
    }
  });
}

TEST_F(RoundTripTest, LargestTrajectoryTheBoundsAllowArrivesIntact) {
  TrajectoryRequest request;
  request.trajectory_id = std::string(kMaxIdLength, 'i');
  for (unsigned j = 0; j < kMaxJoints; ++j) {
    request.trajectory.joint_names.push_back(std::string(kMaxNameLength - 3, 'j') +
                                             std::to_string(100 + j));
  }
  for (unsigned i = 0; i < kMaxPoints; ++i) {
    trajectory::TrajectoryPoint p;
    for (unsigned j = 0; j < kMaxJoints; ++j) {
      p.positions.push_back(std::sin(i * 0.01 + j));
      p.velocities.push_back(std::cos(i * 0.01 + j));
      p.accelerations.push_back(-std::sin(i * 0.01 + j));
    }
    p.time_from_start = 0.01 * (i + 1);
    request.trajectory.points.push_back(p);
  }
  Sample<JointTrajectorySample> sample;
  to_sample(std::string(kMaxArmIdLength, 'a'), request, *sample, 0);
  ASSERT_TRUE(set_string(sample->arm_id, arm_));  // the test's partition-unique arm
  IncomingOptions options{arm_, 0, 3600.0, 0};
  expect_round_trip(*sample, trajectory_qos(arm_), [&](const JointTrajectorySample& s) {
    const Result<TrajectoryRequest> r = from_sample(s, options);
    ASSERT_TRUE(r.ok()) << r.rejection().text;
    EXPECT_EQ(r.value().trajectory_id, request.trajectory_id);
    EXPECT_EQ(r.value().trajectory.joint_names, request.trajectory.joint_names);
    ASSERT_EQ(r.value().trajectory.points.size(), kMaxPoints);
    EXPECT_EQ(r.value().trajectory.points.back().accelerations,
              request.trajectory.points.back().accelerations);
  });
}

TEST_F(RoundTripTest, CommandArrivesIntact) {
  Sample<CommandSample> sample;
  to_sample(arm_,
            CommandRequest{"ctl/7", CommandKind::kSetMode, control::ControlMode::kComputedTorque},
            *sample);
  expect_round_trip(*sample, command_qos(arm_), [&](const CommandSample& s) {
    const Result<CommandRequest> r = from_sample(s, IncomingOptions{arm_, 0, 3600.0, 0});
    ASSERT_TRUE(r.ok()) << r.rejection().text;
    EXPECT_EQ(r.value().request_id, "ctl/7");
    EXPECT_EQ(r.value().kind, CommandKind::kSetMode);
    EXPECT_EQ(r.value().mode, control::ControlMode::kComputedTorque);
  });
}

TEST_F(RoundTripTest, CommandReplyArrivesIntact) {
  Sample<CommandReplySample> sample;
  to_sample(arm_,
            Reply{"ctl/7", Outcome::kRejected, 201, "not enabled", 0.0, 1'700'000'000'000'000'001},
            *sample);
  expect_round_trip(*sample, reply_qos(arm_), [&](const CommandReplySample& s) {
    const Result<Reply> r = from_sample(s);
    ASSERT_TRUE(r.ok()) << r.rejection().text;
    EXPECT_EQ(r.value().id, "ctl/7");
    EXPECT_EQ(r.value().outcome, Outcome::kRejected);
    EXPECT_EQ(r.value().reason_code, 201);
    EXPECT_EQ(r.value().reason_text, "not enabled");
    EXPECT_EQ(r.value().stamp_realtime_ns, 1'700'000'000'000'000'001);
  });
}

TEST_F(RoundTripTest, TrajectoryStatusArrivesIntact) {
  Sample<TrajectoryStatusSample> sample;
  to_sample(arm_, Reply{"console/1", Outcome::kAccepted, 0, "", 0.375, 42}, *sample);
  expect_round_trip(*sample, reply_qos(arm_), [&](const TrajectoryStatusSample& s) {
    const Result<Reply> r = from_sample(s);
    ASSERT_TRUE(r.ok()) << r.rejection().text;
    EXPECT_EQ(r.value().id, "console/1");
    EXPECT_EQ(r.value().outcome, Outcome::kAccepted);
    EXPECT_DOUBLE_EQ(r.value().progress, 0.375);
    EXPECT_EQ(std::string(s.arm_id), arm_);
  });
}

ArmState example_arm_state() {
  ArmState a;
  a.stamp_realtime_ns = 1'700'000'000'500'000'000;
  a.state = SupervisorState::kTracking;
  a.mode = control::ControlMode::kAdaptive;
  a.active_trajectory_id = "console/1";
  a.faults = {{17, "j10", "following error 0.2 rad > 0.1 rad"}, {3, "", "bus: 2 frames late"}};
  a.period_ns = 1'000'000;
  a.wakeup_latency = {1000, 8'000, 30'000, 45'000, 60'000};
  a.compute_time = {1000, 40'000, 90'000, 120'000, 150'000};
  a.overruns = 2;
  a.wakeup_latency_lifetime = {90'000, 9'000, 40'000, 900'000, 15'000'000};
  a.compute_time_lifetime = {90'000, 41'000, 95'000, 130'000, 2'000'000};
  a.window_ns = 100'000'000;
  a.counters.ticks = 1000;
  a.counters.trajectories_received = 3;
  a.counters.telemetry_dropped = 1;
  return a;
}

TEST_F(RoundTripTest, ArmStatusArrivesIntact) {
  Sample<ArmStatusSample> sample;
  const ArmState state = example_arm_state();
  to_sample(arm_, state, *sample);
  expect_round_trip(*sample, arm_status_qos(arm_), [&](const ArmStatusSample& s) {
    const Result<ArmState> r = from_sample(s);
    ASSERT_TRUE(r.ok()) << r.rejection().text;
    const ArmState& got = r.value();
    EXPECT_EQ(got.stamp_realtime_ns, state.stamp_realtime_ns);
    EXPECT_EQ(got.state, SupervisorState::kTracking);
    EXPECT_EQ(got.mode, control::ControlMode::kAdaptive);
    EXPECT_EQ(got.active_trajectory_id, "console/1");
    ASSERT_EQ(got.faults.size(), 2u);
    EXPECT_EQ(got.faults[0].code, 17u);
    EXPECT_EQ(got.faults[0].joint, "j10");
    EXPECT_EQ(got.faults[0].text, state.faults[0].text);
    EXPECT_EQ(got.faults[1].text, state.faults[1].text);
    EXPECT_EQ(got.period_ns, 1'000'000);
    EXPECT_EQ(got.wakeup_latency.p99_ns, 30'000);
    EXPECT_EQ(got.compute_time.max_ns, 150'000);
    EXPECT_EQ(got.wakeup_latency.p50_ns, 8'000);
    EXPECT_EQ(got.wakeup_latency_lifetime.count, 90'000u);
    EXPECT_EQ(got.wakeup_latency_lifetime.p50_ns, 9'000);
    EXPECT_EQ(got.wakeup_latency_lifetime.max_ns, 15'000'000);
    EXPECT_EQ(got.compute_time_lifetime.p99_ns, 95'000);
    EXPECT_EQ(got.window_ns, 100'000'000);
    EXPECT_EQ(got.overruns, 2u);
    EXPECT_EQ(got.counters.ticks, 1000u);
    EXPECT_EQ(got.counters.trajectories_received, 3u);
    EXPECT_EQ(got.counters.telemetry_dropped, 1u);
  });
}

// CLOCK_REALTIME − CLOCK_MONOTONIC the publisher is given: the stamps below are exact.
constexpr std::int64_t kRealtimeOffsetNs = 1'700'000'000'000'000'000;

tick::TickRecord example_record(std::uint64_t tick) {
  tick::TickRecord r;
  r.tick = tick;
  r.time_ns = static_cast<std::int64_t>(tick) * 1'000'000;
  r.joint_count = 2;
  for (std::uint32_t j = 0; j < 2; ++j) {
    const double b = static_cast<double>(tick) + 0.1 * j;
    r.joints[j] = tick::JointTick{
        .desired_position = b + 1,
        .desired_velocity = b + 2,
        .desired_acceleration = b + 3,
        .position = b + 4,
        .velocity = b + 5,
        .effort = b + 6,
        .error = b + 7,
        .velocity_error = b + 8,
        .pd_torque = b + 9,
        .nn_torque = b + 10,
        .delta1 = b + 11,
        .delta2 = b + 12,
        .delta3 = b + 13,
        .drive_state = hal::DriveState::kEnabled,
        .link_source = j == 0 ? tick::LinkSource::kMeasured : tick::LinkSource::kEstimated,
        .link_position = b + 14,
        .max_abs_output_weight = b + 15};
  }
  return r;
}

TEST_F(RoundTripTest, SetpointsAndTelemetryArriveFromRingRecords) {
  TickPublisher publisher(writer_side_, arm_, {"j10", "j11"});
  Topic<JointSetpointSample> st(reader_side_);
  Topic<JointTelemetrySample> tt(reader_side_);
  Reader<JointSetpointSample> setpoints(reader_side_, st, stream_qos(arm_));
  Reader<JointTelemetrySample> telemetry(reader_side_, tt, stream_qos(arm_));
  ASSERT_TRUE(wait_for_readers(publisher.setpoint_writer()));
  ASSERT_TRUE(wait_for_readers(publisher.telemetry_writer()));

  rt::SpscRing<tick::TickRecord> ring(8);
  ASSERT_TRUE(ring.try_push(example_record(41)));
  EXPECT_EQ(publisher.drain(ring, kRealtimeOffsetNs), 1u);
  EXPECT_EQ(publisher.published(), 1u);

  ASSERT_EQ(take_within(setpoints,
                        [](const JointSetpointSample& s, const dds_sample_info_t&) {
                          EXPECT_EQ(s.tick, 41u);
                          EXPECT_EQ(s.monotonic_ns, 41'000'000);
                          EXPECT_EQ(to_ns(s.stamp), 1'700'000'000'041'000'000);
                          ASSERT_EQ(s.name._length, 2u);
                          EXPECT_STREQ(s.name._buffer[1], "j11");
                          ASSERT_EQ(s.position._length, 2u);
                          EXPECT_DOUBLE_EQ(s.position._buffer[1], 41.1 + 1);
                          EXPECT_DOUBLE_EQ(s.velocity._buffer[0], 41 + 2);
                          EXPECT_DOUBLE_EQ(s.acceleration._buffer[0], 41 + 3);
                        }),
            1);
  ASSERT_EQ(take_within(telemetry,
                        [](const JointTelemetrySample& t, const dds_sample_info_t&) {
                          EXPECT_EQ(t.tick, 41u);
                          ASSERT_EQ(t.position._length, 2u);
                          const double b = 41.1;
                          EXPECT_DOUBLE_EQ(t.position._buffer[1], b + 4);
                          EXPECT_DOUBLE_EQ(t.velocity._buffer[1], b + 5);
                          EXPECT_DOUBLE_EQ(t.effort._buffer[1], b + 6);
                          EXPECT_DOUBLE_EQ(t.position_error._buffer[1], b + 7);
                          EXPECT_DOUBLE_EQ(t.velocity_error._buffer[1], b + 8);
                          EXPECT_DOUBLE_EQ(t.pd_torque._buffer[1], b + 9);
                          EXPECT_DOUBLE_EQ(t.nn_torque._buffer[1], b + 10);
                          EXPECT_DOUBLE_EQ(t.learning_rate_input._buffer[1], b + 11);
                          EXPECT_DOUBLE_EQ(t.learning_rate_feedback._buffer[1], b + 12);
                          EXPECT_DOUBLE_EQ(t.learning_rate_output._buffer[1], b + 13);
                          ASSERT_EQ(t.drive_state._length, 2u);
                          EXPECT_EQ(t.drive_state._buffer[1], trocar_v1_DRIVE_ENABLED);
                          // The instrument side, per joint, with where it came from.
                          ASSERT_EQ(t.link_position._length, 2u);
                          ASSERT_EQ(t.link_source._length, 2u);
                          ASSERT_EQ(t.max_abs_output_weight._length, 2u);
                          EXPECT_DOUBLE_EQ(t.link_position._buffer[0], 41 + 14);
                          EXPECT_DOUBLE_EQ(t.link_position._buffer[1], b + 14);
                          EXPECT_EQ(t.link_source._buffer[0], 1);  // measured
                          EXPECT_EQ(t.link_source._buffer[1], 2);  // estimated
                          EXPECT_DOUBLE_EQ(t.max_abs_output_weight._buffer[1], b + 15);
                        }),
            1);
}

TEST_F(RoundTripTest, TickPublisherSkipsDecimatedAndMalformedRecords) {
  TickPublisherOptions options;
  options.decimation = 10;
  TickPublisher publisher(writer_side_, arm_, {"j10", "j11"}, options);
  rt::SpscRing<tick::TickRecord> ring(32);
  for (std::uint64_t tick = 0; tick < 20; ++tick) ASSERT_TRUE(ring.try_push(example_record(tick)));
  tick::TickRecord bad = example_record(30);
  bad.joint_count = 3;
  ASSERT_TRUE(ring.try_push(bad));
  EXPECT_EQ(publisher.drain(ring), 21u);
  EXPECT_EQ(publisher.published(), 2u);  // ticks 0 and 10
  EXPECT_EQ(publisher.malformed(), 1u);
  EXPECT_THROW(TickPublisher(writer_side_, arm_, {"j10", ""}), std::invalid_argument);
}

}  // namespace
}  // namespace trocar::dds
