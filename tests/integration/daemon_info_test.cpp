// What trocard says it runs (DaemonInfo) and what it has learned (WeightsDigest), and the
// reliable set points, on the real daemon over loopback DDS.
#include <gtest/gtest.h>

#include <algorithm>
#include <set>
#include <vector>

#include "harness.hpp"
#include "trocar/app/daemon_config.hpp"
#include "trocar/bridge/dds_bridge.hpp"
#include "trocar/control/weights_digest.hpp"
#include "trocar/control/weights_io.hpp"
#include "trocar/dds/endpoint.hpp"
#include "trocar/dds/qos.hpp"

namespace trocar::integration {
namespace {

// The shipped sim config (adaptive, learning) with a state directory, written to the scratch
// directory; a comment line makes its bytes differ from the built-in default's.
std::string config_with_state(const Harness& h, const std::string& state) {
  std::string yaml = read_file(TROCAR_IT_SIM_CONFIG);
  const std::string key = "state_directory: \"\"";
  EXPECT_NE(yaml.find(key), std::string::npos);
  yaml.replace(yaml.find(key), key.size(), "state_directory: \"" + state + "\"");
  return h.write("trocard-info.yaml", "# daemon_info_test\n" + yaml);
}

// A reader's participant on the harness's domain (loopback only).
dds::Participant participant(const Harness& h) {
  return dds::Participant(
      dds::ParticipantOptions{static_cast<dds_domainid_t>(h.domain()), kLoopbackConfig});
}

template <class T, class Fn>
bool take_until(dds::Reader<T>& r, std::int64_t timeout_ms, Fn&& done) {
  const std::int64_t end = now_ms() + timeout_ms;
  while (now_ms() < end) {
    bool finished = false;
    (void)r.take([&](const T& s, const dds_sample_info_t&) { finished = done(s) || finished; },
                 256);
    if (finished) return true;
    std::this_thread::sleep_for(5ms);
  }
  return false;
}

struct Digest {
  std::uint64_t tick = 0;
  std::uint64_t hash = 0;
  std::uint32_t count = 0;
  bool final_digest = false;
};

TEST(DaemonInfoTest, ALateReaderGetsTheConfigFileAsReadTheOverridesAndTheStartingWeights) {
  assert_loopback_only();
  Harness h(80);
  const std::string arm = arm_for();
  const std::string config = config_with_state(h, h.dir() + "/state");
  auto d = h.start_daemon(arm, {"--config", config});
  // Joins after the daemon wrote it (start_daemon waited for its status): transient-local.
  dds::Participant p = participant(h);
  dds::Topic<dds::DaemonInfoSample> topic(p);
  EXPECT_STREQ(dds::TopicTraits<dds::DaemonInfoSample>::kName, "trocar/v1/daemon_info");
  dds::Reader<dds::DaemonInfoSample> reader(p, topic, dds::arm_status_qos(arm));
  std::string yaml, source, overrides, plant_source, plant_yaml, status, version;
  std::uint64_t hash_start = 0;
  std::uint32_t count = 0, interface_version = 0;
  std::int64_t stamp_s = 0;
  ASSERT_TRUE(take_until(reader, 10000,
                         [&](const dds::DaemonInfoSample& s) {
                           yaml = s.config_yaml;
                           source = s.config_source;
                           overrides = s.overrides;
                           plant_source = s.plant_source;
                           plant_yaml = s.plant_yaml;
                           status = s.weights_status;
                           version = s.version;
                           hash_start = s.weights_hash_start;
                           count = s.weight_count;
                           interface_version = s.interface_version;
                           stamp_s = s.stamp.sec;
                           return std::string(s.arm_id) == arm;
                         }))
      << "no DaemonInfo for a late reader\n--- trocard:\n"
      << d->output();
  EXPECT_EQ(yaml, read_file(config));
  EXPECT_EQ(source, config);
  EXPECT_EQ(overrides, "arm_id: " + arm + "\ndds.domain_id: " + std::to_string(h.domain()));
  EXPECT_EQ(plant_source, "<built-in default arm>");
  EXPECT_EQ(plant_yaml, "");
  EXPECT_EQ(status.rfind("starting fresh: no learned weights at ", 0), 0u) << status;
  EXPECT_EQ(version, app::version());
  EXPECT_EQ(interface_version, dds::kInterfaceVersion);
  EXPECT_NE(hash_start, 0u);
  EXPECT_NE(hash_start, control::kFnv1a64Offset);  // the digest of no weights at all
  EXPECT_EQ(count, 2u * (4 * 10 + 10 + 10));       // joints 10 and 11, 10 hidden units each
  EXPECT_GT(stamp_s, 1'600'000'000);               // CLOCK_REALTIME
  // The fresh weights are the configured seeds': the digest the daemon started from is the one
  // a controller of the same config has before it ran.
  const control::Controller fresh(app::load_daemon_config(config).controller);
  EXPECT_EQ(hash_start, control::weights_digest(fresh));
  stop_daemon(*d);
}

TEST(DaemonInfoTest, AConfigTooLongForTheSampleIsRefusedAtStartNamingTheFileAndItsLength) {
  assert_loopback_only();
  Harness h(81);
  std::string yaml = read_file(TROCAR_IT_SIM_CONFIG);
  yaml += "# " + std::string(dds::kMaxConfigTextLength, 'x') + "\n";
  const std::string config = h.write("trocard-long.yaml", yaml);
  Process d({kTrocard, "--config", config, "--arm-id", arm_for(), "--dds-domain",
             std::to_string(h.domain())},
            h.dir() + "/trocard-long.log");
  ASSERT_EQ(d.wait_exit(20000), std::optional<int>(2)) << d.output();
  EXPECT_NE(d.output().find("the text of '" + config + "') is " + std::to_string(yaml.size()) +
                            " bytes, longer than the 65536"),
            std::string::npos)
      << d.output();
}

TEST(WeightsDigestTest, ArrivesEachStatusPeriodChangesWhileLearningAndTheFinalOneIsTheSavedFile) {
  assert_loopback_only();
  Harness h(82);
  const std::string arm = arm_for();
  const std::string state = h.dir() + "/state";
  const std::string config = config_with_state(h, state);
  auto d = h.start_daemon(arm, {"--config", config});
  dds::Participant p = participant(h);
  dds::Topic<dds::WeightsDigestSample> topic(p);
  EXPECT_STREQ(dds::TopicTraits<dds::WeightsDigestSample>::kName, "trocar/v1/weights_digest");
  dds::Qos q = dds::arm_status_qos(arm);
  q.keep_last(4096);  // the reader keeps every digest it was sent
  dds::Reader<dds::WeightsDigestSample> reader(p, topic, q);
  std::vector<Digest> digests;
  auto collect = [&](const dds::WeightsDigestSample& s) {
    digests.push_back({s.tick, s.hash, s.weight_count, s.final_digest});
    return s.final_digest;
  };
  ASSERT_EQ(h.ctl(arm, {"enable"}).code, 0);
  const CtlRun r = h.ctl(arm,
                         {"send", "--reference", "sine", "--amplitude", "0.2", "--period", "1",
                          "--duration", "3", "--smoothed", "--wait"},
                         5.0, 30000);
  ASSERT_EQ(r.code, 0) << r.output;
  (void)take_until(reader, 300, collect);
  const std::size_t periodic = digests.size();
  d->kill(SIGTERM);
  ASSERT_TRUE(take_until(reader, 15000, collect)) << "no final digest\n--- trocard:\n"
                                                  << d->output();
  const auto code = d->wait_exit(15000);
  ASSERT_EQ(code, std::optional<int>(0)) << d->output();

  // Periodic ones: one per status period of 100 ticks (fewer ticks in a window whose periods
  // an overrun skipped), ticks increasing; ≥ 3 s of tracking gives ≥ 30 of them. The reader
  // joined after the daemon started, so it may or may not have the one of tick 0.
  ASSERT_GE(periodic, 30u);
  std::set<std::uint64_t> hashes;
  std::uint64_t sum_steps = 0;
  for (std::size_t i = 0; i < periodic; ++i) {
    const Digest& g = digests[i];
    EXPECT_FALSE(g.final_digest) << "digest " << i;
    EXPECT_EQ(g.count, 120u) << "digest " << i;
    hashes.insert(g.hash);
    if (i == 0) continue;
    EXPECT_GT(g.tick, digests[i - 1].tick) << "digest " << i;
    // The first window starts at tick 1, so from the digest the loop started with (tick 0,
    // when this reader joined within its first window) to the next is 101 ticks.
    EXPECT_LE(g.tick - digests[i - 1].tick, digests[i - 1].tick == 0 ? 101u : 100u)
        << "digest " << i;
    sum_steps += g.tick - digests[i - 1].tick;
  }
  EXPECT_GE(sum_steps / (periodic - 1), 50u) << "digests far more often than once per period";
  // The adaptive law learns while it tracks: most windows end with other weights.
  EXPECT_GE(hashes.size(), 25u);
  // The final one: after every periodic one, and the weights the daemon saved.
  const Digest& last = digests.back();
  ASSERT_TRUE(last.final_digest);
  EXPECT_GE(last.tick, digests[periodic - 1].tick);
  EXPECT_EQ(last.count, 120u);
  control::Controller saved(app::load_daemon_config(config).controller);
  control::load_arm_file(saved, state + "/" + arm + ".weights");
  EXPECT_EQ(last.hash, control::weights_digest(saved));
  EXPECT_NE(last.hash, control::weights_digest(
                           control::Controller(app::load_daemon_config(config).controller)))
      << "the saved weights are the fresh ones: nothing was learned";
}

TEST(ReliableSetpointTest, EveryTickArrivesOnceAndInOrderOverSeconds) {
  assert_loopback_only();
  Harness h(83);
  const std::string arm = arm_for();
  auto d = h.start_daemon(arm, {"--dds-reliable-telemetry"});
  dds::Participant p = participant(h);
  dds::Topic<dds::JointSetpointSample> topic(p, bridge::kReliableSetpointTopic);
  dds::Qos q = dds::stream_qos(arm);
  q.reliable().keep_last(8192);
  dds::Reader<dds::JointSetpointSample> reader(p, topic, q);
  std::vector<std::uint64_t> ticks;
  std::uint32_t joints = 0;
  const std::int64_t matched_by = now_ms() + 10000;
  while (reader.subscription_matched().current_count == 0 && now_ms() < matched_by) {
    std::this_thread::sleep_for(5ms);
  }
  ASSERT_GT(reader.subscription_matched().current_count, 0u) << "the reliable set points' writer";
  ASSERT_EQ(h.ctl(arm, {"enable"}).code, 0);
  const CtlRun r = h.ctl(arm,
                         {"send", "--reference", "sine", "--amplitude", "0.2", "--period", "1",
                          "--duration", "3", "--wait"},
                         5.0, 30000);
  ASSERT_EQ(r.code, 0) << r.output;
  (void)take_until(reader, 300, [&](const dds::JointSetpointSample& s) {
    ticks.push_back(s.tick);
    joints = s.position._length;
    return false;
  });
  stop_daemon(*d);
  // ≥ 3 s of tracking at 1 kHz, every tick once, none missing (the tick number counts the ticks
  // the loop ran, so overruns leave no gap).
  ASSERT_GE(ticks.size(), 3000u);
  EXPECT_EQ(joints, 2u);
  std::size_t gaps = 0;
  for (std::size_t i = 1; i < ticks.size(); ++i) {
    if (ticks[i] != ticks[i - 1] + 1) {
      if (gaps++ < 5) ADD_FAILURE() << "tick " << ticks[i - 1] << " then " << ticks[i];
    }
  }
  EXPECT_EQ(gaps, 0u) << "of " << ticks.size() << " set points";
}

}  // namespace
}  // namespace trocar::integration
