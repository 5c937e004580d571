// A surgeon's console streaming to a real trocard over real DDS (loopback, harness.hpp): servo
// tracked and held when the stream stops; every unsafe or malformed sample refused with its
// reason while the stream goes on; one console owns the stream; stream → trajectory → move →
// stream without a step; a console killed mid-stream makes the arm hold. The console is a plain
// DDS client on trocar::dds (the QoS table every client uses).

#include <signal.h>
#include <time.h>

#include <cmath>
#include <limits>
#include <set>

#include "harness.hpp"
#include "trocar/bridge/dds_bridge.hpp"
#include "trocar/dds/convert.hpp"
#include "trocar/dds/endpoint.hpp"
#include "trocar/dds/qos.hpp"

namespace trocar::integration {
namespace {

constexpr double kPeriodS = 0.001;
// The daemon's stream deadline here (Harness::stream_config): far above a busy machine's
// scheduling stalls of this test's console, an ordinary process; the shipped 20 ms is tested in
// simulated time (stream_loop_test) and measured by trocar-dds-bench --teleop.
constexpr double kDeadlineS = 0.15;
const std::vector<std::string> kJoints = {"joint_10", "joint_11"};

std::int64_t realtime_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// The hand: from the set point, a smooth motion that starts at rest.
double hand(double origin, double t, double sign) {
  return origin + sign * 0.04 * std::pow(1.0 - std::cos(2.0 * M_PI * 0.8 * t), 2);
}

/// A console of one arm: servo/interpolate/move writers, StreamStatus, TrajectoryStatus,
/// setpoint and (reliable) telemetry readers.
class Console {
 public:
  Console(int domain, std::string arm, std::string id)
      : arm_(std::move(arm)),
        id_(std::move(id)),
        participant_(dds::ParticipantOptions{static_cast<dds_domainid_t>(domain), kLoopbackConfig}),
        servo_topic_(participant_),
        status_topic_(participant_),
        setpoint_topic_(participant_),
        telemetry_topic_(participant_, bridge::kReliableTelemetryTopic),
        move_topic_(participant_),
        trajectory_topic_(participant_),
        outcome_topic_(participant_),
        servo_(participant_, servo_topic_, dds::servo_qos(arm_, 250ms)),
        status_(participant_, status_topic_, dds::stream_status_qos(arm_)),
        setpoint_(participant_, setpoint_topic_, dds::stream_qos(arm_)),
        telemetry_(participant_, telemetry_topic_,
                   std::move(dds::stream_qos(arm_).reliable().keep_last(8192))),
        move_(participant_, move_topic_, dds::trajectory_qos(arm_, 250ms)),
        trajectory_(participant_, trajectory_topic_, dds::trajectory_qos(arm_, 250ms)),
        outcomes_(participant_, outcome_topic_, dds::reply_qos(arm_)) {}

  /// Waits until the daemon's ends have matched this console's (bounded).
  bool wait_matched(std::int64_t timeout_ms = 10000) {
    const std::int64_t end = now_ms() + timeout_ms;
    while (now_ms() < end) {
      if (servo_.publication_matched().current_count > 0 &&
          status_.subscription_matched().current_count > 0 &&
          telemetry_.subscription_matched().current_count > 0 &&
          move_.publication_matched().current_count > 0 &&
          trajectory_.publication_matched().current_count > 0 &&
          outcomes_.subscription_matched().current_count > 0) {
        return true;
      }
      std::this_thread::sleep_for(5ms);
    }
    return false;
  }

  /// The set point the daemon published last (waits for one).
  std::vector<double> setpoint() {
    const std::int64_t end = now_ms() + 5000;
    std::vector<double> p;
    while (p.empty() && now_ms() < end) {
      (void)setpoint_.take(
          [&](const dds::JointSetpointSample& s, const dds_sample_info_t&) {
            p.assign(s.position._buffer, s.position._buffer + s.position._length);
          },
          64);
      if (p.empty()) std::this_thread::sleep_for(2ms);
    }
    return p;
  }

