// Nothing silently lost between a client and trocard: every request of a burst gets exactly one
// reply, a reply reaches a client whose reader the daemon discovered late, and a live client is
// not declared lost while a killed one is. Real trocard, raw DDS clients built on trocar::dds (the
// QoS table every client uses), loopback only (harness.hpp).

#include <signal.h>

#include <map>
#include <set>

#include "harness.hpp"
#include "trocar/ctl/client.hpp"
#include "trocar/dds/convert.hpp"
#include "trocar/dds/endpoint.hpp"
#include "trocar/dds/qos.hpp"

namespace trocar::integration {
namespace {

/// A plain DDS client of one arm: a command writer and a reply reader, a trajectory writer and a
/// status reader, each created on demand.
class RawClient {
 public:
  /// @param config the Cyclone config (a path or inline XML; the project's loopback one by default)
  RawClient(int domain, std::string arm, const std::string& config = kLoopbackConfig)
      : arm_(std::move(arm)),
        participant_(dds::ParticipantOptions{static_cast<dds_domainid_t>(domain), config}),
        command_topic_(participant_),
        reply_topic_(participant_),
        trajectory_topic_(participant_),
        status_topic_(participant_) {}

  void make_command_writer() {
    command_writer_ = std::make_unique<dds::Writer<dds::CommandSample>>(
        participant_, command_topic_, dds::command_qos(arm_, 250ms));
  }
  void make_reply_reader() {
    reply_reader_ = std::make_unique<dds::Reader<dds::CommandReplySample>>(
        participant_, reply_topic_, dds::reply_qos(arm_));
  }
  void make_trajectory_writer() {
    trajectory_writer_ = std::make_unique<dds::Writer<dds::JointTrajectorySample>>(
        participant_, trajectory_topic_, dds::trajectory_qos(arm_, 250ms));
  }
  void make_status_reader() {
    status_reader_ = std::make_unique<dds::Reader<dds::TrajectoryStatusSample>>(
        participant_, status_topic_, dds::reply_qos(arm_));
  }

  template <class E>
  static bool wait_matched(const E& endpoint, std::int64_t timeout_ms) {
    const std::int64_t end = now_ms() + timeout_ms;
    while (now_ms() < end) {
      if constexpr (requires { endpoint.publication_matched(); }) {
        if (endpoint.publication_matched().current_count > 0) return true;
      } else {
        if (endpoint.subscription_matched().current_count > 0) return true;
      }
      std::this_thread::sleep_for(2ms);
    }
    return false;
  }

  dds_return_t command(const std::string& id, dds::CommandKind kind) {
    dds::CommandRequest req;
    req.request_id = id;
    req.kind = kind;
    dds::Sample<dds::CommandSample> s;
    dds::to_sample(arm_, req, *s);
    return command_writer_->write(*s);
  }

  dds_return_t trajectory(const std::string& id) {
    dds::TrajectoryRequest req;
    req.trajectory_id = id;
    trajectory::TrajectoryPoint p;
    p.positions = {0.05, 0.0};
    p.time_from_start = 1.0;
    req.trajectory.joint_names = {"joint_10", "joint_11"};
    req.trajectory.points.push_back(p);
    dds::Sample<dds::JointTrajectorySample> s;
    dds::to_sample(arm_, req, *s);
    return trajectory_writer_->write(*s);
  }

