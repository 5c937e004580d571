// trocard's ROS 2 / CRTK profile through decoders and encoders that are not ours: samples a real
// trocard (sim, ros2 profile on) publishes, captured raw by trocar-ros-tap and decoded by
// Foxglove's ROS 2 CDR reader (tools/ros2/node/decode.js) with ROS 2's own message definitions,
// equal field for field what its native topics say of the same tick; commands encoded by
// Foxglove's writer (encode.js) and put on the wire unchanged by the tap drive the arm, and
// malformed ones are refused with a reason on the native reply topics and change nothing.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>

#include "harness.hpp"
#include "trocar/bridge/dds_bridge.hpp"
#include "trocar/dds/endpoint.hpp"
#include "trocar/dds/participant.hpp"
#include "trocar/dds/qos.hpp"
#include "trocar/dds/topics.hpp"
#include "trocar/plant/config.hpp"
#include "trocar/plant/tool_tip.hpp"
#include "trocar/testing/child_process.hpp"

namespace trocar::integration {
namespace {

using json = nlohmann::json;
namespace rt = trocar::testing;

const std::string kTap = TROCAR_ROS_TAP;
const std::string kNode = TROCAR_ROS2_NODE;
const std::string kScripts = TROCAR_ROS2_SCRIPTS;
const std::string kNodeModules = TROCAR_ROS2_NODE_MODULES;
const std::vector<std::string> kJoints{"joint_10", "joint_11"};

// The packages must be there (the fixture ros2_foxglove.npm_ci installs them): fail, never skip.
void assert_npm_packages() {
  ASSERT_FALSE(kNode.empty() || kNode.find("NOTFOUND") != std::string::npos)
      << "node not found when configuring: the ROS 2 bytes cannot be checked";
  for (const char* pkg : {"rosmsg2-serialization", "rosmsg-msgs-common", "rosmsg"}) {
    ASSERT_TRUE(std::filesystem::exists(kNodeModules + "/@foxglove/" + pkg + "/package.json"))
        << "@foxglove/" << pkg << " is not installed in " << kNodeModules
        << " (ctest fixture ros2_foxglove.npm_ci: npm ci of tools/ros2/node/package-lock.json)";
  }
  const char* np = std::getenv("NODE_PATH");
  ASSERT_TRUE(np != nullptr && std::string(np) == kNodeModules) << "NODE_PATH must be set by ctest";
}

std::int64_t stamp_ns(const json& header) {
  return static_cast<std::int64_t>(header["stamp"]["sec"].get<std::int32_t>()) * 1'000'000'000 +
         header["stamp"]["nanosec"].get<std::int64_t>();
}

double number(const json& v) {
  if (v.is_string()) return std::stod(v.get<std::string>());  // "NaN", "Infinity"
  return v.get<double>();
}

struct Tick {
  std::uint64_t tick = 0;
  std::vector<std::string> names;
  std::vector<double> position, velocity, effort, link_position, pd_torque, nn_torque;
  std::vector<std::uint8_t> link_source;
  std::uint64_t stream_sequence_number = 0;
};
struct Setpoint {
  std::vector<double> position, velocity;
};

template <class Seq>
std::vector<double> values(const Seq& s) {
  return std::vector<double>(s._buffer, s._buffer + s._length);
}

/// The native side of one arm: reliable telemetry, setpoints, replies and statuses.
class Native {
 public:
  Native(int domain, const std::string& arm)
      : p_(dds::ParticipantOptions{static_cast<dds_domainid_t>(domain), kLoopbackConfig}),
        telemetry_topic_(p_, bridge::kReliableTelemetryTopic),
        telemetry_(p_, telemetry_topic_, telemetry_qos(arm)),
        setpoint_topic_(p_),
        setpoint_(p_, setpoint_topic_, setpoint_qos(arm)),
        reply_topic_(p_),
        reply_(p_, reply_topic_, dds::reply_qos(arm)),
        status_topic_(p_),
        status_(p_, status_topic_, dds::reply_qos(arm)),
        arm_topic_(p_),
        arm_(p_, arm_topic_, dds::arm_status_qos(arm)) {}

