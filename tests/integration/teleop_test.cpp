// The test console (trocarctl servo) against a real trocard over DDS on loopback.
#include "trocar/ctl/teleop.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "harness.hpp"
#include "trocar/ctl/client.hpp"
#include "trocar/dds/convert.hpp"
#include "trocar/dds/endpoint.hpp"
#include "trocar/dds/qos.hpp"

namespace trocar::integration {
namespace {

// The daemon's stream deadline (its default) and control period of the sim config: the hold must
// begin within deadline + 1 period of the last sample.
// The streaming tests' daemon runs a stream deadline of 150 ms (Harness::stream_config: far above
// a busy machine's stalls of this ordinary console process), 150 periods at 1 kHz.
constexpr double kStreamDeadlineS = 0.15;
constexpr double kDeadlinePeriods = 150.0;
// The test's bound on the link-side RMS error of joints 10-11 to the synthetic hand, the delay
// removed: 2.5× the issue's 2e-4 rad benchmark figure, as a loaded machine's late ticks add error.
constexpr double kLinkRmsBound = 5e-4;

std::optional<double> number_after(const std::string& text, const std::string& pattern) {
  std::smatch m;
  if (!std::regex_search(text, m, std::regex(pattern))) return std::nullopt;
  return std::stod(m[1]);
}

// A stand-in for the daemon's reader of servo_jp: what run_servo really writes, seen from a
// second participant (every sample kept).
TEST(ConsoleTest, StreamsTheHandFromTheRestingSetpointWithIncreasingNumbersAndLeavesDropsOut) {
  assert_loopback_only();
  Harness h(60);
  const std::string arm = arm_for();
  auto d = h.start_daemon(
      arm, {"--dds-reliable-telemetry", "--config", h.stream_config(kStreamDeadlineS)});
  ASSERT_EQ(h.ctl(arm, {"enable"}).code, 0);

  // The same config as the client's (a domain has one config per process).
  dds::Participant stand_in(
      dds::ParticipantOptions{static_cast<dds_domainid_t>(h.domain()), kLoopbackConfig});
  dds::Topic<dds::JointServoSample> topic(stand_in);
  dds::Qos q = dds::servo_qos(arm);
  q.keep_all();
  dds::Reader<dds::JointServoSample> reader(stand_in, topic, q);

  ctl::ClientOptions co;
  co.arm = arm;
  co.domain = h.domain();
  co.config = kLoopbackConfig;
  co.timeout_s = 20.0;
  ctl::Client c(co);
  const auto setpoint = c.latest_setpoint(10.0);
  ASSERT_TRUE(setpoint.has_value());

  ctl::ServoOptions o;
  o.schedule.rate_hz = 500;
  o.schedule.duration_s = 1.0;
  o.schedule.jitter_s = 1e-3;
  o.schedule.drop = 0.05;
  o.console_id = "it-console";
  o.after_s = 0.05;
  const ctl::ServoResult r =
      ctl::run_servo(c, o, [](const std::vector<std::string>&, const std::vector<double>& origin) {
        return std::make_unique<ctl::SyntheticHand>(ctl::HandConfig{}, origin);
      });
  std::printf("%s", ctl::format_servo_result(r).c_str());
  EXPECT_EQ(r.planned, 501u);
  EXPECT_EQ(r.written + r.dropped, r.planned);
  EXPECT_GT(r.dropped, 10u);
  EXPECT_EQ(r.write_failures, 0u);

  std::vector<std::uint64_t> seqs;
  std::vector<std::int64_t> stamps;
  std::vector<double> first_position;
  bool all_well_formed = true;
  const std::int64_t end = now_ms() + 5000;
  while (seqs.size() < r.written && now_ms() < end) {
    (void)reader.take(
        [&](const dds::JointServoSample& s, const dds_sample_info_t&) {
          all_well_formed = all_well_formed && std::string(s.console_id) == "it-console" &&
                            std::string(s.arm_id) == arm &&
                            s.name._length == setpoint->names.size() &&
                            s.position._length == s.name._length &&
                            s.velocity._length == s.name._length && s.effort._length == 0;
          for (std::uint32_t j = 0; j < s.name._length && j < setpoint->names.size(); ++j) {
            all_well_formed = all_well_formed && setpoint->names[j] == s.name._buffer[j];
          }
          if (seqs.empty())
            first_position.assign(s.position._buffer, s.position._buffer + s.position._length);
          seqs.push_back(s.sequence_number);
          stamps.push_back(dds::to_ns(s.stamp));
        },
        1024);
    std::this_thread::sleep_for(5ms);
  }
  ASSERT_EQ(seqs.size(), r.written);
  EXPECT_TRUE(all_well_formed);
  EXPECT_EQ(seqs.front(), r.first_sequence);            // the clutch is never dropped
  EXPECT_GT(r.first_sequence, 1'700'000'000'000'000u);  // numbered from the clock
  for (std::size_t k = 1; k < seqs.size(); ++k) {
    ASSERT_GT(seqs[k], seqs[k - 1]) << k;
    EXPECT_GE(stamps[k], stamps[k - 1]) << k;
  }
  EXPECT_EQ(seqs.back() - seqs.front() + 1 - seqs.size(), r.dropped);  // the gaps are the drops
  // The clutch lands on the arm's resting setpoint exactly.
  ASSERT_EQ(first_position.size(), setpoint->position.size());
  for (std::size_t j = 0; j < first_position.size(); ++j) {
    EXPECT_EQ(first_position[j], setpoint->position[j]) << j;
  }
  stop_daemon(*d);
}

// trocarctl servo end to end: the daemon follows the synthetic hand, then holds.
TEST(TeleopTest, ServoStreamIsTrackedOnTheLinkSideAndTheArmHoldsWithinTheDeadlineAfterIt) {
  assert_loopback_only();
  Harness h(61);
  const std::string arm = arm_for();
  auto d = h.start_daemon(
      arm, {"--dds-reliable-telemetry", "--config", h.stream_config(kStreamDeadlineS)});
  const CtlRun r =
      h.ctl(arm, {"servo", "--enable", "--rate", "500", "--duration", "3"}, 20.0, 90000);
  std::printf("%s", r.output.c_str());
  ASSERT_EQ(r.code, 0) << r.output << "\n--- trocard:\n" << d->output();
  const auto sent = number_after(r.output, R"(samples: sent (\d+))");
  const auto accepted = number_after(r.output, R"(accepted (\d+), refused)");
  const auto refused = number_after(r.output, R"(refused (\d+), skipped)");
  const auto rms = number_after(r.output, R"(link RMS: ([0-9.eE+-]+) rad)");
  // In control cycles from the first tick that followed the last sample (the daemon had it then):
  // what the daemon does, without the transport's delay, which a loaded machine stretches.
  const auto hold =
      number_after(r.output, R"((\d+) ticks after the first tick that followed the last sample)");
  ASSERT_TRUE(sent && accepted && refused && rms && hold) << r.output;
  EXPECT_EQ(*sent, 1501);
  EXPECT_GE(*accepted, 0.95 * *sent) << r.output;
  EXPECT_EQ(*refused, 0) << r.output;
  EXPECT_LT(*rms, kLinkRmsBound) << r.output;
  EXPECT_LE(*hold, kDeadlinePeriods + 1.0) << r.output;
  // Not early: the deadline runs from the daemon's receipt of the last sample, a tick or two
  // before the first tick that followed it.
  EXPECT_GE(*hold, kDeadlinePeriods - 3.0) << "held before the deadline: " << r.output;
  stop_daemon(*d);
}

// One console, several streams: its numbers go on increasing across runs under the same id, a
// stream that ended lets the next one start (servo, then interpolate), and a move follows.
TEST(TeleopTest, AConsoleStreamsAgainUnderItsIdAfterItsStreamEndedAndThenMoves) {
  assert_loopback_only();
  Harness h(62);
  const std::string arm = arm_for();
  auto d = h.start_daemon(
      arm, {"--dds-reliable-telemetry", "--config", h.stream_config(kStreamDeadlineS)});
  const CtlRun first =
      h.ctl(arm, {"servo", "--enable", "--console-id", "surgeon", "--duration", "1"}, 20.0, 60000);
  ASSERT_EQ(first.code, 0) << first.output;
  const CtlRun second = h.ctl(
      arm,
      {"servo", "--interpolate", "--console-id", "surgeon", "--duration", "1", "--rate", "200"},
      20.0, 60000);
  std::printf("%s", second.output.c_str());
  ASSERT_EQ(second.code, 0) << second.output;
  EXPECT_NE(second.output.find("interpolate_jp stream of console surgeon"), std::string::npos);
  EXPECT_NE(second.output.find("refused 0,"), std::string::npos) << second.output;
  const CtlRun move = h.ctl(arm, {"move", "j10=0.05", "j11=-0.05"}, 20.0, 60000);
  std::printf("%s", move.output.c_str());
  EXPECT_EQ(move.code, 0) << move.output;
  EXPECT_TRUE(std::regex_search(move.output, std::regex(R"(move \S+: succeeded)"))) << move.output;
  stop_daemon(*d);
}

// A recorded hand: played from the clutch, the joint it does not name held.
TEST(TeleopTest, AHandFileIsStreamedFromTheSetpointAndAcceptedWhole) {
  assert_loopback_only();
  Harness h(63);
  const std::string arm = arm_for();
  auto d = h.start_daemon(
      arm, {"--dds-reliable-telemetry", "--config", h.stream_config(kStreamDeadlineS)});
  std::string csv = "# 1 Hz, 0.05 rad on joint_10\ntime,joint_10\n";
  for (int k = 0; k <= 100; ++k) {
    const double t = 0.01 * k;
    csv +=
        std::to_string(t) + "," + std::to_string(0.05 * std::sin(2 * std::numbers::pi * t)) + "\n";
  }
  const std::string file = h.write("hand.csv", csv);
  const CtlRun r = h.ctl(arm, {"servo", "--enable", "--file", file, "--rate", "500"}, 20.0, 60000);
  std::printf("%s", r.output.c_str());
  ASSERT_EQ(r.code, 0) << r.output;
  // The file's 1 s at 500 Hz, every sample accepted.
  EXPECT_NE(r.output.find("samples: sent 501,"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("accepted 501, refused 0"), std::string::npos) << r.output;
  stop_daemon(*d);
}

// Bad input never reaches the wire: exit 2 naming the file, line, column and value, or the option.
TEST(TeleopTest, BadHandFilesAndOptionsExitTwoNamingWhatAndWhy) {
  assert_loopback_only();
  Harness h(64);
  const std::string arm = arm_for();
  const std::string bad = h.write("bad.csv", "time,joint_10\n0,0\n0.002,abc\n");
  CtlRun r = h.ctl(arm, {"servo", "--file", bad});
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find(bad + ":3: column 'joint_10': 'abc' is not a number"), std::string::npos)
      << r.output;
  const std::string order = h.write("order.yaml",
                                    "joint_names: [joint_10]\nsamples:\n  - {time: 1, position: "
                                    "[0]}\n  - {time: 0.5, position: [0]}\n");
  r = h.ctl(arm, {"servo", "--file", order});
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("time: time 0.5 is not after the previous sample's 1"), std::string::npos)
      << r.output;
  r = h.ctl(arm, {"servo", "--drop", "0.9"});
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--drop: 0.9 must be in [0, 0.5]"), std::string::npos) << r.output;
  r = h.ctl(arm, {"servo", "--burst", "5x100"});
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--burst: '5x100' is not N@M"), std::string::npos) << r.output;
  r = h.ctl(arm, {"move", "j10=abc"});
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("move: 'j10=abc': 'abc' is not a finite number"), std::string::npos)
      << r.output;
}

}  // namespace
}  // namespace trocar::integration
