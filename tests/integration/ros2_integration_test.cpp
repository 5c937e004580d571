// The ROS 2 / CRTK profile of a real trocard over real DDS (loopback, harness.hpp), spoken by a
// plain Cyclone client with the ROS 2 C types of idl/ros2.idl (what a ROS 2 node puts on the
// wire): state_command enables, a late operating_state reader gets ENABLED (latched),
// measured_js equals the native JointTelemetry of the same tick and is plain CDR (XCDR1),
// servo_jp drives the arm, move_jp arrives, and bad samples are refused with their reason codes
// on the native reply topics and change nothing.

#include <dds/ddsi/ddsi_serdata.h>
#include <time.h>

#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>

#include "harness.hpp"
#include "trocar/bridge/dds_bridge.hpp"
#include "trocar/dds/convert.hpp"
#include "trocar/dds/endpoint.hpp"
#include "trocar/dds/qos.hpp"
#include "trocar/ros2/ros2_config.hpp"
#include "trocar/ros2/ros2_topics.hpp"

namespace trocar::integration {
namespace {

using ros2::JointStateSample;
const std::vector<std::string> kJoints = {"joint_10", "joint_11"};

std::int64_t realtime_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

std::int64_t stamp_ns(const builtin_interfaces_msg_dds__Time_& t) {
  return static_cast<std::int64_t>(t.sec) * 1'000'000'000 + t.nanosec;
}

// A ROS JointState to send (names, positions, optional velocities).
void fill(JointStateSample& s, const std::vector<std::string>& names,
          const std::vector<double>& position, const std::vector<double>& velocity = {},
          std::int64_t stamp_realtime_ns = 0) {
  dds_sample_free(&s, &sensor_msgs_msg_dds__JointState__desc, DDS_FREE_CONTENTS);
  std::memset(&s, 0, sizeof s);
  s.header.frame_id = dds_string_dup("");
  const std::int64_t now = stamp_realtime_ns != 0 ? stamp_realtime_ns : realtime_ns();
  s.header.stamp.sec = static_cast<std::int32_t>(now / 1'000'000'000);
  s.header.stamp.nanosec = static_cast<std::uint32_t>(now % 1'000'000'000);
  dds::resize_sequence(s.name, static_cast<std::uint32_t>(names.size()));
  for (std::size_t i = 0; i < names.size(); ++i)
    s.name._buffer[i] = dds_string_dup(names[i].c_str());
  dds::assign_sequence(s.position, position);
  dds::assign_sequence(s.velocity, velocity);
  dds::resize_sequence(s.effort, 0);
}

// What a ROS 2 node of the arm sees and sends, plus the native readers a test needs to judge.
class RosClient {
 public:
  RosClient(int domain, const std::string& arm)
      : arm_(arm),
        ns_(ros2::default_namespace(arm)),
        participant_(dds::ParticipantOptions{static_cast<dds_domainid_t>(domain), kLoopbackConfig}),
        measured_topic_(participant_, name(ros2::kMeasuredJs)),
        setpoint_topic_(participant_, name(ros2::kSetpointJs)),
        cp_topic_(participant_, name(ros2::kMeasuredCp)),
        state_topic_(participant_, name(ros2::kOperatingState)),
        command_topic_(participant_, name(ros2::kStateCommand)),
        servo_topic_(participant_, name(ros2::kServoJp)),
        move_topic_(participant_, name(ros2::kMoveJp)),
        telemetry_topic_(participant_, bridge::kReliableTelemetryTopic),
        reply_topic_(participant_),
        traj_status_topic_(participant_),
        stream_status_topic_(participant_),
        measured_(participant_, measured_topic_,
                  std::move(ros2::default_qos(std::chrono::milliseconds(100)).keep_last(4000))),
        setpoint_(participant_, setpoint_topic_, ros2::default_qos(std::chrono::milliseconds(100))),
        cp_(participant_, cp_topic_, ros2::default_qos(std::chrono::milliseconds(100))),
        command_(participant_, command_topic_, ros2::default_qos(std::chrono::milliseconds(100))),
        servo_(participant_, servo_topic_, ros2::default_qos(std::chrono::milliseconds(100))),
        move_(participant_, move_topic_, ros2::default_qos(std::chrono::milliseconds(100))),
        telemetry_(participant_, telemetry_topic_,
                   std::move(dds::stream_qos(arm).reliable().keep_last(8192))),
        replies_(participant_, reply_topic_, dds::reply_qos(arm)),
        traj_status_(participant_, traj_status_topic_, dds::reply_qos(arm)),
        stream_status_(participant_, stream_status_topic_, dds::stream_status_qos(arm)) {}

  std::string name(const char* n) const { return ros2::dds_topic_name(ns_, n); }

  bool wait_matched(std::int64_t timeout_ms = 10000) {
    const std::int64_t end = now_ms() + timeout_ms;
    while (now_ms() < end) {
      if (measured_.subscription_matched().current_count > 0 &&
          setpoint_.subscription_matched().current_count > 0 &&
          cp_.subscription_matched().current_count > 0 &&
          command_.publication_matched().current_count > 0 &&
          servo_.publication_matched().current_count > 0 &&
          move_.publication_matched().current_count > 0 &&
          telemetry_.subscription_matched().current_count > 0 &&
          replies_.subscription_matched().current_count > 0 &&
          traj_status_.subscription_matched().current_count > 0 &&
          stream_status_.subscription_matched().current_count > 0) {
        return true;
      }
      std::this_thread::sleep_for(5ms);
    }
    return false;
  }

  dds_return_t command(const char* text) {
    dds::Sample<ros2::StringStampedSample> s;
    s->header.frame_id = dds_string_dup("");
    s->string = dds_string_dup(text);
    return command_.write(*s);
  }
  dds_return_t servo(const std::vector<std::string>& names, const std::vector<double>& p,
                     const std::vector<double>& v = {}, std::int64_t stamp_realtime_ns = 0) {
    fill(*servo_sample_, names, p, v, stamp_realtime_ns);
    return servo_.write(*servo_sample_);
  }
  dds_return_t move(const std::vector<std::string>& names, const std::vector<double>& p) {
    fill(*move_sample_, names, p);
    return move_.write(*move_sample_);
  }

  /// Waits for the CommandReply of `id` that is final (not ACCEPTED).
  std::optional<dds::Reply> reply(const std::string& id, std::int64_t timeout_ms = 10000) {
    return wait_reply(replies_, replies_seen_, id, timeout_ms);
  }
  std::optional<dds::Reply> trajectory_status(const std::string& id,
                                              std::int64_t timeout_ms = 10000) {
    return wait_reply(traj_status_, statuses_seen_, id, timeout_ms);
  }
  /// The first CommandReply whose id starts with `prefix` among those after the first `mark`
  /// seen (a stream sample's number is its receipt order, so a test cannot know it when the
  /// daemon's keep-last reader dropped some of a burst).
  std::optional<dds::Reply> reply_after(std::size_t mark, const std::string& prefix,
                                        std::int64_t timeout_ms = 10000) {
    const std::int64_t end = now_ms() + timeout_ms;
    do {
      const std::vector<dds::Reply>& all = replies();
      for (std::size_t i = mark; i < all.size(); ++i) {
        if (all[i].id.rfind(prefix, 0) == 0) return all[i];
      }
      std::this_thread::sleep_for(5ms);
    } while (now_ms() < end);
    return std::nullopt;
  }
  /// Every CommandReply seen so far (after taking what waits).
  const std::vector<dds::Reply>& replies() {
    (void)wait_reply(replies_, replies_seen_, "", 0);
    return replies_seen_;
  }

  /// The latest setpoint_js positions (waits for one).
  std::vector<double> setpoint() {
    std::vector<double> p;
    const std::int64_t end = now_ms() + 5000;
    while (now_ms() < end) {
      (void)setpoint_.take(
          [&](const JointStateSample& s, const dds_sample_info_t&) {
            p.assign(s.position._buffer, s.position._buffer + s.position._length);
          },
          1000);
      if (!p.empty()) return p;
      std::this_thread::sleep_for(2ms);
    }
    return p;
  }

  /// Whether the newest StreamStatus so far says a stream drives the arm (takes what waits).
  bool stream_active() {
    (void)stream_status_.take(
        [&](const dds::StreamStatusSample& s, const dds_sample_info_t&) {
          const auto r = dds::from_sample(s);
          if (r) active_ = r.value().active;
        },
        1000);
    return active_;
  }

  /// The last StreamStatus's reason code and text.
  std::pair<std::uint16_t, std::string> stream_refusal() {
    std::pair<std::uint16_t, std::string> last;
    (void)stream_status_.take(
        [&](const dds::StreamStatusSample& s, const dds_sample_info_t&) {
          const auto r = dds::from_sample(s);
          if (r) last = {r.value().reason_code, r.value().reason_text};
        },
        1000);
    return last;
  }

  dds::Reader<JointStateSample>& measured() { return measured_; }
  dds::Reader<ros2::PoseStampedSample>& measured_cp() { return cp_; }
  dds::Reader<dds::JointTelemetrySample>& telemetry() { return telemetry_; }
  dds::Participant& participant() { return participant_; }

 private:
  template <class S>
  std::optional<dds::Reply> wait_reply(dds::Reader<S>& reader, std::vector<dds::Reply>& seen,
                                       const std::string& id, std::int64_t timeout_ms) {
    const std::int64_t end = now_ms() + timeout_ms;
    do {
      (void)reader.take(
          [&](const S& s, const dds_sample_info_t&) {
            const auto r = dds::from_sample(s);
            if (r) seen.push_back(r.value());
          },
          1000);
      for (const dds::Reply& r : seen) {
        if (r.id == id && r.outcome != dds::Outcome::kAccepted) return r;
      }
      if (timeout_ms > 0) std::this_thread::sleep_for(5ms);
    } while (now_ms() < end);
    return std::nullopt;
  }

  std::string arm_;
  std::string ns_;
  dds::Participant participant_;
  dds::Topic<JointStateSample> measured_topic_, setpoint_topic_;
  dds::Topic<ros2::PoseStampedSample> cp_topic_;
  dds::Topic<ros2::OperatingStateSample> state_topic_;
  dds::Topic<ros2::StringStampedSample> command_topic_;
  dds::Topic<JointStateSample> servo_topic_, move_topic_;
  dds::Topic<dds::JointTelemetrySample> telemetry_topic_;
  dds::Topic<dds::CommandReplySample> reply_topic_;
  dds::Topic<dds::TrajectoryStatusSample> traj_status_topic_;
  dds::Topic<dds::StreamStatusSample> stream_status_topic_;
  dds::Reader<JointStateSample> measured_, setpoint_;
  dds::Reader<ros2::PoseStampedSample> cp_;
  dds::Writer<ros2::StringStampedSample> command_;
  dds::Writer<JointStateSample> servo_, move_;
  dds::Reader<dds::JointTelemetrySample> telemetry_;
  dds::Reader<dds::CommandReplySample> replies_;
  dds::Reader<dds::TrajectoryStatusSample> traj_status_;
  dds::Reader<dds::StreamStatusSample> stream_status_;
  bool active_ = false;
  dds::Sample<JointStateSample> servo_sample_, move_sample_;
  std::vector<dds::Reply> replies_seen_, statuses_seen_;

 public:
  /// A reader of operating_state created now (late: after the state was published); waits for
  /// its first sample. @return state, is_homed, is_busy.
  std::optional<std::tuple<std::string, bool, bool>> late_operating_state() {
    dds::Reader<ros2::OperatingStateSample> r(participant_, state_topic_, ros2::latched_qos());
    const std::int64_t end = now_ms() + 5000;
    std::optional<std::tuple<std::string, bool, bool>> got;
    while (!got && now_ms() < end) {
      (void)r.take(
          [&](const ros2::OperatingStateSample& s, const dds_sample_info_t&) {
            got = std::make_tuple(std::string(s.state), s.is_homed, s.is_busy);
          },
          16);
      if (!got) std::this_thread::sleep_for(5ms);
    }
    return got;
  }
};

std::unique_ptr<Process> start(Harness& h, const std::string& arm, const std::string& config) {
  return h.start_daemon(arm, {"--config", config, "--dds-reliable-telemetry"});
}

TEST(Ros2ProfileTest, EnablesByStateCommandLatchesTheStateAndMeasuredJsIsTheNativeTelemetry) {
  assert_loopback_only();
  Harness h(70);
  const std::string arm = arm_for();
  auto d = start(h, arm, TROCAR_IT_SIM_CONFIG);
  RosClient ros(h.domain(), arm);
  ASSERT_TRUE(ros.wait_matched()) << d->output();

  // A late reader gets the state at once (latched): DISABLED, homed, not busy.
  auto st = ros.late_operating_state();
  ASSERT_TRUE(st.has_value());
  EXPECT_EQ(std::get<0>(*st), "DISABLED");
  EXPECT_TRUE(std::get<1>(*st));
  EXPECT_FALSE(std::get<2>(*st));

  ASSERT_EQ(ros.command("enable"), DDS_RETCODE_OK);
  const auto r = ros.reply("ros2/state_command/1");
  ASSERT_TRUE(r.has_value()) << d->output();
  EXPECT_EQ(r->outcome, dds::Outcome::kSucceeded) << r->reason_text;
  ASSERT_TRUE(h.wait_state(arm, "enabled", 5000));
  std::this_thread::sleep_for(100ms);
  st = ros.late_operating_state();
  ASSERT_TRUE(st.has_value());
  EXPECT_EQ(std::get<0>(*st), "ENABLED");

  // measured_js = JointTelemetry of the same tick (matched by stamp), field for field.
  std::this_thread::sleep_for(300ms);
  std::map<std::int64_t, std::array<double, 6>> native;
  (void)ros.telemetry().take(
      [&](const dds::JointTelemetrySample& t, const dds_sample_info_t&) {
        native[dds::to_ns(t.stamp)] = {t.position._buffer[0], t.position._buffer[1],
                                       t.velocity._buffer[0], t.velocity._buffer[1],
                                       t.effort._buffer[0],   t.effort._buffer[1]};
      },
      100000);
  int compared = 0;
  std::string frame;
  std::vector<std::string> names;
  (void)ros.measured().take(
      [&](const JointStateSample& s, const dds_sample_info_t&) {
        frame = s.header.frame_id;
        names.assign(s.name._buffer, s.name._buffer + s.name._length);
        const auto it = native.find(stamp_ns(s.header.stamp));
        if (it == native.end() || s.position._length != 2) return;
        const std::array<double, 6> ros_values{s.position._buffer[0], s.position._buffer[1],
                                               s.velocity._buffer[0], s.velocity._buffer[1],
                                               s.effort._buffer[0],   s.effort._buffer[1]};
        EXPECT_EQ(ros_values, it->second) << "tick at " << it->first;
        ++compared;
      },
      100000);
  EXPECT_GE(compared, 100) << "of " << native.size() << " native ticks";
  EXPECT_EQ(frame, arm + "_base");
  EXPECT_EQ(names, kJoints);

  // measured_cp: a finite tip position and a unit quaternion.
  std::this_thread::sleep_for(50ms);
  int poses = 0;
  (void)ros.measured_cp().take(
      [&](const ros2::PoseStampedSample& p, const dds_sample_info_t&) {
        const auto& q = p.pose.orientation;
        EXPECT_NEAR(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w, 1.0, 1e-9);
        EXPECT_TRUE(std::isfinite(p.pose.position.x) && std::isfinite(p.pose.position.z));
        EXPECT_STREQ(p.header.frame_id, (arm + "_base").c_str());
        ++poses;
      },
      100);
  EXPECT_GT(poses, 0);

  // The bytes are plain CDR, little endian: encapsulation 00 01 (CDR_LE), as ROS 2 sends.
  {
    dds::Reader<JointStateSample> raw(
        ros.participant(),
        dds::Topic<JointStateSample>(ros.participant(), ros.name(ros2::kMeasuredJs)),
        ros2::default_qos(std::chrono::milliseconds(100)));
    struct ddsi_serdata* sd = nullptr;
    dds_sample_info_t info{};
    dds_return_t n = 0;
    const std::int64_t end = now_ms() + 5000;
    while (n <= 0 && now_ms() < end) {
      n = dds_takecdr(raw.get(), &sd, 1, &info, DDS_ANY_STATE);
      if (n <= 0) std::this_thread::sleep_for(5ms);
    }
    ASSERT_EQ(n, 1);
    std::array<unsigned char, 4> header{};
    ddsi_serdata_to_ser(sd, 0, header.size(), header.data());
    ddsi_serdata_unref(sd);
    EXPECT_EQ(header[0], 0x00);
    EXPECT_EQ(header[1], 0x01);
  }
  stop_daemon(*d);
}

TEST(Ros2ProfileTest, ServoJpDrivesTheArmMoveJpArrivesAndBadSamplesAreRefusedChangingNothing) {
  assert_loopback_only();
  Harness h(71);
  const std::string arm = arm_for();
  auto d = start(h, arm, h.stream_config(0.15));
  RosClient ros(h.domain(), arm);
  ASSERT_TRUE(ros.wait_matched()) << d->output();
  ASSERT_EQ(ros.command("enable"), DDS_RETCODE_OK);
  ASSERT_TRUE(ros.reply("ros2/state_command/1").has_value());
  ASSERT_TRUE(h.wait_state(arm, "enabled", 5000));

  // An unknown command: refused (110), the arm stays enabled.
  ASSERT_EQ(ros.command("jump"), DDS_RETCODE_OK);
  auto r = ros.reply("ros2/state_command/2");
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->outcome, dds::Outcome::kRejected);
  EXPECT_EQ(r->reason_code, 110);
  EXPECT_EQ(r->reason_text.rfind("unknown_command: state_command.string: 'jump'", 0), 0u)
      << r->reason_text;
  ASSERT_EQ(ros.command("unhome"), DDS_RETCODE_OK);
  r = ros.reply("ros2/state_command/3");
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->reason_code, 111);
  EXPECT_EQ(h.state(arm), "enabled");

  // servo_jp: a hand motion from the set point, 1 kHz for 0.6 s; the arm follows it.
  const std::vector<double> origin = ros.setpoint();
  ASSERT_EQ(origin.size(), 2u);
  std::vector<double> last;
  // At rest at the set point until the daemon takes the stream up: its reader may match this
  // writer after this writer matched it, and a volatile reader gets nothing sent before, so a
  // hand that moved at once would begin, for the daemon, mid-motion (refused: capture).
  for (int k = 0; !ros.stream_active(); ++k) {
    ASSERT_LT(k, 3000) << "the daemon did not take up a stream of samples at the set point";
    ASSERT_EQ(ros.servo(kJoints, origin, {0.0, 0.0}, realtime_ns()), DDS_RETCODE_OK);
    std::this_thread::sleep_for(1ms);
  }
  const auto t0 = std::chrono::steady_clock::now();
  const std::int64_t rt0 = realtime_ns();
  for (int k = 1; k <= 600; ++k) {  // 0.6 s
    // The hand where it is at the sample's stamp: a late sample after a stall of this process
    // is then a consistent one, not a step.
    const std::int64_t stamp = realtime_ns();
    const double t = static_cast<double>(stamp - rt0) * 1e-9;
    last = {origin[0] + 0.04 * std::pow(1.0 - std::cos(2.0 * M_PI * 0.8 * t), 2),
            origin[1] - 0.04 * std::pow(1.0 - std::cos(2.0 * M_PI * 0.8 * t), 2)};
    // With the hand's velocity (JointState.velocity): the gate then judges the steps by it, not
    // by an estimate from this ordinary process's irregular sampling.
    const double w = 2.0 * M_PI * 0.8;
    const double v = 0.04 * 2.0 * (1.0 - std::cos(w * t)) * w * std::sin(w * t);
    ASSERT_EQ(ros.servo(kJoints, last, {v, -v}, stamp), DDS_RETCODE_OK);
    std::this_thread::sleep_until(t0 + std::chrono::microseconds(1000 * k));
  }
  std::this_thread::sleep_for(30ms);
  std::vector<double> followed = ros.setpoint();
  ASSERT_EQ(followed.size(), 2u);
  // Moved with the hand (+ on joint_10, − on joint_11) to where it was last; the tolerance
  // allows for this ordinary process being descheduled mid-stream on a loaded machine.
  EXPECT_GT(followed[0] - origin[0], 0.05) << "the arm did not move with the stream";
  EXPECT_LT(followed[1] - origin[1], -0.05) << "the arm did not move with the stream";
  EXPECT_NEAR(followed[0], last[0], 0.03);
  EXPECT_NEAR(followed[1], last[1], 0.03);

  // Bad stream samples: refused on CommandReply (ros2/servo_jp/<n>) and StreamStatus, no motion.
  std::this_thread::sleep_for(400ms);  // the stream's deadline passed: the arm holds
  const std::vector<double> held = ros.setpoint();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::size_t mark = ros.replies().size();
  ASSERT_EQ(ros.servo(kJoints, {held[0], nan}), DDS_RETCODE_OK);
  r = ros.reply_after(mark, "ros2/servo_jp/");
  ASSERT_TRUE(r.has_value()) << d->output();
  EXPECT_EQ(r->outcome, dds::Outcome::kRejected);
  EXPECT_EQ(r->reason_code, 7) << r->reason_text;
  mark = ros.replies().size();
  ASSERT_EQ(ros.servo(kJoints, {held[0]}), DDS_RETCODE_OK);  // one position for two joints
  r = ros.reply_after(mark, "ros2/servo_jp/");
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->reason_code, 6) << r->reason_text;
  mark = ros.replies().size();
  ASSERT_EQ(ros.servo(kJoints, held, {0.0}), DDS_RETCODE_OK);  // one velocity
  r = ros.reply_after(mark, "ros2/servo_jp/");
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->reason_code, 6) << r->reason_text;
  std::this_thread::sleep_for(100ms);
  EXPECT_EQ(ros.stream_refusal().first, 6);
  const std::vector<double> after_bad = ros.setpoint();
  EXPECT_NEAR(after_bad[0], held[0], 1e-9);
  EXPECT_NEAR(after_bad[1], held[1], 1e-9);