  static dds::Qos telemetry_qos(const std::string& arm) {
    dds::Qos q = dds::stream_qos(arm);
    q.reliable().keep_last(static_cast<std::int32_t>(bridge::kReliableTelemetryDepth));
    return q;
  }

  // Best effort as offered, but deep: a tick's setpoint is not overwritten before it is taken.
  static dds::Qos setpoint_qos(const std::string& arm) {
    dds::Qos q = dds::stream_qos(arm);
    q.keep_last(2000);
    return q;
  }

  void poll() {
    telemetry_.take(
        [&](const dds::JointTelemetrySample& t, const dds_sample_info_t&) {
          Tick k;
          k.tick = t.tick;
          for (std::uint32_t i = 0; i < t.name._length; ++i)
            k.names.emplace_back(t.name._buffer[i]);
          k.position = values(t.position);
          k.velocity = values(t.velocity);
          k.effort = values(t.effort);
          k.link_position = values(t.link_position);
          k.pd_torque = values(t.pd_torque);
          k.nn_torque = values(t.nn_torque);
          k.link_source.assign(t.link_source._buffer,
                               t.link_source._buffer + t.link_source._length);
          k.stream_sequence_number = t.stream_sequence_number;
          ticks[static_cast<std::int64_t>(t.stamp.sec) * 1'000'000'000 + t.stamp.nanosec] = k;
        },
        100000);
    setpoint_.take(
        [&](const trocar_v1_JointSetpoint& s, const dds_sample_info_t&) {
          setpoints[static_cast<std::int64_t>(s.stamp.sec) * 1'000'000'000 + s.stamp.nanosec] =
              Setpoint{values(s.position), values(s.velocity)};
        },
        100000);
    reply_.take(
        [&](const trocar_v1_CommandReply& r, const dds_sample_info_t&) {
          replies.push_back(
              {r.request_id, static_cast<int>(r.outcome), r.reason_code, r.reason_text});
        },
        1000);
    status_.take(
        [&](const trocar_v1_TrajectoryStatus& r, const dds_sample_info_t&) {
          statuses.push_back(
              {r.trajectory_id, static_cast<int>(r.outcome), r.reason_code, r.reason_text});
        },
        1000);
    arm_.take(
        [&](const trocar_v1_ArmStatus& a, const dds_sample_info_t&) {
          malformed = a.counters.samples_malformed;
          state = static_cast<int>(a.state);
        },
        1000);
  }
  void poll_for(std::chrono::milliseconds d) {
    const auto end = std::chrono::steady_clock::now() + d;
    while (std::chrono::steady_clock::now() < end) {
      poll();
      std::this_thread::sleep_for(2ms);
    }
    poll();
  }

  struct Reply {
    std::string id;
    int outcome;
    unsigned code;
    std::string text;
  };
  /// The first reply (CommandReply or TrajectoryStatus) whose id starts with `prefix` after
  /// index `from` of its list, waited for (bounded).
  std::optional<Reply> wait_reply(std::vector<Reply>& list, const std::string& prefix,
                                  std::size_t from, std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      poll();
      for (std::size_t i = from; i < list.size(); ++i) {
        if (list[i].id.rfind(prefix, 0) == 0) return list[i];
      }
      if (std::chrono::steady_clock::now() > end) return std::nullopt;
      std::this_thread::sleep_for(5ms);
    }
  }
  /// The newest tick received.
  [[nodiscard]] const Tick* last() const {
    return ticks.empty() ? nullptr : &ticks.rbegin()->second;
  }

  std::map<std::int64_t, Tick> ticks;
  std::map<std::int64_t, Setpoint> setpoints;
  std::vector<Reply> replies, statuses;
  std::uint64_t malformed = 0;
  int state = -1;

 private:
  dds::Participant p_;
  dds::Topic<dds::JointTelemetrySample> telemetry_topic_;
  dds::Reader<dds::JointTelemetrySample> telemetry_;
  dds::Topic<trocar_v1_JointSetpoint> setpoint_topic_;
  dds::Reader<trocar_v1_JointSetpoint> setpoint_;
  dds::Topic<trocar_v1_CommandReply> reply_topic_;
  dds::Reader<trocar_v1_CommandReply> reply_;
  dds::Topic<trocar_v1_TrajectoryStatus> status_topic_;
  dds::Reader<trocar_v1_TrajectoryStatus> status_;
  dds::Topic<trocar_v1_ArmStatus> arm_topic_;
  dds::Reader<trocar_v1_ArmStatus> arm_;
};

class Ros2ProfileTest : public ::testing::Test {
 protected:
  void SetUp() override { assert_npm_packages(); }