  /// Takes replies (CommandReply or TrajectoryStatus) into `got` (id → replies seen) until `want`
  /// ids have one or the time is up, then 200 ms more, so that a duplicate would show.
  template <class S>
  static void collect(dds::Reader<S>& reader, std::map<std::string, std::vector<dds::Reply>>& got,
                      std::size_t want, std::int64_t timeout_ms) {
    auto take = [&] {
      (void)reader.take(
          [&](const S& s, const dds_sample_info_t&) {
            auto r = dds::from_sample(s);
            if (r) got[r.value().id].push_back(r.value());
          },
          4096);
    };
    const std::int64_t end = now_ms() + timeout_ms;
    while (now_ms() < end && got.size() < want) {
      take();
      std::this_thread::sleep_for(1ms);
    }
    std::this_thread::sleep_for(200ms);
    take();
  }
  void collect_replies(std::map<std::string, std::vector<dds::Reply>>& got, std::size_t want,
                       std::int64_t timeout_ms) {
    collect(*reply_reader_, got, want, timeout_ms);
  }
  void collect_statuses(std::map<std::string, std::vector<dds::Reply>>& got, std::size_t want,
                        std::int64_t timeout_ms) {
    collect(*status_reader_, got, want, timeout_ms);
  }

  dds::Writer<dds::CommandSample>& command_writer() { return *command_writer_; }
  dds::Reader<dds::CommandReplySample>& reply_reader() { return *reply_reader_; }
  dds::Writer<dds::JointTrajectorySample>& trajectory_writer() { return *trajectory_writer_; }
  dds::Reader<dds::TrajectoryStatusSample>& status_reader() { return *status_reader_; }

