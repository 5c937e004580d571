// The QoS behaviour the interface relies on, through real Cyclone DDS on loopback.

#include <gtest/gtest.h>

#include <atomic>
#include <optional>
#include <thread>
#include <vector>

#include "dds_test_support.hpp"
#include "trocar/dds/convert.hpp"
#include "trocar/dds/tick_publisher.hpp"

namespace trocar::dds {
namespace {

using namespace testing;

class QosTest : public ::testing::Test {
 protected:
  QosTest()
      : arm_(test_arm_id()),
        daemon_(test_participant_options()),
        client_(test_participant_options()) {}

  std::string arm_;
  Participant daemon_;
  Participant client_;
};

TEST_F(QosTest, LateJoiningArmStatusReaderGetsTheLastSampleAtOnce) {
  Topic<ArmStatusSample> topic(daemon_);
  Writer<ArmStatusSample> writer(daemon_, topic, arm_status_qos(arm_));
  Sample<ArmStatusSample> sample;
  ArmState state;
  for (SupervisorState s :
       {SupervisorState::kDisabled, SupervisorState::kEnabled, SupervisorState::kTracking}) {
    state.state = s;
    to_sample(arm_, state, *sample);
    ASSERT_EQ(writer.write(*sample), DDS_RETCODE_OK);
  }

  // Joins after every write: transient-local keep-last 1 hands it the current state only.
  Topic<ArmStatusSample> late_topic(client_);
  Reader<ArmStatusSample> late(client_, late_topic, arm_status_qos(arm_));
  std::optional<SupervisorState> seen;
  ASSERT_EQ(take_within(late,
                        [&](const ArmStatusSample& s, const dds_sample_info_t&) {
                          const Result<ArmState> r = from_sample(s);
                          ASSERT_TRUE(r.ok()) << r.rejection().text;
                          seen = r.value().state;
                        }),
            1)
      << "the late reader got no ArmStatus within 5 s";
  EXPECT_EQ(seen, SupervisorState::kTracking);
  std::this_thread::sleep_for(100ms);
  EXPECT_EQ(late.take([](const ArmStatusSample&, const dds_sample_info_t&) {}), 0)
      << "keep-last 1: older states must not be replayed";
}

TEST_F(QosTest, LateJoiningReaderGetsTheLastKeptSamplesOfATransientLocalWriterInOrder) {
  // What the reliable recording streams rely on (bridge::kReliableTelemetryDepth): the writer
  // keeps its last `kept` samples, not Cyclone's default of one, for a reader that matches
  // after they were written.
  constexpr int kKept = 64;
  constexpr int kWritten = 40;
  Topic<ArmStatusSample> topic(daemon_);
  Qos offered = arm_status_qos(arm_);
  offered.keep_last(kKept).transient_local(kKept);
  Writer<ArmStatusSample> writer(daemon_, topic, offered);
  Sample<ArmStatusSample> sample;
  ArmState state;
  for (int i = 1; i <= kWritten; ++i) {
    state.overruns = static_cast<std::uint64_t>(i);
    to_sample(arm_, state, *sample);
    ASSERT_EQ(writer.write(*sample), DDS_RETCODE_OK);
  }

  Topic<ArmStatusSample> late_topic(client_);
  Qos requested = arm_status_qos(arm_);
  requested.keep_last(kKept);
  Reader<ArmStatusSample> late(client_, late_topic, requested);
  std::vector<std::uint64_t> seen;
  take_within(
      late,
      [&](const ArmStatusSample& s, const dds_sample_info_t&) {
        seen.push_back(s.timing.overruns);
      },
      kWritten);
  std::vector<std::uint64_t> want;
  for (int i = 1; i <= kWritten; ++i) want.push_back(static_cast<std::uint64_t>(i));
  EXPECT_EQ(seen, want) << "the late reader must get every kept sample, oldest first";
}

TEST_F(QosTest, ArmStatusReaderOfAnotherArmSeesNothing) {
  Topic<ArmStatusSample> topic(daemon_);
  Writer<ArmStatusSample> writer(daemon_, topic, arm_status_qos(arm_));
  Sample<ArmStatusSample> sample;
  to_sample(arm_, ArmState{}, *sample);
  ASSERT_EQ(writer.write(*sample), DDS_RETCODE_OK);

  Topic<ArmStatusSample> other_topic(client_);
  Reader<ArmStatusSample> other(client_, other_topic, arm_status_qos(arm_ + "-other"));
  Reader<ArmStatusSample> mine(client_, other_topic, arm_status_qos(arm_));
  ASSERT_EQ(take_within(mine, [](const ArmStatusSample&, const dds_sample_info_t&) {}), 1);
  EXPECT_EQ(other.take([](const ArmStatusSample&, const dds_sample_info_t&) {}), 0);
  EXPECT_EQ(other.subscription_matched().current_count, 0u) << "partitions must keep arms apart";
}

TEST_F(QosTest, CommandsOfAnotherArmNeverReachTheDaemon) {
  Topic<CommandSample> dt(daemon_);
  Reader<CommandSample> daemon_reader(daemon_, dt, command_qos(arm_));
  Topic<CommandSample> ct(client_);
  Writer<CommandSample> other_arm(client_, ct, command_qos(arm_ + "-b"));
  Writer<CommandSample> this_arm(client_, ct, command_qos(arm_));
  ASSERT_TRUE(wait_for_readers(this_arm));
  Sample<CommandSample> cmd;
  to_sample(arm_ + "-b", CommandRequest{"c/1", CommandKind::kEnable, control::ControlMode::kPd},
            *cmd);
  ASSERT_EQ(other_arm.write(*cmd), DDS_RETCODE_OK);
  to_sample(arm_, CommandRequest{"c/2", CommandKind::kEnable, control::ControlMode::kPd}, *cmd);
  ASSERT_EQ(this_arm.write(*cmd), DDS_RETCODE_OK);
  std::vector<std::string> ids;
  take_within(daemon_reader, [&](const CommandSample& s, const dds_sample_info_t&) {
    ids.emplace_back(s.request_id);
  });
  std::this_thread::sleep_for(100ms);
  daemon_reader.take(
      [&](const CommandSample& s, const dds_sample_info_t&) { ids.emplace_back(s.request_id); });
  EXPECT_EQ(ids, std::vector<std::string>{"c/2"});
}

TEST_F(QosTest, BestEffortTelemetryReaderReceivesTheStream) {
  TickPublisher publisher(daemon_, arm_, {"j10"});
  Topic<JointTelemetrySample> topic(client_);
  Reader<JointTelemetrySample> reader(client_, topic, stream_qos(arm_, 1s));
  ASSERT_TRUE(wait_for_readers(publisher.telemetry_writer()));
  std::atomic<bool> stop{false};
  std::thread writer([&] {
    tick::TickRecord r;
    r.joint_count = 1;
    while (!stop.load()) {
      ++r.tick;
      (void)publisher.publish(r);
      std::this_thread::sleep_for(1ms);
    }
  });
  std::uint64_t last = 0;
  const int seen = take_within(
      reader,
      [&](const JointTelemetrySample& t, const dds_sample_info_t&) {
        EXPECT_GT(t.tick, last) << "keep-last 1 best-effort still delivers in order";
        last = t.tick;
      },
      50);
  stop = true;
  writer.join();
  EXPECT_GE(seen, 50) << "fewer than 50 telemetry samples within 5 s";
}

TEST_F(QosTest, ReliableRecorderCannotMatchTheBestEffortStream) {
  // Requested reliable > offered best-effort: DDS refuses the match (a reliable recorder needs a
  // reliable writer of its own; see idl/README.md).
  TickPublisher publisher(daemon_, arm_, {"j10"});
  Topic<JointTelemetrySample> topic(client_);
  Qos reliable = stream_qos(arm_);
  reliable.reliable();
  Reader<JointTelemetrySample> reader(client_, topic, reliable);
  std::this_thread::sleep_for(200ms);
  EXPECT_EQ(publisher.telemetry_writer().publication_matched().current_count, 0u);
  dds_requested_incompatible_qos_status_t s{};
  ASSERT_EQ(dds_get_requested_incompatible_qos_status(reader.get(), &s), DDS_RETCODE_OK);
  EXPECT_GE(s.total_count, 1u);
  EXPECT_EQ(s.last_policy_id, DDS_RELIABILITY_QOS_POLICY_ID);
}

TEST_F(QosTest, DeadlineMissedFiresWhenTheTelemetryWriterGoesSilent) {
  TickPublisherOptions options;
  options.deadline = 50ms;
  TickPublisher publisher(daemon_, arm_, {"j10"}, options);
  Topic<JointTelemetrySample> topic(client_);
  Reader<JointTelemetrySample> reader(client_, topic, stream_qos(arm_, 200ms));
  reader.set_status_mask(DDS_REQUESTED_DEADLINE_MISSED_STATUS);
  WaitSet waitset(client_);
  waitset.attach(reader.get(), 1);
  ASSERT_TRUE(wait_for_readers(publisher.telemetry_writer()));

  tick::TickRecord r;
  r.joint_count = 1;
  for (int i = 0; i < 20; ++i) {  // 20 ms of a live stream: no deadline missed yet
    ++r.tick;
    ASSERT_EQ(publisher.publish(r), DDS_RETCODE_OK);
    std::this_thread::sleep_for(1ms);
  }
  EXPECT_EQ(reader.requested_deadline_missed().total_count, 0u);

  // Silence: the reader's 200 ms deadline must fire (within a bounded wait).
  const auto silent_since = std::chrono::steady_clock::now();
  bool fired = false;
  while (!fired && std::chrono::steady_clock::now() - silent_since < 3s) {
    for (dds_attach_t token : waitset.wait(500ms)) fired = fired || token == 1;
  }
  ASSERT_TRUE(fired) << "no requested-deadline-missed within 3 s of silence";
  const auto after = std::chrono::steady_clock::now() - silent_since;
  EXPECT_GE(after, 150ms);
  const dds_requested_deadline_missed_status_t s = reader.requested_deadline_missed();
  EXPECT_GE(s.total_count, 1u);
}

TEST_F(QosTest, LivelinessChangesWhenTheTrajectoryWritersParticipantIsDeleted) {
  Topic<JointTrajectorySample> dt(daemon_);
  Reader<JointTrajectorySample> reader(daemon_, dt, trajectory_qos(arm_));
  reader.set_status_mask(DDS_LIVELINESS_CHANGED_STATUS);
  WaitSet waitset(daemon_);
  waitset.attach(reader.get(), 7);
  {
    Participant client(test_participant_options());
    Topic<JointTrajectorySample> ct(client);
    Writer<JointTrajectorySample> writer(client, ct, trajectory_qos(arm_, 500ms));
    ASSERT_TRUE(wait_until([&] { return reader.liveliness_changed().alive_count == 1; }))
        << "the trajectory writer never became alive";
  }  // the client's participant is deleted here, its writer with it
  bool changed = false;
  const auto end = std::chrono::steady_clock::now() + 3s;
  dds_liveliness_changed_status_t s{};
  while (std::chrono::steady_clock::now() < end) {
    for (dds_attach_t token : waitset.wait(500ms)) changed = changed || token == 7;
    s = reader.liveliness_changed();
    if (s.alive_count == 0) break;
  }
  EXPECT_TRUE(changed) << "no liveliness-changed status woke the waitset";
  EXPECT_EQ(s.alive_count, 0u) << "the deleted writer still counts as alive after 3 s";
}

TEST_F(QosTest, WriterWithShorterLeaseMatchesTheDaemonsRequestedLease) {
  // Offered lease must be <= requested: a client with a 500 ms lease matches a daemon asking 1 s,
  // one with 2 s does not.
  Topic<JointTrajectorySample> dt(daemon_);
  Reader<JointTrajectorySample> reader(daemon_, dt, trajectory_qos(arm_, 1s));
  Topic<JointTrajectorySample> ct(client_);
  Writer<JointTrajectorySample> good(client_, ct, trajectory_qos(arm_, 500ms));
  Writer<JointTrajectorySample> lax(client_, ct, trajectory_qos(arm_, 2s));
  ASSERT_TRUE(wait_for_readers(good));
  std::this_thread::sleep_for(100ms);
  EXPECT_EQ(lax.publication_matched().current_count, 0u);
}

TEST_F(QosTest, WaitSetWakesOnDataAndOnTheGuard) {
  Topic<CommandSample> dt(daemon_);
  Reader<CommandSample> reader(daemon_, dt, command_qos(arm_));
  WaitSet waitset(daemon_);
  waitset.attach_data(reader.get(), 3);
  EXPECT_TRUE(waitset.wait(20ms).empty());

  Topic<CommandSample> ct(client_);
  Writer<CommandSample> writer(client_, ct, command_qos(arm_));
  ASSERT_TRUE(wait_for_readers(writer));
  Sample<CommandSample> cmd;
  to_sample(arm_, CommandRequest{"c/1", CommandKind::kHold, control::ControlMode::kPd}, *cmd);
  ASSERT_EQ(writer.write(*cmd), DDS_RETCODE_OK);
  const auto woke = waitset.wait(5s);
  ASSERT_EQ(woke.size(), 1u);
  EXPECT_EQ(woke[0], 3);
  EXPECT_EQ(reader.take([](const CommandSample&, const dds_sample_info_t&) {}), 1);

  std::thread waker([&] {
    std::this_thread::sleep_for(20ms);
    waitset.wake();
  });
  const auto guard = waitset.wait(5s);
  waker.join();
  ASSERT_EQ(guard.size(), 1u);
  EXPECT_EQ(guard[0], WaitSet::kWakeToken);
  waitset.clear_wake();
  EXPECT_TRUE(waitset.wait(10ms).empty());
}

}  // namespace
}  // namespace trocar::dds