  // An arm id of letters and digits: its ROS 2 namespace is "/<arm>" unchanged.
  static std::string ros_arm(int n) {
    return "ros" + std::to_string(getpid()) + "n" + std::to_string(n);
  }
  static std::string topic(const std::string& arm, const std::string& name) {
    return "rt/" + arm + "/" + name;
  }

  std::vector<std::string> tap_args(const Harness& h, const std::string& mode, const std::string& t,
                                    const std::string& type, std::vector<std::string> extra) const {
    std::vector<std::string> v{
        kTap, mode,           "--domain",     std::to_string(h.domain()), "--topic", t, "--type",
        type, "--dds-config", kLoopbackConfig};
    v.insert(v.end(), extra.begin(), extra.end());
    return v;
  }

  /// Foxglove's MessageReader over a capture: one JSON object per sample.
  std::vector<json> decode(const Harness& h, const std::string& type, const std::string& file) {
    const auto r = rt::run({kNode, kScripts + "/decode.js", type, file}, file + ".decode.log");
    EXPECT_EQ(r.code, 0) << r.output.substr(0, 2000);
    std::vector<json> out;
    std::istringstream in(r.output);
    std::string line;
    while (std::getline(in, line)) {
      if (!line.empty() && line.front() == '{') out.push_back(json::parse(line));
    }
    (void)h;
    return out;
  }

  /// Foxglove's MessageWriter: each JSON line {"t_ns", "message"[, "truncate"]} to a sample file.
  std::string encode(const Harness& h, const std::string& name, const std::string& type,
                     const std::vector<json>& items) {
    std::string text;
    for (const json& j : items) text += j.dump() + "\n";
    const std::string in = h.write(name + ".jsonl", text);
    const std::string out = h.dir() + "/" + name + ".txt";
    const auto r = rt::run({kNode, kScripts + "/encode.js", type, in, out}, out + ".log");
    EXPECT_EQ(r.code, 0) << r.output;
    return out;
  }

