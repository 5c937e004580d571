// JointTelemetry is @appendable: fields added at the end within v1 must not cut off clients or
// daemons built before them. Against a peer process built from the type as v1 first shipped it
// (tests/dds/v1_before_link), both ways: an old writer's sample reaches a current reader with the
// new sequences empty, and a current writer's sample reaches an old reader, its new fields ignored.

#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <future>
#include <string>

#include "dds_test_support.hpp"
#include "trocar/dds/tick_publisher.hpp"

extern char** environ;

namespace trocar::dds {
namespace {

using namespace testing;
using namespace std::chrono_literals;

// The peer's QoS: reliable, keep-last 16, the arm's partition.
Qos peer_qos(const std::string& arm) {
  Qos q;
  q.reliable(1s).keep_last(16).partition(arm);
  return q;
}

std::string peer_command(const char* mode, const std::string& arm) {
  return std::string(TROCAR_DDS_OLD_LAYOUT_PEER) + " " + mode + " " +
         std::to_string(test_domain_id()) + " " + loopback_config() + " " + arm;
}

TEST(OldLayoutTest, AnOldWritersTelemetryArrivesWithTheInstrumentFieldsEmpty) {
  const std::string arm = test_arm_id();
  Participant p(test_participant_options());
  Topic<JointTelemetrySample> topic(p);
  Reader<JointTelemetrySample> reader(p, topic, peer_qos(arm));

  std::string path = TROCAR_DDS_OLD_LAYOUT_PEER;
  const std::string domain = std::to_string(test_domain_id());
  const std::string config = loopback_config();
  char mode[] = "write";
  char* argv[] = {path.data(),
                  mode,
                  const_cast<char*>(domain.c_str()),
                  const_cast<char*>(config.c_str()),
                  const_cast<char*>(arm.c_str()),
                  nullptr};
  pid_t pid = -1;
  ASSERT_EQ(posix_spawn(&pid, path.c_str(), nullptr, nullptr, argv, environ), 0) << path;
  int seen = take_within(
      reader,
      [&](const JointTelemetrySample& t, const dds_sample_info_t&) {
        EXPECT_EQ(t.tick, 7u);
        ASSERT_EQ(t.position._length, 2u);
        EXPECT_DOUBLE_EQ(t.position._buffer[1], 2.5);
        EXPECT_STREQ(t.name._buffer[0], "j10");
        // Not in the old type: absent, so empty (link side unknown), never garbage.
        EXPECT_EQ(t.link_position._length, 0u);
        EXPECT_EQ(t.link_source._length, 0u);
        EXPECT_EQ(t.max_abs_output_weight._length, 0u);
      },
      1, 10s);
  ::kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  EXPECT_EQ(seen, 1) << "no sample from the old-layout writer within 10 s";
}

TEST(OldLayoutTest, AnOldReaderTakesTheCurrentTelemetryAndIgnoresTheAppendedFields) {
  const std::string arm = test_arm_id();
  Participant p(test_participant_options());
  Topic<JointTelemetrySample> topic(p);
  Writer<JointTelemetrySample> writer(p, topic, peer_qos(arm));
  Sample<JointTelemetrySample> s;
  ASSERT_TRUE(set_string(s->arm_id, arm));
  resize_sequence(s->name, 2);
  ASSERT_TRUE(set_string(s->name._buffer[0], "j10"));
  ASSERT_TRUE(set_string(s->name._buffer[1], "j11"));
  for (auto* seq :
       {&s->position, &s->velocity, &s->effort, &s->position_error, &s->velocity_error,
        &s->pd_torque, &s->nn_torque, &s->learning_rate_input, &s->learning_rate_feedback,
        &s->learning_rate_output, &s->link_position, &s->max_abs_output_weight}) {
    resize_sequence(*seq, 2);
  }
  resize_sequence(s->drive_state, 2);
  resize_sequence(s->link_source, 2);
  tick::TickRecord rec;
  rec.tick = 9;
  rec.joint_count = 2;
  rec.joints[0].position = 0.25;
  rec.joints[1].position = -0.75;
  rec.joints[1].link_source = tick::LinkSource::kMeasured;
  rec.joints[1].link_position = -0.7501;
  rec.joints[1].max_abs_output_weight = 0.5;
  fill_telemetry(rec, 0, *s);

  FILE* out = popen(peer_command("read", arm).c_str(), "r");
  ASSERT_NE(out, nullptr);
  // Keep writing until the peer has taken one (it exits then) or 10 s passed.
  auto line = std::async(std::launch::async, [out] {
    char buf[256] = {};
    const bool got = std::fgets(buf, sizeof buf, out) != nullptr;
    const int rc = pclose(out);
    return std::make_pair(got ? std::string(buf) : std::string(), rc);
  });
  const auto give_up = std::chrono::steady_clock::now() + 12s;
  while (line.wait_for(20ms) != std::future_status::ready &&
         std::chrono::steady_clock::now() < give_up) {
    (void)writer.write(*s);
  }
  ASSERT_EQ(line.wait_for(5s), std::future_status::ready) << "the old-layout reader hangs";
  const auto [text, rc] = line.get();
  EXPECT_EQ(rc, 0) << "the old-layout reader took no sample within 10 s";
  EXPECT_EQ(text, "tick 9 position 0.25 -0.75\n");
}

}  // namespace
}  // namespace trocar::dds
