// Samples Cyclone cannot deserialize (an enum out of range) against a real trocard: they get no
// reply, ArmStatus counts them, the daemon's log names topic and writer, nothing else changes and
// the next valid command is answered as usual.
#include <dds/dds.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "harness.hpp"
#include "trocar/dds/convert.hpp"
#include "trocar/dds/endpoint.hpp"

// Exported by libddsc (dds/ddsi/ddsi_cdrstream.h, which needs Cyclone's internal headers).
extern "C" uint32_t dds_stream_countops(const uint32_t* ops, uint32_t nkeys,
                                        const dds_key_descriptor_t* keys);

namespace trocar::integration {
namespace {

// A copy of T's topic descriptor whose enum members accept any value. Cyclone's own writer
// refuses an out-of-range enum (dds_write fails), so this is how a buggy or hostile client is
// imitated: same type name and XTypes type information (the daemon's reader matches it), only
// the writer-side range check is gone, and the bytes on the wire carry the raw value.
template <dds::TopicType T>
class LaxTopic {
 public:
  LaxTopic(const dds::Participant& p, unsigned expected_enums) {
    const dds_topic_descriptor_t* d = dds::TopicTraits<T>::descriptor();
    ops_.assign(d->m_ops, d->m_ops + dds_stream_countops(d->m_ops, d->m_nkeys, d->m_keys));
    unsigned patched = 0;
    // Instruction words are the only ones with DDS_OP_ADR in the top byte (offsets, bounds and
    // jumps of these types are < 2^24); an enum member is [insn, offset, max].
    for (std::size_t i = 0; i + 2 < ops_.size(); ++i) {
      if (DDS_OP(ops_[i]) == DDS_OP_ADR && DDS_OP_TYPE(ops_[i]) == DDS_OP_VAL_ENU) {
        ops_[i + 2] = 0x7fffffffu;
        ++patched;
      }
    }
    EXPECT_EQ(patched, expected_enums) << d->m_typename;
    desc_.emplace(*d);
    desc_->m_ops = ops_.data();
    topic_ = dds_create_topic(p.get(), &*desc_, dds::TopicTraits<T>::kName, nullptr, nullptr);
    EXPECT_GT(topic_, 0) << dds_strretcode(topic_);
  }
  ~LaxTopic() {
    if (topic_ > 0) (void)dds_delete(topic_);
  }
  LaxTopic(const LaxTopic&) = delete;
  LaxTopic& operator=(const LaxTopic&) = delete;
  [[nodiscard]] dds_entity_t get() const { return topic_; }