  /// Writes one sample of positions `p` (the arm's joints in kJoints order unless `names`).
  dds_return_t send(std::uint64_t seq, const std::vector<double>& p,
                    stream::StreamKind kind = stream::StreamKind::kServo,
                    std::int64_t stamp_realtime_ns = 0, std::vector<std::string> names = kJoints) {
    stream::StreamInput in;
    in.console_id = id_;
    in.sequence = seq;
    in.names = std::move(names);
    in.position = p;
    dds::Sample<dds::JointServoSample> s;
    dds::to_sample(arm_, in, stamp_realtime_ns != 0 ? stamp_realtime_ns : realtime_ns(), *s);
    if (kind == stream::StreamKind::kServo) return servo_.write(*s);
    if (!interpolate_) {
      interpolate_topic_ =
          std::make_unique<dds::Topic<dds::JointServoSample>>(participant_, dds::kInterpolateTopic);
      interpolate_ = std::make_unique<dds::Writer<dds::JointServoSample>>(
          participant_, *interpolate_topic_, dds::servo_qos(arm_, 250ms));
      std::this_thread::sleep_for(200ms);  // discovery
    }
    return interpolate_->write(*s);
  }

  /// Starts a stream as a console should: samples at `origin` (the set point), at rest, at 1 kHz
  /// until the daemon reports this console's stream active, numbering from `first_seq`; returns
  /// the next sequence number. The daemon's reader may match this writer after this writer
  /// matched it (discovery is not symmetric) and a volatile reader does not get what was sent
  /// before: a hand that moved at once would then begin, for the daemon, mid-motion and away
  /// from the set point (refused: capture). Fails the test after `timeout_ms`.
  std::uint64_t start_stream(const std::vector<double>& origin, std::uint64_t first_seq,
                             std::int64_t timeout_ms = 3000) {
    const std::int64_t end = now_ms() + timeout_ms;
    std::uint64_t seq = first_seq;
    for (;;) {
      EXPECT_GE(send(seq++, origin), 0);
      primed_ = seq - first_seq;
      if (primed_ % 5 == 0) {
        for (const dds::StreamState& st : statuses()) {
          if (st.active && st.owner == id_ && st.applied_sequence >= first_seq) return seq;
        }
      }
      if (now_ms() >= end) {
        ADD_FAILURE() << id_ << ": the daemon did not take up the stream within " << timeout_ms
                      << " ms of samples at the set point";
        return seq;
      }
      std::this_thread::sleep_for(1ms);
    }
  }

  /// Streams the hand from `origin` at 1 kHz for `seconds`, numbering from `first_seq`; returns
  /// the next sequence number. Paced by absolute sleeps (each sample stamped when sent).
  /// `t0_ns` (CLOCK_REALTIME): the hand's time 0; 0 = now (a chunk that continues an earlier
  /// one passes that one's t0, so the motion goes on without a step).
  std::uint64_t stream_hand(const std::vector<double>& origin, double seconds,
                            std::uint64_t first_seq, std::int64_t t0_ns = 0) {
    timespec next{};
    clock_gettime(CLOCK_MONOTONIC, &next);
    const auto n = static_cast<std::uint64_t>(std::llround(seconds / kPeriodS));
    const std::int64_t t0 = t0_ns != 0 ? t0_ns : realtime_ns();
    max_send_gap_ns_ = 0;
    std::int64_t last_send = 0;
    for (std::uint64_t k = 0; k < n; ++k) {
      const std::int64_t now = realtime_ns();
      if (last_send != 0) max_send_gap_ns_ = std::max(max_send_gap_ns_, now - last_send);
      longest_send_gap_ns_ = std::max(longest_send_gap_ns_, max_send_gap_ns_);
      last_send = now;
      const double t = static_cast<double>(now - t0) * 1e-9;
      EXPECT_GE(send(first_seq + k, {hand(origin[0], t, 1.0), hand(origin[1], t, -1.0)},
                     stream::StreamKind::kServo, now),
                0);
      next.tv_nsec += 1'000'000;
      if (next.tv_nsec >= 1'000'000'000) {
        next.tv_nsec -= 1'000'000'000;
        ++next.tv_sec;
      }
      while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr) == EINTR) {
      }
    }
    const double t_end = static_cast<double>(realtime_ns() - t0) * 1e-9;
    last_origin_ = {hand(origin[0], t_end, 1.0), hand(origin[1], t_end, -1.0)};
    return first_seq + n;
  }