  // Bad moves: refused on TrajectoryStatus with the native codes.
  ASSERT_EQ(ros.move(kJoints, {0.1}), DDS_RETCODE_OK);
  auto m = ros.trajectory_status("ros2/move_jp/1");
  ASSERT_TRUE(m.has_value()) << d->output();
  EXPECT_EQ(m->outcome, dds::Outcome::kRejected);
  EXPECT_EQ(m->reason_code, 6) << m->reason_text;
  ASSERT_EQ(ros.move(kJoints, {0.1, nan}), DDS_RETCODE_OK);
  m = ros.trajectory_status("ros2/move_jp/2");
  ASSERT_TRUE(m.has_value());
  EXPECT_EQ(m->reason_code, 7) << m->reason_text;
  std::this_thread::sleep_for(50ms);
  const std::vector<double> after_moves = ros.setpoint();
  EXPECT_NEAR(after_moves[0], held[0], 1e-9);

  // move_jp: the arm moves to the goal and the move succeeds.
  const std::vector<double> goal{held[0] - 0.1, held[1] + 0.1};
  ASSERT_EQ(ros.move(kJoints, goal), DDS_RETCODE_OK);
  m = ros.trajectory_status("ros2/move_jp/3", 15000);
  ASSERT_TRUE(m.has_value()) << d->output();
  EXPECT_EQ(m->outcome, dds::Outcome::kSucceeded) << m->reason_text;
  const std::vector<double> arrived = ros.setpoint();
  EXPECT_NEAR(arrived[0], goal[0], 1e-6);
  EXPECT_NEAR(arrived[1], goal[1], 1e-6);

  // pause → PAUSED (latched), resume → ENABLED.
  ASSERT_EQ(ros.command("pause"), DDS_RETCODE_OK);
  r = ros.reply("ros2/state_command/4");
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->outcome, dds::Outcome::kSucceeded) << r->reason_text;
  std::this_thread::sleep_for(100ms);
  auto st = ros.late_operating_state();
  ASSERT_TRUE(st.has_value());
  EXPECT_EQ(std::get<0>(*st), "PAUSED");
  ASSERT_EQ(ros.command("resume"), DDS_RETCODE_OK);
  r = ros.reply("ros2/state_command/5");
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->outcome, dds::Outcome::kSucceeded) << r->reason_text;
  std::this_thread::sleep_for(100ms);
  st = ros.late_operating_state();
  ASSERT_TRUE(st.has_value());
  EXPECT_EQ(std::get<0>(*st), "ENABLED");
  stop_daemon(*d);
}

}  // namespace
}  // namespace trocar::integration