 private:
  std::vector<std::uint32_t> ops_;
  std::optional<dds_topic_descriptor_t> desc_;  // its const members allow no assignment
  dds_entity_t topic_ = 0;
};

// Stores a value the enum does not have (what a client built against another IDL could send).
template <class Enum>
void set_raw_enum(Enum& field, std::uint32_t value) {
  static_assert(sizeof(Enum) == sizeof value);
  std::memcpy(&field, &value, sizeof value);
}

template <std::size_t N>
void set_text(char (&field)[N], const std::string& text) {
  ASSERT_LT(text.size(), N);
  std::memcpy(field, text.c_str(), text.size() + 1);
}

bool wait_matched(dds_entity_t writer, std::int64_t timeout_ms) {
  const std::int64_t end = now_ms() + timeout_ms;
  while (now_ms() < end) {
    dds_publication_matched_status_t s{};
    (void)dds_get_publication_matched_status(writer, &s);
    if (s.current_count > 0) return true;
    std::this_thread::sleep_for(5ms);
  }
  return false;
}

// A writer's GUID as Cyclone's log prints it (PGUIDFMT: four 32-bit words in hexadecimal).
std::string guid_text(dds_entity_t entity) {
  dds_guid_t g{};
  EXPECT_EQ(dds_get_guid(entity, &g), DDS_RETCODE_OK);
  std::string out;
  for (int w = 0; w < 4; ++w) {
    std::uint32_t v = 0;
    for (int b = 0; b < 4; ++b) v = (v << 8) | g.v[4 * w + b];
    char buf[12];
    std::snprintf(buf, sizeof buf, "%s%x", w == 0 ? "" : ":", v);
    out += buf;
  }
  return out;
}

// Every counter but ticks (which moves with time), with the names for a readable failure.
std::vector<std::pair<std::string, std::uint64_t>> counters_but_ticks(
    const trocar_v1_ArmCounters& c) {
  return {{"trajectories_received", c.trajectories_received},
          {"trajectories_rejected", c.trajectories_rejected},
          {"trajectories_succeeded", c.trajectories_succeeded},
          {"trajectories_aborted", c.trajectories_aborted},
          {"commands_received", c.commands_received},
          {"commands_rejected", c.commands_rejected},
          {"telemetry_dropped", c.telemetry_dropped},
          {"liveliness_lost", c.liveliness_lost},
          {"samples_malformed", c.samples_malformed}};
}

TEST(MalformedSampleTest, OutOfRangeEnumsGetNoReplyAreCountedAndLoggedAndTheNextCommandIsAnswered) {
  assert_loopback_only();
  Harness h(20);
  const std::string arm = arm_for();
  auto d = h.start_daemon(arm);

  dds::Participant p(
      dds::ParticipantOptions{static_cast<dds_domainid_t>(h.domain()), kLoopbackConfig});
  LaxTopic<dds::CommandSample> command_topic(p, 2);
  LaxTopic<dds::JointTrajectorySample> trajectory_topic(p, 1);
  const dds::Qos cq = dds::command_qos(arm, std::chrono::milliseconds(250));
  const dds::Qos tq = dds::trajectory_qos(arm, std::chrono::milliseconds(250));
  const dds_entity_t commands = dds_create_writer(p.get(), command_topic.get(), cq.get(), nullptr);
  const dds_entity_t trajectories =
      dds_create_writer(p.get(), trajectory_topic.get(), tq.get(), nullptr);
  ASSERT_GT(commands, 0);
  ASSERT_GT(trajectories, 0);
  dds::Topic<dds::CommandReplySample> reply_topic(p);
  dds::Reader<dds::CommandReplySample> replies(p, reply_topic, dds::reply_qos(arm));
  dds::Topic<dds::ArmStatusSample> status_topic(p);
  dds::Reader<dds::ArmStatusSample> statuses(p, status_topic, dds::arm_status_qos(arm));
  ASSERT_TRUE(wait_matched(commands, 10000));
  ASSERT_TRUE(wait_matched(trajectories, 10000));

  std::optional<dds::ArmState> status;
  auto poll_status = [&] {
    (void)statuses.take([&](const dds::ArmStatusSample& s, const dds_sample_info_t&) {
      auto r = dds::from_sample(s);
      if (r) status = r.value();
    });
  };
  auto wait_status = [&](auto pred, std::int64_t timeout_ms) {
    const std::int64_t end = now_ms() + timeout_ms;
    while (now_ms() < end) {
      poll_status();
      if (status && pred(*status)) return true;
      std::this_thread::sleep_for(10ms);
    }
    return false;
  };
  ASSERT_TRUE(wait_status([](const dds::ArmState&) { return true; }, 10000));
  const dds::ArmState before = *status;
  ASSERT_EQ(before.state, dds::SupervisorState::kDisabled);
  ASSERT_EQ(before.counters.samples_malformed, 0u);

  dds::Sample<dds::CommandSample> bad_kind;
  set_text(bad_kind->arm_id, arm);
  set_text(bad_kind->request_id, "bad-kind");
  set_raw_enum(bad_kind->kind, 7);
  bad_kind->mode = trocar_v1_MODE_PD;
  ASSERT_EQ(dds_write(commands, &*bad_kind), DDS_RETCODE_OK);
  dds::Sample<dds::CommandSample> bad_mode;
  set_text(bad_mode->arm_id, arm);
  set_text(bad_mode->request_id, "bad-mode");
  bad_mode->kind = trocar_v1_COMMAND_SET_MODE;
  set_raw_enum(bad_mode->mode, 99);
  ASSERT_EQ(dds_write(commands, &*bad_mode), DDS_RETCODE_OK);
  dds::Sample<dds::JointTrajectorySample> bad_start;
  set_text(bad_start->arm_id, arm);
  set_text(bad_start->trajectory_id, "bad-start");
  set_raw_enum(bad_start->start, 5);
  ASSERT_EQ(dds_write(trajectories, &*bad_start), DDS_RETCODE_OK);
  const std::int64_t written_ms = now_ms();

  // All three are counted, and nothing else moved.
  ASSERT_TRUE(
      wait_status([](const dds::ArmState& s) { return s.counters.samples_malformed >= 3; }, 10000))
      << "samples_malformed stayed at " << status->counters.samples_malformed << "\n--- trocard:\n"
      << d->output();
  // The figure of docs/SAFETY.md (not asserted: wall-clock on a shared machine).
  std::printf("samples_malformed = 3 in ArmStatus %lld ms after the last write\n",
              static_cast<long long>(now_ms() - written_ms));
  const dds::ArmState counted = *status;
  EXPECT_EQ(counted.counters.samples_malformed, 3u);
  EXPECT_EQ(counted.state, dds::SupervisorState::kDisabled);
  EXPECT_EQ(counted.mode, before.mode);
  EXPECT_TRUE(counted.faults.empty());
  auto expected = counters_but_ticks(before.counters);
  expected.back().second = 3;
  EXPECT_EQ(counters_but_ticks(counted.counters), expected);

  // The next valid command on the same writer is answered as usual.
  dds::Sample<dds::CommandSample> enable;
  set_text(enable->arm_id, arm);
  set_text(enable->request_id, "valid-enable");
  enable->kind = trocar_v1_COMMAND_ENABLE;
  enable->mode = trocar_v1_MODE_PD;
  ASSERT_EQ(dds_write(commands, &*enable), DDS_RETCODE_OK);
  std::set<std::string> replied;
  std::optional<dds::Reply> final_reply;
  const std::int64_t end = now_ms() + 10000;
  while (!final_reply && now_ms() < end) {
    (void)replies.take([&](const dds::CommandReplySample& x, const dds_sample_info_t&) {
      auto r = dds::from_sample(x);
      if (!r) return;
      replied.insert(r.value().id);
      if (r.value().id == "valid-enable" && r.value().outcome != dds::Outcome::kAccepted) {
        final_reply = r.value();
      }
    });
    std::this_thread::sleep_for(5ms);
  }
  ASSERT_TRUE(final_reply.has_value()) << d->output();
  EXPECT_EQ(final_reply->outcome, dds::Outcome::kSucceeded) << final_reply->reason_text;
  EXPECT_EQ(replied, std::set<std::string>{"valid-enable"});
  ASSERT_TRUE(wait_status(
      [](const dds::ArmState& s) { return s.state == dds::SupervisorState::kEnabled; }, 10000));
  EXPECT_EQ(status->counters.samples_malformed, 3u);
  EXPECT_EQ(status->counters.commands_received, before.counters.commands_received + 1);
  EXPECT_EQ(status->counters.commands_rejected, before.counters.commands_rejected);
  EXPECT_EQ(status->counters.trajectories_received, before.counters.trajectories_received);

  // trocarctl prints the counter; the daemon's log names topic, type and writer of each drop.
  const CtlRun st = h.ctl(arm, {"status", "--json"});
  EXPECT_EQ(st.code, 0) << st.output;
  EXPECT_NE(st.output.find("\"samples_malformed\":3"), std::string::npos) << st.output;
  const std::string log = d->output();
  for (const std::string& what :
       {"topic trocar/v1/command, type trocar::v1::Command, writer " + guid_text(commands) +
            ", sequence #1;",
        "topic trocar/v1/command, type trocar::v1::Command, writer " + guid_text(commands) +
            ", sequence #2;",
        "topic trocar/v1/joint_trajectory, type trocar::v1::JointTrajectory, writer " +
            guid_text(trajectories) + ", sequence #1;",
        std::string("(2 on this topic so far)")}) {
    EXPECT_NE(log.find(what), std::string::npos) << what << "\n--- trocard:\n" << log;
  }
  (void)dds_delete(commands);
  (void)dds_delete(trajectories);
  stop_daemon(*d);
}

}  // namespace
}  // namespace trocar::integration