 private:
  std::string arm_;
  dds::Participant participant_;
  dds::Topic<dds::CommandSample> command_topic_;
  dds::Topic<dds::CommandReplySample> reply_topic_;
  dds::Topic<dds::JointTrajectorySample> trajectory_topic_;
  dds::Topic<dds::TrajectoryStatusSample> status_topic_;
  std::unique_ptr<dds::Writer<dds::CommandSample>> command_writer_;
  std::unique_ptr<dds::Reader<dds::CommandReplySample>> reply_reader_;
  std::unique_ptr<dds::Writer<dds::JointTrajectorySample>> trajectory_writer_;
  std::unique_ptr<dds::Reader<dds::TrajectoryStatusSample>> status_reader_;
};

void stop(Process& d) {
  d.kill(SIGTERM);
  EXPECT_EQ(d.wait_exit(15000).value_or(-1), 0) << d.output();
}

/// The project's loopback config with the socket receive buffers cut to `bytes`: the kernel drops
/// the datagrams of a burst that do not fit, which reliable delivery must then retransmit.
std::string loopback_config_with_receive_buffer(int bytes) {
  std::string xml = read_file(kLoopbackConfig);
  xml = xml.substr(xml.find("<CycloneDDS"));
  const std::string internal =
      "<Internal><SocketReceiveBufferSize max=\"" + std::to_string(bytes) + "B\"/></Internal>";
  xml.insert(xml.find("</Domain>"), internal);
  return xml;
}

/// A counter of `trocarctl status --json` (-1 if absent).
long long counter(const std::string& json, const std::string& name) {
  const std::string key = "\"" + name + "\":";
  const auto k = json.find(key);
  return k == std::string::npos ? -1 : std::stoll(json.substr(k + key.size()));
}

/// Sends `count` holds (`prefix`-i), retrying each write that saw back-pressure, and collects
/// the replies. @return replies by id.
std::map<std::string, std::vector<dds::Reply>> burst_of_holds(RawClient& c,
                                                              const std::string& prefix, int count,
                                                              std::int64_t timeout_ms) {
  for (int i = 0; i < count; ++i) {
    dds_return_t rc = c.command(prefix + std::to_string(i), dds::CommandKind::kHold);
    while (rc == DDS_RETCODE_TIMEOUT)
      rc = c.command(prefix + std::to_string(i), dds::CommandKind::kHold);
    EXPECT_EQ(rc, DDS_RETCODE_OK) << "write " << i << ": " << dds::retcode_text(rc);
  }
  std::map<std::string, std::vector<dds::Reply>> got;
  c.collect_replies(got, static_cast<std::size_t>(count), timeout_ms);
  return got;
}

/// How many of `prefix`0..count-1 have no reply, and how many more than one.
std::pair<int, int> missing_and_duplicated(
    const std::map<std::string, std::vector<dds::Reply>>& got, const std::string& prefix,
    int count) {
  int missing = 0;
  int duplicated = 0;
  for (int i = 0; i < count; ++i) {
    const auto it = got.find(prefix + std::to_string(i));
    if (it == got.end()) {
      ++missing;
    } else if (it->second.size() != 1) {
      ++duplicated;
    }
  }
  return {missing, duplicated};
}

TEST(BurstTest, EveryCommandOfABurstGetsExactlyOneReplyAndAnEstopInItIsExecuted) {
  assert_loopback_only();
  Harness h(40);
  const std::string arm = arm_for();
  auto d = h.start_daemon(arm);
  ASSERT_EQ(h.ctl(arm, {"enable"}).code, 0);
  RawClient c(h.domain(), arm);
  c.make_command_writer();
  c.make_reply_reader();
  ASSERT_TRUE(RawClient::wait_matched(c.command_writer(), 10000));
  ASSERT_TRUE(RawClient::wait_matched(c.reply_reader(), 10000));
  // 2000 commands back to back, an e-stop in the middle: holds first (accepted while enabled),
  // then after the e-stop every command is refused in state estop. None may vanish.
  constexpr int kCount = 2000;
  constexpr int kEstopAt = 1000;
  int backpressure = 0;
  for (int i = 0; i < kCount; ++i) {
    const auto kind = i == kEstopAt ? dds::CommandKind::kEstop : dds::CommandKind::kHold;
    dds_return_t rc = c.command("burst-" + std::to_string(i), kind);
    while (rc == DDS_RETCODE_TIMEOUT) {  // back-pressure: the writer sees it and writes again
      ++backpressure;
      rc = c.command("burst-" + std::to_string(i), kind);
    }
    ASSERT_EQ(rc, DDS_RETCODE_OK) << "write " << i << ": " << dds::retcode_text(rc);
  }
  std::map<std::string, std::vector<dds::Reply>> got;
  c.collect_replies(got, kCount, 60000);
  int missing = 0;
  int duplicated = 0;
  for (int i = 0; i < kCount; ++i) {
    const auto it = got.find("burst-" + std::to_string(i));
    if (it == got.end()) {
      ++missing;
    } else if (it->second.size() != 1) {
      ++duplicated;
    }
  }
  EXPECT_EQ(missing, 0) << "commands without a reply (of " << kCount << ")";
  EXPECT_EQ(duplicated, 0) << "commands with more than one reply";
  EXPECT_EQ(got.size(), static_cast<std::size_t>(kCount)) << "replies to ids never sent";
  const auto e = got.find("burst-" + std::to_string(kEstopAt));
  ASSERT_NE(e, got.end());
  EXPECT_EQ(e->second.front().outcome, dds::Outcome::kSucceeded) << e->second.front().reason_text;
  // Everything written after the e-stop was judged after it.
  for (int i = kEstopAt + 1; i < kCount; ++i) {
    const auto it = got.find("burst-" + std::to_string(i));
    if (it == got.end()) continue;
    EXPECT_EQ(it->second.front().outcome, dds::Outcome::kRejected)
        << it->second.front().reason_text;
    if (it->second.front().outcome != dds::Outcome::kRejected) break;
  }
  EXPECT_EQ(h.state(arm), "estop");
  std::printf("burst: %d commands, %zu answered, %d writes saw back-pressure\n", kCount, got.size(),
              backpressure);
  stop(*d);
}

TEST(BurstTest, EveryReplyOfABurstReachesAClientWhoseSocketDropsDatagrams) {
  assert_loopback_only();
  Harness h(44);
  const std::string arm = arm_for();
  auto d = h.start_daemon(arm);
  ASSERT_EQ(h.ctl(arm, {"enable"}).code, 0);
  // A 4 KiB receive buffer holds a handful of replies: the rest of each burst of replies is
  // dropped by the kernel and must be retransmitted, so the daemon may not have discarded them.
  RawClient c(h.domain(), arm, loopback_config_with_receive_buffer(4096));
  c.make_command_writer();
  c.make_reply_reader();
  ASSERT_TRUE(RawClient::wait_matched(c.command_writer(), 10000));
  ASSERT_TRUE(RawClient::wait_matched(c.reply_reader(), 10000));
  constexpr int kCount = 1000;
  const auto got = burst_of_holds(c, "drop-", kCount, 60000);
  const auto [missing, duplicated] = missing_and_duplicated(got, "drop-", kCount);
  EXPECT_EQ(missing, 0) << "commands without a reply (of " << kCount << ")";
  EXPECT_EQ(duplicated, 0) << "commands with more than one reply";
  EXPECT_EQ(got.size(), static_cast<std::size_t>(kCount)) << "replies to ids never sent";
  std::string json;
  (void)h.state(arm, &json);
  EXPECT_EQ(counter(json, "replies_unacknowledged"), 0) << json;
  EXPECT_EQ(counter(json, "replies_failed"), 0) << json;
  std::printf("burst to a 4 KiB socket: %d commands, %zu answered\n", kCount, got.size());
  stop(*d);
}

TEST(StalledReaderTest, AReaderThatAcknowledgesNothingDoesNotHoldTheRepliesOfOthers) {
  assert_loopback_only();
  Harness h(45);
  const std::string arm = arm_for();
  auto d = h.start_daemon(arm);
  ASSERT_EQ(h.ctl(arm, {"enable"}).code, 0);
  // Another client's reply reader, matched, then frozen: it acknowledges nothing from now on
  // (its participant's lease, 10 s, has not run out when the burst below is over).
  Process frozen({TROCAR_IT_REPLY_READER, std::to_string(h.domain()), arm, kLoopbackConfig},
                 h.dir() + "/reply-reader.log");
  ASSERT_TRUE(wait_output(frozen, "ready", 20000)) << frozen.output();
  std::this_thread::sleep_for(300ms);  // the daemon's writer has matched it too
  frozen.kill(SIGSTOP);
  RawClient c(h.domain(), arm);
  c.make_command_writer();
  c.make_reply_reader();
  ASSERT_TRUE(RawClient::wait_matched(c.command_writer(), 10000));
  ASSERT_TRUE(RawClient::wait_matched(c.reply_reader(), 10000));
  constexpr int kCount = 300;
  const std::int64_t t0 = now_ms();
  const auto got = burst_of_holds(c, "live-", kCount, 8000);
  const std::int64_t took_ms = now_ms() - t0;
  const auto [missing, duplicated] = missing_and_duplicated(got, "live-", kCount);
  EXPECT_EQ(missing, 0) << "the live client's commands without a reply (of " << kCount << ")";
  EXPECT_EQ(duplicated, 0);
  std::string json;
  (void)h.state(arm, &json);
  // The replies written while the frozen reader acknowledged nothing are counted.
  EXPECT_GT(counter(json, "replies_unacknowledged"), 0) << json;
  EXPECT_EQ(counter(json, "replies_failed"), 0) << json;
  std::printf(
      "live client beside a frozen reader: %d commands answered in %lld ms; %lld replies "
      "counted unacknowledged\n",
      kCount, static_cast<long long>(took_ms), counter(json, "replies_unacknowledged"));
  frozen.kill(SIGKILL);
  stop(*d);
}

TEST(BurstTest, EveryTrajectoryOfABurstGetsAStatus) {
  assert_loopback_only();
  Harness h(41);
  const std::string arm = arm_for();
  auto d = h.start_daemon(arm);
  RawClient c(h.domain(), arm);
  c.make_trajectory_writer();
  c.make_status_reader();
  ASSERT_TRUE(RawClient::wait_matched(c.trajectory_writer(), 10000));
  ASSERT_TRUE(RawClient::wait_matched(c.status_reader(), 10000));
  // The arm is disabled: every trajectory is refused, and each refusal must arrive.
  constexpr int kCount = 64;
  for (int i = 0; i < kCount; ++i) {
    dds_return_t rc = c.trajectory("traj-" + std::to_string(i));
    while (rc == DDS_RETCODE_TIMEOUT) rc = c.trajectory("traj-" + std::to_string(i));
    ASSERT_EQ(rc, DDS_RETCODE_OK) << dds::retcode_text(rc);
  }
  std::map<std::string, std::vector<dds::Reply>> got;
  c.collect_statuses(got, kCount, 30000);
  EXPECT_EQ(got.size(), static_cast<std::size_t>(kCount));
  for (const auto& [id, replies] : got) {
    ASSERT_EQ(replies.size(), 1u) << id;
    EXPECT_EQ(replies.front().outcome, dds::Outcome::kRejected) << replies.front().reason_text;
  }
  stop(*d);
}

TEST(DiscoveryTest, ReplyReachesAReaderTheDaemonDiscoversAfterItTookTheRequest) {
  assert_loopback_only();
  Harness h(42);
  const std::string arm = arm_for();
  auto d = h.start_daemon(arm);
  // The client writes before it even has a reply reader: the daemon takes and judges the
  // requests at once, while no reader of this client exists to receive the answers.
  RawClient c(h.domain(), arm);
  c.make_command_writer();
  c.make_trajectory_writer();
  ASSERT_TRUE(RawClient::wait_matched(c.command_writer(), 10000));
  ASSERT_TRUE(RawClient::wait_matched(c.trajectory_writer(), 10000));
  ASSERT_EQ(c.command("early-cmd", dds::CommandKind::kDisable), DDS_RETCODE_OK);
  ASSERT_EQ(c.trajectory("early-traj"), DDS_RETCODE_OK);
  std::this_thread::sleep_for(500ms);  // the daemon has long answered by now
  c.make_reply_reader();
  c.make_status_reader();
  std::map<std::string, std::vector<dds::Reply>> replies;
  std::map<std::string, std::vector<dds::Reply>> statuses;
  c.collect_replies(replies, 1, 10000);
  c.collect_statuses(statuses, 1, 10000);
  ASSERT_EQ(replies.count("early-cmd"), 1u) << "the reply written before discovery was lost";
  EXPECT_EQ(replies["early-cmd"].size(), 1u);
  EXPECT_EQ(replies["early-cmd"].front().outcome, dds::Outcome::kRejected);
  EXPECT_NE(replies["early-cmd"].front().reason_text.find("already_disabled"), std::string::npos)
      << replies["early-cmd"].front().reason_text;
  ASSERT_EQ(statuses.count("early-traj"), 1u) << "the status written before discovery was lost";
  EXPECT_EQ(statuses["early-traj"].front().outcome, dds::Outcome::kRejected);
  stop(*d);
}

TEST(DiscoveryTest, CtlWaitsForTheDaemonNotForARecordersReaderAndAnUnrelatedReplyWriter) {
  // A recorder takes the arm's commands too, and another participant writes replies: matched
  // counts alone would let trocarctl write its request at once, to the recorder only, and the
  // request would never be answered. It must wait for the daemon itself.
  assert_loopback_only();
  Harness h(46);
  const std::string arm = arm_for();
  dds::Participant listener(
      dds::ParticipantOptions{static_cast<dds_domainid_t>(h.domain()), kLoopbackConfig});
  const dds::Topic<dds::CommandSample> command_topic(listener);
  dds::Reader<dds::CommandSample> recorder(listener, command_topic, dds::reply_qos(arm));
  dds::Participant answerer(
      dds::ParticipantOptions{static_cast<dds_domainid_t>(h.domain()), kLoopbackConfig});
  const dds::Topic<dds::CommandReplySample> reply_topic(answerer);
  const dds::Writer<dds::CommandReplySample> replies(answerer, reply_topic,
                                                     dds::reply_writer_qos(arm));
  std::size_t taken = 0;
  const auto take = [&] {
    (void)recorder.take([&](const dds::CommandSample&, const dds_sample_info_t&) { ++taken; });
  };

  auto enable = h.ctl_background(arm, {"enable"}, 30.0);
  ASSERT_TRUE(RawClient::wait_matched(recorder, 10000)) << enable->output();
  ASSERT_TRUE(RawClient::wait_matched(replies, 10000)) << enable->output();
  std::this_thread::sleep_for(1000ms);  // both matched long ago: a count-only wait has written
  take();
  EXPECT_EQ(taken, 0u) << "trocarctl wrote its request with no daemon to answer it";
  ASSERT_TRUE(enable->running()) << enable->output();

  auto d = h.start_daemon(arm);
  const auto code = enable->wait_exit(30000);
  ASSERT_TRUE(code.has_value()) << enable->output();
  EXPECT_EQ(*code, 0) << enable->output();
  take();
  EXPECT_EQ(taken, 1u) << "the recorder sees the one request the daemon answered";
  stop(*d);
}

TEST(ClientLostTest, LiveClientIsNotDeclaredLostWhileAKilledOneIsWithinItsLease) {
  assert_loopback_only();
  Harness h(43);
  const std::string arm = arm_for();
  auto d = h.start_daemon(arm);
  ASSERT_EQ(h.ctl(arm, {"enable"}).code, 0);
  ctl::ClientOptions co;
  co.arm = arm;
  co.domain = h.domain();
  co.config = kLoopbackConfig;
  ctl::Client observer(co);
  observer.wait_matched_trajectories();
  // Rounds: a live client sends a long trajectory and stays, is never declared lost; another is
  // killed mid-trajectory and is declared lost within its lease (0.25 s) plus the service cycle.
  constexpr int kRounds = 3;
  for (int round = 0; round < kRounds; ++round) {
    auto live = h.ctl_background(arm,
                                 {"send", "--reference", "sine", "--amplitude", "0.05", "--period",
                                  "4", "--duration", "3", "--smoothed", "--wait"},
                                 20.0);
    ASSERT_TRUE(wait_output(*live, ": accepted", 10000)) << live->output();
    const std::string live_id = trajectory_id_of(live->output());
    // The live client runs to the end: its final status must be succeeded, never 106.
    ASSERT_TRUE(live->wait_exit(30000).has_value());
    EXPECT_NE(live->output().find("succeeded"), std::string::npos) << live->output();
    EXPECT_EQ(live->output().find("publisher_lost"), std::string::npos) << live->output();

    auto doomed = h.ctl_background(arm,
                                   {"send", "--reference", "sine", "--amplitude", "0.05",
                                    "--period", "4", "--duration", "10", "--smoothed", "--wait"},
                                   20.0);
    ASSERT_TRUE(wait_output(*doomed, ": accepted", 10000)) << doomed->output();
    const std::string doomed_id = trajectory_id_of(doomed->output());
    ASSERT_TRUE(h.wait_state(arm, "tracking", 5000));
    const std::int64_t killed_at = now_ms();
    doomed->kill(SIGKILL);
    ASSERT_TRUE(doomed->wait_exit(5000).has_value());
    std::optional<dds::Reply> lost;
    for (auto r = observer.next_status(doomed_id, 5.0); r;
         r = observer.next_status(doomed_id, 5.0)) {
      if (r->reason_code == 106) {
        lost = r;
        break;
      }
    }
    ASSERT_TRUE(lost.has_value()) << "round " << round
                                  << ": the killed client was not declared lost";
    const std::int64_t after_ms = now_ms() - killed_at;
    std::printf("round %d: killed client declared lost %lld ms after SIGKILL\n", round,
                static_cast<long long>(after_ms));
    ASSERT_TRUE(h.wait_state(arm, "holding", 4000));
  }
  std::string json;
  (void)h.state(arm, &json);
  EXPECT_NE(json.find("\"liveliness_lost\":" + std::to_string(kRounds)), std::string::npos) << json;
  stop(*d);
}

}  // namespace
}  // namespace trocar::integration