  /// Sends a sample file with the tap (waits for the daemon's reader and its acknowledgements).
  void send(const Harness& h, const std::string& arm, const std::string& name,
            const std::string& type, const std::string& file, std::vector<std::string> extra = {}) {
    extra.insert(extra.begin(), {"--in", file});
    const auto r = rt::run(tap_args(h, "write", topic(arm, name), type, extra), file + ".tap.log");
    ASSERT_EQ(r.code, 0) << r.output;
  }
};

json joint_state(const std::vector<std::string>& names, std::vector<json> position,
                 std::vector<json> velocity = {}, std::int64_t stamp_ns = 0) {
  const json stamp{{"sec", stamp_ns / 1'000'000'000}, {"nanosec", stamp_ns % 1'000'000'000}};
  return json{{"header", {{"stamp", stamp}, {"frame_id", ""}}},
              {"name", names},
              {"position", position},
              {"velocity", velocity},
              {"effort", json::array()}};
}
json state_command(const std::string& command) {
  return json{{"header", {{"stamp", {{"sec", 0}, {"nanosec", 0}}}, {"frame_id", ""}}},
              {"string", command}};
}

TEST_F(Ros2ProfileTest, EveryPublishedTopicDecodesWithFoxgloveToTheNativeTelemetryOfTheSameTick) {
  assert_loopback_only();
  Harness h(76);
  const std::string arm = ros_arm(76);
  auto daemon = h.start_daemon(arm, {"--dds-reliable-telemetry"});
  Native native(h.domain(), arm);
  ASSERT_EQ(h.ctl(arm, {"enable"}).code, 0);
  ASSERT_TRUE(h.wait_state(arm, "enabled", 10000));

  constexpr int kSamples = 300;
  const std::string js = "sensor_msgs/msg/JointState";
  struct Capture {
    std::string name, type;
    std::vector<std::string> extra;
    std::unique_ptr<rt::ChildProcess> child;
    std::string file;
  };
  std::vector<Capture> caps;
  caps.push_back({"measured_js", js, {"--count", std::to_string(kSamples)}, nullptr, ""});
  caps.push_back({"setpoint_js", js, {"--count", std::to_string(kSamples)}, nullptr, ""});
  caps.push_back({"measured_cp",
                  "geometry_msgs/msg/PoseStamped",
                  {"--count", std::to_string(kSamples)},
                  nullptr,
                  ""});
  caps.push_back({"operating_state",
                  "crtk_msgs/msg/OperatingState",
                  {"--count", "1", "--transient-local"},
                  nullptr,
                  ""});

  for (Capture& c : caps) {
    c.file = h.dir() + "/" + c.name + ".txt";
    std::vector<std::string> extra{"--out", c.file, "--duration-s", "30", "--first-s", "20"};
    extra.insert(extra.end(), c.extra.begin(), c.extra.end());
    c.child = std::make_unique<rt::ChildProcess>(
        tap_args(h, "capture", topic(arm, c.name), c.type, extra), c.file + ".log");
  }
  // The native side meanwhile, until every capture ended (and a little after, for the last ticks).
  const auto end = std::chrono::steady_clock::now() + 40s;
  bool all_done = false;
  while (!all_done && std::chrono::steady_clock::now() < end) {
    native.poll_for(20ms);
    all_done = true;
    for (Capture& c : caps) all_done = all_done && c.child->wait_exit(0).has_value();
  }
  native.poll_for(300ms);
  for (Capture& c : caps) {
    ASSERT_EQ(c.child->wait_exit(1000), 0) << c.name << ": " << c.child->output();
  }

  // Nearest native tick within a quarter period (the stamps are the same tick's CLOCK_REALTIME).
  auto at = [](const auto& map, std::int64_t t) -> const auto* {
    using V = typename std::decay_t<decltype(map)>::mapped_type;
    const V* best = nullptr;
    std::int64_t best_d = 250'000;
    for (auto it = map.lower_bound(t - 250'000); it != map.end() && it->first <= t + 250'000;
         ++it) {
      const std::int64_t d = std::llabs(it->first - t);
      if (d < best_d) {
        best_d = d;
        best = &it->second;
      }
    }
    return best;
  };

  // measured_js: position, velocity, effort of JointTelemetry.
  const auto measured = decode(h, js, caps[0].file);
  ASSERT_EQ(measured.size(), static_cast<std::size_t>(kSamples));
  int matched = 0;
  for (const json& d : measured) {
    ASSERT_FALSE(d["trailing_bytes"].get<bool>()) << d.dump();
    const json& m = d["message"];
    EXPECT_EQ(m["header"]["frame_id"], arm + "_base");
    EXPECT_EQ(m["name"].get<std::vector<std::string>>(), kJoints);
    const Tick* t = at(native.ticks, stamp_ns(m["header"]));
    if (t == nullptr) continue;
    ++matched;
    EXPECT_EQ(t->names, kJoints);
    for (std::size_t j = 0; j < kJoints.size(); ++j) {
      EXPECT_EQ(number(m["position"][j]), t->position[j]) << "tick " << t->tick;
      EXPECT_EQ(number(m["velocity"][j]), t->velocity[j]) << "tick " << t->tick;
      EXPECT_EQ(number(m["effort"][j]), t->effort[j]) << "tick " << t->tick;
    }
  }
  // Both reliable: every measured_js sample has its native tick.
  EXPECT_EQ(matched, kSamples) << native.ticks.size() << " native ticks";

  // setpoint_js: position and velocity of JointSetpoint (best effort: the ticks it delivered).
  const auto setpoint = decode(h, js, caps[1].file);
  ASSERT_EQ(setpoint.size(), static_cast<std::size_t>(kSamples));
  int sp_matched = 0;
  for (const json& d : setpoint) {
    const json& m = d["message"];
    EXPECT_EQ(m["header"]["frame_id"], arm + "_base");
    EXPECT_EQ(m["name"].get<std::vector<std::string>>(), kJoints);
    const Setpoint* s = at(native.setpoints, stamp_ns(m["header"]));
    if (s == nullptr) continue;
    ++sp_matched;
    for (std::size_t j = 0; j < kJoints.size(); ++j) {
      EXPECT_EQ(number(m["position"][j]), s->position[j]);
      EXPECT_EQ(number(m["velocity"][j]), s->velocity[j]);
    }
  }
  EXPECT_GT(sp_matched, kSamples / 2) << "too few setpoint_js ticks matched a native setpoint";

  // measured_cp: the tool tip of Table 1's chain at the native telemetry's joint positions (link
  // side where the tick has it).
  plant::PlantConfig pc = plant::laparoscopic_arm_defaults();
  pc.scenario.tracked = {10, 11};
  plant::ToolTip tip(pc);
  const auto poses = decode(h, "geometry_msgs/msg/PoseStamped", caps[2].file);
  ASSERT_EQ(poses.size(), static_cast<std::size_t>(kSamples));
  int cp_matched = 0;
  for (const json& d : poses) {
    const json& m = d["message"];
    EXPECT_EQ(m["header"]["frame_id"], arm + "_base");
    const Tick* t = at(native.ticks, stamp_ns(m["header"]));
    if (t == nullptr) continue;
    ++cp_matched;
    std::vector<double> q(kJoints.size());
    for (std::size_t j = 0; j < q.size(); ++j) {
      q[j] = t->link_source[j] != 0 ? t->link_position[j] : t->position[j];
    }
    const Eigen::Isometry3d want = tip.pose(q);
    const json& p = m["pose"]["position"];
    EXPECT_NEAR(number(p["x"]), want.translation().x(), 1e-12);
    EXPECT_NEAR(number(p["y"]), want.translation().y(), 1e-12);
    EXPECT_NEAR(number(p["z"]), want.translation().z(), 1e-12);
    const json& o = m["pose"]["orientation"];
    const Eigen::Quaterniond got(number(o["w"]), number(o["x"]), number(o["y"]), number(o["z"]));
    EXPECT_NEAR(got.norm(), 1.0, 1e-12);
    EXPECT_NEAR(std::abs(got.dot(Eigen::Quaterniond(want.rotation()).normalized())), 1.0, 1e-12);
  }
  EXPECT_EQ(cp_matched, kSamples);

  // operating_state (latched): what the native status says, in CRTK's words.
  const auto state = decode(h, "crtk_msgs/msg/OperatingState", caps[3].file);
  ASSERT_EQ(state.size(), 1u);
  EXPECT_EQ(state[0]["message"]["state"], "ENABLED");
  EXPECT_EQ(state[0]["message"]["is_homed"], true);
  EXPECT_EQ(state[0]["message"]["is_busy"], false);
  EXPECT_EQ(h.state(arm), "enabled");
  stop_daemon(*daemon);
}

TEST_F(Ros2ProfileTest, CommandsEncodedWithFoxgloveMoveTheArmAndMalformedOnesChangeNothing) {
  assert_loopback_only();
  Harness h(77);
  const std::string arm = ros_arm(77);
  // A stream deadline of 0.2 s: long enough that the tap (an ordinary process) is not
  // descheduled past it on a busy machine, short enough that a sample carrying the ramp's
  // velocity could still stop inside the soft limits if the stream went quiet (the gate's
  // stoppability check coasts for the deadline).
  auto daemon = h.start_daemon(arm, {"--dds-reliable-telemetry", "--config", h.stream_config(0.2)});
  Native native(h.domain(), arm);
  const std::string ss = "crtk_msgs/msg/StringStamped";
  const std::string js = "sensor_msgs/msg/JointState";
  ASSERT_EQ(h.state(arm), "disabled");

  // enable, as a ROS 2 node sends it.
  std::size_t r0 = native.replies.size();
  send(h, arm, "state_command", ss,
       encode(h, "enable", ss, {json{{"t_ns", 0}, {"message", state_command("enable")}}}));
  auto reply = native.wait_reply(native.replies, "ros2/state_command/", r0, 10s);
  ASSERT_TRUE(reply);
  EXPECT_EQ(reply->outcome, static_cast<int>(trocar_v1_OUTCOME_SUCCEEDED)) << reply->text;
  ASSERT_TRUE(h.wait_state(arm, "enabled", 10000));
  native.poll_for(200ms);
  ASSERT_FALSE(native.setpoints.empty());
  auto setpoint = [&] { return native.setpoints.rbegin()->second.position; };
  const std::vector<double> rest = setpoint();

  // A servo_jp stream: joint_10 0.02 rad along a cosine ramp over 0.6 s at 500 Hz with its
  // velocity, joint_11 held, stamped as a ROS 2 console stamps them (header.stamp = its sampling
  // instant, CLOCK_REALTIME): the tap sends sample i at start + i·2 ms, and the daemon judges
  // each step over the stamps, not over its receipt times.
  std::vector<json> servo;
  constexpr int kServo = 300;
  constexpr double kRise = 0.02, kDt = 0.002;
  const double duration = (kServo - 1) * kDt;
  const std::int64_t start = dds_time() + 3'000'000'000;  // the tap started and matched by then
  for (int i = 0; i < kServo; ++i) {
    const double phase = M_PI * i / (kServo - 1);
    const double p = rest[0] + kRise * 0.5 * (1 - std::cos(phase));
    const double v = kRise * 0.5 * std::sin(phase) * M_PI / duration;
    const std::int64_t t = static_cast<std::int64_t>(i) * 2'000'000;
    servo.push_back(
        json{{"t_ns", t}, {"message", joint_state(kJoints, {p, rest[1]}, {v, 0.0}, start + t)}});
  }
  send(h, arm, "servo_jp", js, encode(h, "servo", js, servo),
       std::vector<std::string>{"--start-realtime-ns", std::to_string(start)});
  native.poll_for(300ms);
  std::uint64_t followed = 0;
  for (const auto& [stamp, t] : native.ticks) followed += t.stream_sequence_number != 0;
  EXPECT_GT(followed, kServo / 2u) << "ticks that followed a servo_jp sample";
  for (std::size_t i = 0; i < native.replies.size(); ++i) {
    EXPECT_NE(native.replies[i].id.rfind("ros2/servo_jp/", 0), 0u)
        << "a servo_jp sample was refused: " << native.replies[i].text;
  }
  // After the stream's deadline the arm holds where the stream ended.
  native.poll_for(1500ms);
  EXPECT_NEAR(setpoint()[0], rest[0] + kRise, 1e-3);
  EXPECT_NEAR(setpoint()[1], rest[1], 1e-9);

  // move_jp back to rest.
  std::size_t s0 = native.statuses.size();
  send(h, arm, "move_jp", js,
       encode(h, "move", js,
              {json{{"t_ns", 0}, {"message", joint_state(kJoints, {rest[0], rest[1]})}}}));
  auto moved = native.wait_reply(native.statuses, "ros2/move_jp/", s0, 10s);
  ASSERT_TRUE(moved);
  EXPECT_NE(moved->outcome, static_cast<int>(trocar_v1_OUTCOME_REJECTED)) << moved->text;
  const auto move_end = std::chrono::steady_clock::now() + 15s;
  while (std::chrono::steady_clock::now() < move_end && std::abs(setpoint()[0] - rest[0]) > 1e-9) {
    native.poll_for(50ms);
  }
  EXPECT_NEAR(setpoint()[0], rest[0], 1e-9) << "move_jp did not bring joint_10 back";
  native.poll_for(1000ms);  // the move ends; the arm holds

  // Malformed samples: each refused with its reason, none changes the arm.
  struct Bad {
    std::string name, topic, type;
    json item;
    std::string reply_prefix;  // "" when Cyclone drops it (no id survives to answer)
    unsigned code;
    std::string text;
  };
  const std::vector<Bad> bad{
      {"unknown_command", "state_command", ss, json{{"t_ns", 0}, {"message", state_command("fly")}},
       "ros2/state_command/", 110, "fly"},
      {"short_buffer", "state_command", ss,
       json{{"t_ns", 0}, {"message", state_command("disable")}, {"truncate", 14}}, "", 0, ""},
      {"wrong_lengths", "servo_jp", js,
       json{{"t_ns", 0}, {"message", joint_state(kJoints, {rest[0]})}}, "ros2/servo_jp/", 0,
       "position"},
      {"nan", "servo_jp", js,
       json{{"t_ns", 0}, {"message", joint_state(kJoints, {"NaN", rest[1]})}}, "ros2/servo_jp/", 0,
       "finite"},
      {"nan_move", "move_jp", js,
       json{{"t_ns", 0}, {"message", joint_state(kJoints, {rest[0], "NaN"})}}, "ros2/move_jp/", 0,
       "finite"},
  };
  for (const Bad& b : bad) {
    SCOPED_TRACE(b.name);
    native.poll_for(100ms);
    ASSERT_FALSE(native.setpoints.empty());
    const std::vector<double> before = native.setpoints.rbegin()->second.position;
    const std::uint64_t malformed_before = native.malformed;
    auto& list = b.topic == "move_jp" ? native.statuses : native.replies;
    const std::size_t from = list.size();
    send(h, arm, b.topic, b.type, encode(h, b.name, b.type, {b.item}));
    if (b.reply_prefix.empty()) {
      native.poll_for(1000ms);
      EXPECT_EQ(native.malformed, malformed_before + 1) << "ArmStatus.samples_malformed";
      EXPECT_FALSE(native.wait_reply(native.replies, "ros2/state_command/", from, 200ms));
    } else {
      auto r = native.wait_reply(list, b.reply_prefix, from, 10s);
      ASSERT_TRUE(r) << "no reply " << b.reply_prefix << "*";
      EXPECT_EQ(r->outcome, static_cast<int>(trocar_v1_OUTCOME_REJECTED)) << r->text;
      if (b.code != 0) {
        EXPECT_EQ(r->code, b.code) << r->text;
      }
      EXPECT_NE(r->code, 0u) << r->text;
      EXPECT_NE(r->text.find(b.text), std::string::npos) << r->text;
      native.poll_for(300ms);
    }
    // Nothing changed: still enabled, and the arm holds the same set point.
    EXPECT_EQ(h.state(arm), "enabled");
    EXPECT_EQ(native.setpoints.rbegin()->second.position, before);
  }
  stop_daemon(*daemon);
}

}  // namespace
}  // namespace trocar::integration