  /// Every StreamStatus received so far (kept in order).
  const std::vector<dds::StreamState>& statuses() {
    (void)status_.take(
        [&](const dds::StreamStatusSample& s, const dds_sample_info_t&) {
          auto r = dds::from_sample(s);
          EXPECT_TRUE(r.ok()) << r.rejection().text;
          if (r) statuses_.push_back(r.value());
        },
        4096);
    return statuses_;
  }
  /// What statuses() has collected, without taking more.
  [[nodiscard]] const std::vector<dds::StreamState>& statuses_so_far() const { return statuses_; }
  /// The last StreamStatus after waiting `ms` for the daemon to report.
  /// The newest StreamStatus once it counts at least `received` samples and no stream is active
  /// (the stream's end was published), or the newest one after `timeout_ms`: waits for what
  /// the daemon says, not for a fixed time.
  dds::StreamState settled(std::uint64_t received, std::int64_t timeout_ms) {
    const std::int64_t end = now_ms() + timeout_ms;
    for (;;) {
      const auto& s = statuses();
      if (!s.empty() && s.back().received >= received && !s.back().active) return s.back();
      if (now_ms() >= end) return s.empty() ? dds::StreamState{} : s.back();
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
  dds::StreamState latest(std::int64_t ms = 300) {
    std::this_thread::sleep_for(std::chrono::milliseconds(ms));
    const auto& s = statuses();
    return s.empty() ? dds::StreamState{} : s.back();
  }

  /// Every TrajectoryStatus so far.
  const std::vector<dds::Reply>& outcomes() {
    (void)outcomes_.take(
        [&](const dds::TrajectoryStatusSample& s, const dds_sample_info_t&) {
          auto r = dds::from_sample(s);
          if (r) replies_.push_back(r.value());
        },
        4096);
    return replies_;
  }
  /// Waits for the final outcome of `id` (not ACCEPTED).
  std::optional<dds::Reply> final_outcome(const std::string& id, std::int64_t timeout_ms) {
    const std::int64_t end = now_ms() + timeout_ms;
    while (now_ms() < end) {
      for (const dds::Reply& r : outcomes()) {
        if (r.id == id && r.outcome != dds::Outcome::kAccepted) return r;
      }
      std::this_thread::sleep_for(10ms);
    }
    return std::nullopt;
  }

  dds_return_t move(const std::string& id, const std::vector<double>& goal) {
    dds::MoveRequest req;
    req.move_id = id;
    req.goal.joint_names = kJoints;
    req.goal.positions = goal;
    dds::Sample<dds::JointMoveSample> s;
    dds::to_sample(arm_, req, *s);
    return move_.write(*s);
  }
  dds_return_t trajectory(const std::string& id, const std::vector<double>& goal, double t) {
    dds::TrajectoryRequest req;
    req.trajectory_id = id;
    req.trajectory.joint_names = kJoints;
    trajectory::TrajectoryPoint p;
    p.positions = goal;
    p.time_from_start = t;
    req.trajectory.points.push_back(p);
    dds::Sample<dds::JointTrajectorySample> s;
    dds::to_sample(arm_, req, *s);
    return trajectory_.write(*s);
  }

  /// The telemetry received so far: per tick, θd and θ̇d of each joint and the followed sample.
  struct Tick {
    std::uint64_t tick = 0;
    double desired[2] = {0, 0};
    double desired_velocity[2] = {0, 0};
    std::uint64_t stream_sequence = 0;
  };
  std::vector<Tick>& ticks() {
    (void)telemetry_.take(
        [&](const dds::JointTelemetrySample& s, const dds_sample_info_t&) {
          Tick t;
          t.tick = s.tick;
          for (std::uint32_t j = 0; j < 2 && j < s.position._length; ++j) {
            t.desired[j] = s.position._buffer[j] + s.position_error._buffer[j];
            t.desired_velocity[j] = s.velocity._buffer[j] + s.velocity_error._buffer[j];
          }
          t.stream_sequence = s.stream_sequence_number;
          ticks_.push_back(t);
        },
        8192);
    return ticks_;
  }

  [[nodiscard]] const std::vector<double>& last_origin() const { return last_origin_; }
  /// The longest time between two samples of the last stream_hand() [s]: this process's own
  /// scheduling stalls (an ordinary process on a busy machine).
  [[nodiscard]] double max_send_gap_s() const {
    return static_cast<double>(max_send_gap_ns_) * 1e-9;
  }
  /// Samples the last start_stream() sent at the set point.
  [[nodiscard]] std::uint64_t primed() const { return primed_; }
  /// The same over every stream_hand() so far.
  [[nodiscard]] double longest_send_gap_s() const {
    return static_cast<double>(longest_send_gap_ns_) * 1e-9;
  }

 private:
  std::string arm_;
  std::string id_;
  dds::Participant participant_;
  dds::Topic<dds::JointServoSample> servo_topic_;
  dds::Topic<dds::StreamStatusSample> status_topic_;
  dds::Topic<dds::JointSetpointSample> setpoint_topic_;
  dds::Topic<dds::JointTelemetrySample> telemetry_topic_;
  dds::Topic<dds::JointMoveSample> move_topic_;
  dds::Topic<dds::JointTrajectorySample> trajectory_topic_;
  dds::Topic<dds::TrajectoryStatusSample> outcome_topic_;
  dds::Writer<dds::JointServoSample> servo_;
  dds::Reader<dds::StreamStatusSample> status_;
  dds::Reader<dds::JointSetpointSample> setpoint_;
  dds::Reader<dds::JointTelemetrySample> telemetry_;
  dds::Writer<dds::JointMoveSample> move_;
  dds::Writer<dds::JointTrajectorySample> trajectory_;
  dds::Reader<dds::TrajectoryStatusSample> outcomes_;
  std::unique_ptr<dds::Topic<dds::JointServoSample>> interpolate_topic_;
  std::unique_ptr<dds::Writer<dds::JointServoSample>> interpolate_;
  std::vector<dds::StreamState> statuses_;
  std::vector<dds::Reply> replies_;
  std::vector<Tick> ticks_;
  std::vector<double> last_origin_;
  std::int64_t max_send_gap_ns_ = 0;
  std::int64_t longest_send_gap_ns_ = 0;
  std::uint64_t primed_ = 0;
};

// Why a stream that should have run as one ended early (st.started counts the daemon's streams):
// if the console sent every sample within the deadline of the one before, the daemon took them
// later than that (its DDS intake is an ordinary thread, here beside whatever loads the machine)
// and held the arm, rightly. The test then cannot judge what it checks, and says so.
// What the daemon told console `c` so far, in order, each reason once.
std::string reasons(const Console& c) {
  std::string text;
  std::set<std::uint16_t> said;
  for (const dds::StreamState& x : c.statuses_so_far()) {
    if (x.reason_code != 0 && said.insert(x.reason_code).second) {
      text += "[" + std::to_string(x.reason_code) + "] " + x.reason_text + "; ";
    }
  }
  return text;
}

std::string why_the_stream_ended(const dds::StreamState& st, const Console& c, double deadline_s) {
  std::string text = "the daemon started " + std::to_string(st.started) +
                     " streams and held at the deadline " + std::to_string(st.deadline_holds) +
                     " times; what it reported, in order (each reason once): " + reasons(c);
  if (c.longest_send_gap_s() < deadline_s) {
    text += "The console sent every sample within " + std::to_string(c.longest_send_gap_s() * 1e3) +
            " ms of the one before (deadline " + std::to_string(deadline_s * 1e3) +
            " ms), so the daemon received them late: this machine was too busy to judge the "
            "stream";
  } else {
    text += "The console itself stalled " + std::to_string(c.longest_send_gap_s() * 1e3) +
            " ms between two samples, past the deadline: this machine was too busy to judge the "
            "stream";
  }
  return text;
}

/// An enabled daemon (with the reliable telemetry) and a matched console.
struct StreamSetup {
  explicit StreamSetup(int index, const std::string& console = "console-a",
                       double deadline_s = kDeadlineS)
      : h(index),
        arm(arm_for()),
        daemon(h.start_daemon(
            arm, {"--dds-reliable-telemetry", "--config", h.stream_config(deadline_s)})) {
    const CtlRun r = h.ctl(arm, {"enable"}, 5.0);
    EXPECT_EQ(r.code, 0) << r.output;
    c = std::make_unique<Console>(h.domain(), arm, console);
    EXPECT_TRUE(c->wait_matched()) << "the console's ends did not match the daemon's";
  }
  Harness h;
  std::string arm;
  std::unique_ptr<Process> daemon;
  std::unique_ptr<Console> c;
};

// Largest |Δθd| per tick over consecutive ticks, in ticks at max_velocity (10 rad/s shipped), and
// |Δθ̇d| in ticks at max_acceleration (500 rad/s²).
std::pair<double, double> largest_steps(const std::vector<Console::Tick>& ticks) {
  double dp = 0.0, dv = 0.0;
  for (std::size_t i = 1; i < ticks.size(); ++i) {
    if (ticks[i].tick != ticks[i - 1].tick + 1) continue;  // a gap in the record: no pair
    for (int j = 0; j < 2; ++j) {
      dp =
          std::max(dp, std::abs(ticks[i].desired[j] - ticks[i - 1].desired[j]) / (10.0 * kPeriodS));
      dv = std::max(dv, std::abs(ticks[i].desired_velocity[j] - ticks[i - 1].desired_velocity[j]) /
                            (500.0 * kPeriodS));
    }
  }
  return {dp, dv};
}

TEST(StreamTest, ServoStreamIsFollowedThenTheArmHoldsWithinTheDeadlineAfterItStops) {
  assert_loopback_only();
  // 2 s of streaming from an ordinary process: its longest scheduling stall must stay below the
  // deadline, or the stream ends (as it must) and the test cannot judge what it checks; a stall
  // past 150 ms was once seen under load. 0.25 s, not more: the gate refuses a moving sample whose
  // coasting for the deadline could leave the soft limits (±1.2 rad), about 3.3 rad/s · deadline
  // here.
  constexpr double kLongDeadlineS = 0.25;
  StreamSetup s(65, "console-a", kLongDeadlineS);
  const std::vector<double> origin = s.c->setpoint();
  ASSERT_EQ(origin.size(), 2u);
  const std::uint64_t sent = s.c->stream_hand(origin, 2.0, s.c->start_stream(origin, 1)) - 1;
  ASSERT_LT(s.c->max_send_gap_s(), kLongDeadlineS)
      << "the console's sender (this test process) stalled " << s.c->max_send_gap_s() * 1e3
      << " ms between two samples, past the stream's deadline: this machine was too busy to "
         "judge the stream";
  const dds::StreamState st = s.c->settled(sent, 5000);
  ASSERT_TRUE(st.started == 1 && st.refused == 0) << why_the_stream_ended(st, *s.c, kLongDeadlineS);
  // Every sample from the first the daemon took on is received or counted as skipped: a daemon
  // whose service thread was stalled past kServoDepth samples (32 ms; seen beside two CPU hogs)
  // keeps the newest, and the sequence numbers show the overwritten ones (the last sample is
  // never among them: it is the newest). Before it, only some of the samples at rest that
  // start_stream() sent until the daemon took the stream up may be missing (sent before the
  // daemon's reader matched this writer).
  EXPECT_LE(st.received + st.skipped, sent);
  EXPECT_GE(st.received + st.skipped + s.c->primed() - 1, sent);
  EXPECT_LE(st.skipped, sent / 100);
  EXPECT_GE(st.accepted, sent * 95 / 100) << st.reason_text;
  EXPECT_EQ(st.refused, 0u) << st.reason_text;
  EXPECT_EQ(st.deadline_holds, 1u);
  EXPECT_FALSE(st.active);
  EXPECT_TRUE(st.owner.empty());
  // The daemon's own figure: the hold began within the deadline + one period of the last sample.
  EXPECT_GT(st.last_hold_delay_ns, std::llround(kLongDeadlineS * 1e9));
  EXPECT_LE(st.last_hold_delay_ns, std::llround((kLongDeadlineS + kPeriodS) * 1e9));
  EXPECT_EQ(s.h.state(s.arm), "enabled");
  // The telemetry: the ticks followed the stream's samples, then none (the hold).
  std::vector<Console::Tick>& ticks = s.c->ticks();
  std::uint64_t followed = 0;
  for (const auto& t : ticks) followed += t.stream_sequence != 0 ? 1 : 0;
  EXPECT_GE(followed, sent * 90 / 100);
  ASSERT_FALSE(ticks.empty());
  EXPECT_EQ(ticks.back().stream_sequence, 0u);
  const auto [dp, dv] = largest_steps(ticks);
  EXPECT_LE(dp, 1.0);
  EXPECT_LE(dv, 1.0);
  stop_daemon(*s.daemon);
}

TEST(StreamTest, EveryUnsafeOrMalformedSampleIsRefusedWithItsReasonAndTheStreamGoesOn) {
  assert_loopback_only();
  StreamSetup s(66);
  const std::vector<double> origin = s.c->setpoint();
  ASSERT_EQ(origin.size(), 2u);
  std::uint64_t seq = s.c->start_stream(origin, 1);
  const std::int64_t t0 = realtime_ns();  // one hand motion through every good chunk
  seq = s.c->stream_hand(origin, 0.3, seq, t0);
  const std::vector<double> here = s.c->last_origin();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  struct Bad {
    const char* what;
    std::uint16_t code;
  };
  const std::vector<Bad> bad = {
      {"nan", 7}, {"wrong joints", 126}, {"jump", 123}, {"stale", 121}, {"out of sequence", 122}};
  std::set<std::uint16_t> seen;
  for (const Bad& b : bad) {
    const std::string what = b.what;
    if (what == "nan") {
      ASSERT_GE(s.c->send(seq, {nan, here[1]}), 0);
    } else if (what == "wrong joints") {
      ASSERT_GE(s.c->send(seq, {here[0]}, stream::StreamKind::kServo, 0, {"joint_10"}), 0);
    } else if (what == "jump") {
      ASSERT_GE(s.c->send(seq, {here[0] + 0.2, here[1]}), 0);
    } else if (what == "stale") {
      ASSERT_GE(s.c->send(seq, here, stream::StreamKind::kServo, realtime_ns() - 200'000'000), 0);
    } else {
      ASSERT_GE(s.c->send(seq - 1, here), 0);
    }
    // The good stream goes on (and numbers on: the refused number is not used up).
    seq = s.c->stream_hand(origin, 0.05, seq + (what == "out of sequence" ? 0 : 1), t0);
    for (const dds::StreamState& st : s.c->statuses()) {
      if (st.reason_code == b.code) seen.insert(b.code);
    }
  }
  const dds::StreamState st = s.c->latest(500);
  ASSERT_EQ(st.started, 1u) << "the stream must not end while the bad samples come: "
                            << why_the_stream_ended(st, *s.c, kDeadlineS);
  for (const Bad& b : bad) EXPECT_TRUE(seen.count(b.code)) << b.what << " was not reported";
  EXPECT_EQ(st.refused, bad.size());
  EXPECT_EQ(st.deadline_holds, 1u);  // it ends when the console stops
  stop_daemon(*s.daemon);
}

TEST(StreamTest, ASecondConsoleIsRefusedAndBothSeeWhyUntilTheFirstStreamEnds) {
  assert_loopback_only();
  StreamSetup s(67, "console-a");
  Console b(s.h.domain(), s.arm, "console-b");
  ASSERT_TRUE(b.wait_matched());
  const std::vector<double> origin = s.c->setpoint();
  std::uint64_t seq = s.c->start_stream(origin, 1);
  // One hand motion through both chunks: a hand that stopped dead between them would be refused
  // (acceleration_step) once the daemon skipped samples across the stop on a busy machine.
  const std::int64_t t0 = realtime_ns();
  seq = s.c->stream_hand(origin, 0.2, seq, t0);
  for (int k = 0; k < 5; ++k) ASSERT_GE(b.send(static_cast<std::uint64_t>(k + 1), origin), 0);
  seq = s.c->stream_hand(origin, 0.2, seq, t0);
  auto told = [](Console& c) {
    for (const dds::StreamState& st : c.statuses()) {
      if (st.reason_code == 120 && st.last_console == "console-b" && st.owner == "console-a") {
        return true;
      }
    }
    return false;
  };
  std::this_thread::sleep_for(200ms);
  const dds::StreamState first = s.c->latest(0);
  ASSERT_EQ(first.started, 1u) << "console-a's stream must run while console-b tries: "
                               << why_the_stream_ended(first, *s.c, kDeadlineS);
  EXPECT_TRUE(told(*s.c)) << "the owner was not told; it was told: " << reasons(*s.c);
  EXPECT_TRUE(told(b)) << "the refused console was not told; it was told: " << reasons(b);
  // After the owner's stream ended (quiet past its deadline), the other console may start —
  // from the set point.
  const std::vector<double> held = s.c->setpoint();
  std::this_thread::sleep_for(400ms);
  const std::vector<double> rest = b.setpoint();
  (void)b.stream_hand(rest, 0.2, b.start_stream(rest, 100));
  const dds::StreamState st = b.latest(500);
  EXPECT_EQ(st.started, 2u) << st.reason_text;
  EXPECT_EQ(st.deadline_holds, 2u);
  EXPECT_EQ(st.refused, 5u) << reasons(b);
  (void)held;
  stop_daemon(*s.daemon);
}

TEST(StreamTest, StreamTrajectoryMoveAndStreamAgainFollowEachOtherWithoutAStep) {
  assert_loopback_only();
  StreamSetup s(68);
  const std::vector<double> origin = s.c->setpoint();
  // The trajectory follows the stream at once: it takes over from the stream's state (or, if it
  // came later than the stream's deadline, from the hold).
  std::uint64_t seq = s.c->stream_hand(origin, 0.4, s.c->start_stream(origin, 1));
  ASSERT_GE(s.c->trajectory("traj-1", {0.1, -0.1}, 0.8), 0);
  const auto t = s.c->final_outcome("traj-1", 5000);
  ASSERT_TRUE(t.has_value());
  EXPECT_EQ(t->outcome, dds::Outcome::kSucceeded) << t->reason_text;
  ASSERT_GE(s.c->move("move-1", {0.0, 0.05}), 0);
  const auto m = s.c->final_outcome("move-1", 5000);
  ASSERT_TRUE(m.has_value());
  EXPECT_EQ(m->outcome, dds::Outcome::kSucceeded) << m->reason_text;
  std::this_thread::sleep_for(300ms);
  const std::vector<double> rest = s.c->setpoint();
  EXPECT_NEAR(rest[0], 0.0, 1e-6);
  EXPECT_NEAR(rest[1], 0.05, 1e-6);
  (void)s.c->stream_hand(rest, 0.3, s.c->start_stream(rest, seq + 10));
  const dds::StreamState st = s.c->latest(500);
  EXPECT_EQ(st.started, 2u) << st.reason_text;
  EXPECT_EQ(st.ended, 2u);
  bool ended = false;
  for (const dds::StreamState& x : s.c->statuses()) {
    ended |= x.reason_code == 128 || x.reason_code == 129;  // preempted, or held at its deadline
  }
  EXPECT_TRUE(ended) << "the first stream's end was not reported";
  const auto [dp, dv] = largest_steps(s.c->ticks());
  EXPECT_LE(dp, 1.0);
  EXPECT_LE(dv, 1.0);
  stop_daemon(*s.daemon);
}

// The console process dies mid-stream (SIGKILL: no last sample, no goodbye): the arm holds
// within the deadline + one period of the last sample the daemon took, and stays enabled.
TEST(StreamTest, AConsoleKilledMidStreamMakesTheArmHoldWithinTheDeadline) {
  assert_loopback_only();
  StreamSetup s(69);
  auto console =
      s.h.ctl_background(s.arm, {"servo", "--console-id", "doomed", "--duration", "30"}, 20.0);
  // Wait until its stream drives the arm, let it run, then kill it.
  bool streaming = false;
  for (int i = 0; i < 200 && !streaming; ++i) {
    for (const dds::StreamState& st : s.c->statuses())
      streaming |= st.active && st.owner == "doomed";
    if (!streaming) std::this_thread::sleep_for(50ms);
  }
  ASSERT_TRUE(streaming) << console->output();
  std::this_thread::sleep_for(500ms);
  console->kill(SIGKILL);
  (void)console->wait_exit(5000);
  const dds::StreamState st = s.c->latest(500);
  EXPECT_FALSE(st.active);
  EXPECT_TRUE(st.owner.empty());
  EXPECT_EQ(st.deadline_holds, 1u);
  EXPECT_EQ(st.reason_code, 129) << st.reason_text;
  EXPECT_GT(st.last_hold_delay_ns, std::llround(kDeadlineS * 1e9));
  EXPECT_LE(st.last_hold_delay_ns, std::llround((kDeadlineS + kPeriodS) * 1e9));
  EXPECT_EQ(s.h.state(s.arm), "enabled");
  // The hold brakes without a step: the recorded ticks around the end.
  const auto [dp, dv] = largest_steps(s.c->ticks());
  EXPECT_LE(dp, 1.0);
  EXPECT_LE(dv, 1.0);
  stop_daemon(*s.daemon);
}

}  // namespace
}  // namespace trocar::integration
