// Bounded soak of the real trocard process.
//
// trocard runs on the sim backend (its shipped config, with trajectory.max_points lowered to 256
// so that "too many points" is reachable inside the IDL's 1024-point bound) on a loopback domain
// of its own. This process is its only client (plus the trocarctl it kills on purpose) and, for
// TROCAR_SOAK_SECONDS (whole test; --soak-seconds overrides), sends a stream drawn from
// TROCAR_SOAK_SEED of:
//   - valid trajectories (smooth, well inside the limits; one or both joints, quintic/cubic/
//     positions-only), some left to finish, most replaced, cancelled or held by what follows;
//   - invalid ones, one per rejection class (wire: NaN, empty, no joints, bad time, wrong arm,
//     size mismatch; semantic: non-increasing times, position/velocity/acceleration limits,
//     unknown and duplicate joints, too many points) and reuses of an id still in flight;
//   - commands: enable, disable, hold, cancel, reset, set mode pd/adaptive/computed_torque;
//   - the faults a client can reach: e-stop (quick stop, latched; reset, enable), a trajectory
//     that passes validation but asks more than 5 N·m can give (the daemon aborts it on path
//     tolerance), a client killed mid-trajectory (the daemon holds, publisher_lost), and one RT
//     stall of the loop (--test-stall-at-tick of trocard-fault-hooks, the test build of trocard).
//     The sim backend's own fault injection (drive faults, stale feedback) is an in-process API
//     that no client can reach, so it is not used here.
// It asserts: trocard never dies and exits 0 on SIGTERM at the end; its RSS (VmRSS, sampled
// every 2 s) grows by less than kRssBound after the first 20 % of the run; every trajectory got
// exactly one outcome and every command exactly one reply (matched by id), each refusal with its
// reason; the daemon's ArmStatus counters equal what this client saw.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <map>
#include <random>
#include <regex>

#include "harness.hpp"
#include "trocar/ctl/client.hpp"
#include "trocar/dds/convert.hpp"
#include "trocar/dds/endpoint.hpp"
#include "trocar/dds/participant.hpp"
#include "trocar/dds/qos.hpp"

namespace trocar::soak {
namespace {

using integration::now_ms;
using integration::Process;

// Set by main() from --soak-seconds / --soak-seed (else the environment, else the defaults).
double g_soak_seconds = 0.0;
std::uint64_t g_seed = 0;
bool g_seed_given = false;

constexpr double kDefaultSoakSeconds = 60.0;
constexpr std::uint64_t kDefaultSeed = 20261212;
#ifdef TROCAR_SANITIZED
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif
// RSS growth allowed after the first 20 % of the run. Everything the daemon needs is
// preallocated at start, so a steady run must be flat up to allocator noise; ASan's quarantine
// (bounded below with quarantine_size_mb) keeps freed blocks for a while and needs more room.
constexpr std::int64_t kRssBoundKiB = kSanitized ? 16 * 1024 : 2 * 1024;
constexpr std::int64_t kRssPeriodMs = 2000;
// Time kept at the end of the run for the drain, the final counters and the controlled stop.
constexpr std::int64_t kEndReserveMs = 5000;

double env_double(const char* name, double fallback) {
  const char* v = std::getenv(name);
  return v != nullptr && *v != '\0' ? std::atof(v) : fallback;
}

std::int64_t rss_kib(pid_t pid) {
  const std::string status = integration::read_file("/proc/" + std::to_string(pid) + "/status");
  const auto k = status.find("VmRSS:");
  if (k == std::string::npos) return -1;
  return std::atoll(status.c_str() + k + 6);
}

bool starts_with(const std::string& s, const std::string& prefix) {
  return s.rfind(prefix, 0) == 0;
}

/// One trajectory id as this client saw it.
struct Track {
  std::string klass;   ///< "valid", an invalid class, "fault" or "external" (trocarctl's).
  std::string expect;  ///< the refusal's stable name for an invalid class.
  bool wire = false;   ///< refused on the wire (before the arm's state matters).
  int accepted = 0;    ///< ACCEPTED statuses (accept, first tick, progress).
  std::vector<dds::Reply> finals;
  int late_accepted = 0;    ///< ACCEPTED statuses after the final one (must stay 0).
  int duplicates_sent = 0;  ///< samples that reused this id while it was in flight.
  int duplicate_refusals = 0;
  /// Samples sent as duplicates that reached the daemon after the trajectory under this id had
  /// ended (a slow, sanitized daemon can abort one before its 0.3 s are up): an id whose
  /// trajectory has ended may be reused, so the daemon rightly took each as a trajectory of its
  /// own, with its own outcome. Told apart by its ACCEPTED coming after the id's last final.
  int reuses = 0;
};

struct PendingCommand {
  dds::CommandKind kind = dds::CommandKind::kHold;
  std::vector<dds::Reply> replies;
};

struct Totals {
  int valid = 0, invalid = 0, duplicate = 0, fault = 0;
  int estops = 0, aggressive = 0, clients_killed = 0;
  std::map<std::string, int> exact_reason;  ///< invalid class → refusals with exactly its reason.
  std::map<std::string, int> sent_class;
};

class SoakRun {
 public:
  SoakRun(std::string arm, int domain)
      : arm_(std::move(arm)),
        participant_(dds::ParticipantOptions{static_cast<dds_domainid_t>(domain),
                                             integration::kLoopbackConfig}),
        command_topic_(participant_),
        reply_topic_(participant_),
        trajectory_topic_(participant_),
        status_topic_(participant_),
        arm_topic_(participant_),
        command_writer_(participant_, command_topic_,
                        dds::command_qos(arm_, std::chrono::milliseconds(250))),
        reply_reader_(participant_, reply_topic_, dds::reply_qos(arm_)),
        trajectory_writer_(participant_, trajectory_topic_,
                           dds::trajectory_qos(arm_, std::chrono::milliseconds(250))),
        status_reader_(participant_, status_topic_, dds::reply_qos(arm_)),
        arm_reader_(participant_, arm_topic_, dds::arm_status_qos(arm_)) {}

  bool wait_matched(std::int64_t timeout_ms) {
    const std::int64_t end = now_ms() + timeout_ms;
    while (now_ms() < end) {
      if (command_writer_.publication_matched().current_count > 0 &&
          reply_reader_.subscription_matched().current_count > 0 &&
          trajectory_writer_.publication_matched().current_count > 0 &&
          status_reader_.subscription_matched().current_count > 0) {
        return true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return false;
  }

  /// Takes everything that arrived; samples the daemon's RSS when due.
  void pump() {
    (void)status_reader_.take(
        [&](const dds::TrajectoryStatusSample& s, const dds_sample_info_t&) {
          auto r = dds::from_sample(s);
          if (!r) {
            ++malformed_;
            return;
          }
          on_status(r.value());
        },
        256);
    (void)reply_reader_.take(
        [&](const dds::CommandReplySample& s, const dds_sample_info_t&) {
          auto r = dds::from_sample(s);
          if (!r) {
            ++malformed_;
            return;
          }
          const auto it = commands_.find(r.value().id);
          if (it == commands_.end()) {
            ++foreign_replies_;
            return;
          }
          it->second.replies.push_back(std::move(r.value()));
        },
        256);
    (void)arm_reader_.take([&](const dds::ArmStatusSample& s, const dds_sample_info_t&) {
      auto r = dds::from_sample(s);
      if (!r) {
        ++malformed_;
        return;
      }
      status_ = std::move(r.value());
      ++states_seen_[dds::to_string(status_->state)];
    });
    if (daemon_pid_ > 0 && now_ms() >= next_rss_ms_) {
      rss_.emplace_back(now_ms() - start_ms_, rss_kib(daemon_pid_));
      next_rss_ms_ += kRssPeriodMs;
    }
  }

  void pump_for(std::int64_t ms) {
    const std::int64_t end = now_ms() + ms;
    do {
      pump();
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    } while (now_ms() < end);
  }

  template <class Pred>
  bool pump_until(Pred pred, std::int64_t timeout_ms) {
    const std::int64_t end = now_ms() + timeout_ms;
    for (;;) {
      pump();
      if (pred()) return true;
      if (now_ms() > end) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }

  /// Sends a command and waits (bounded) for its reply. @return the reply, if one came.
  std::optional<dds::Reply> command(dds::CommandKind kind,
                                    control::ControlMode mode = control::ControlMode::kPd) {
    dds::CommandRequest req;
    req.request_id = "soak-cmd-" + std::to_string(++command_counter_);
    req.kind = kind;
    req.mode = mode;
    dds::Sample<dds::CommandSample> s;
    dds::to_sample(arm_, req, *s);
    commands_[req.request_id].kind = kind;
    ++commands_sent_;
    EXPECT_EQ(command_writer_.write(*s), DDS_RETCODE_OK);
    const auto& pc = commands_[req.request_id];
    if (!pump_until([&] { return !pc.replies.empty(); }, 5000)) return std::nullopt;
    return pc.replies.front();
  }

  /// Sends `t` under a new id (or `id`), built with the client's converter; `corrupt` may then
  /// change the wire sample (what trocarctl would never send).
  std::string send(const trajectory::JointTrajectory& t, const std::string& klass,
                   const std::string& expect, bool wire,
                   const std::function<void(dds::JointTrajectorySample&)>& corrupt = {},
                   std::string id = {}, const std::string& arm_field = {}) {
    const bool duplicate = !id.empty();
    if (id.empty()) id = "soak-traj-" + std::to_string(++trajectory_counter_);
    dds::TrajectoryRequest req{id, t};
    dds::Sample<dds::JointTrajectorySample> s;
    dds::to_sample(arm_field.empty() ? arm_ : arm_field, req, *s);
    if (corrupt) corrupt(*s);
    Track& tr = tracks_[id];
    if (duplicate) {
      ++tr.duplicates_sent;
    } else {
      tr.klass = klass;
      tr.expect = expect;
      tr.wire = wire;
    }
    ++trajectories_sent_;
    EXPECT_EQ(trajectory_writer_.write(*s), DDS_RETCODE_OK) << id;
    return id;
  }

  /// Waits for the first status of `id` (accepted or its final). @return whether it came.
  bool wait_answered(const std::string& id, std::int64_t timeout_ms = 5000) {
    const Track& t = tracks_[id];
    const int dups = t.duplicates_sent;
    return pump_until(
        [&] {
          if (dups > 0) return t.duplicate_refusals + t.reuses >= dups;
          return t.accepted > 0 || !t.finals.empty();
        },
        timeout_ms);
  }

  bool wait_final(const std::string& id, std::int64_t timeout_ms) {
    const Track& t = tracks_[id];
    return pump_until([&] { return !t.finals.empty(); }, timeout_ms);
  }

  /// Ids accepted and not yet ended (mine and trocarctl's).
  [[nodiscard]] std::vector<std::string> in_flight() const {
    std::vector<std::string> v;
    for (const auto& [id, t] : tracks_) {
      if (t.accepted > 0 && t.finals.size() <= static_cast<std::size_t>(t.reuses)) {
        v.push_back(id);
      }
    }
    return v;
  }

  [[nodiscard]] const std::optional<dds::ArmState>& status() const { return status_; }
  [[nodiscard]] bool torque_on() const {
    return status_ && (status_->state == dds::SupervisorState::kEnabled ||
                       status_->state == dds::SupervisorState::kTracking ||
                       status_->state == dds::SupervisorState::kHolding);
  }

  void set_daemon(pid_t pid, std::int64_t start_ms) {
    daemon_pid_ = pid;
    start_ms_ = start_ms;
    next_rss_ms_ = now_ms();
  }

  const std::string arm_;
  std::map<std::string, Track> tracks_;
  std::map<std::string, PendingCommand> commands_;
  std::vector<std::pair<std::int64_t, std::int64_t>> rss_;  ///< (ms since start, KiB)
  std::map<std::string, int> states_seen_;
  int trajectories_sent_ = 0;
  int commands_sent_ = 0;
  int malformed_ = 0;
  int foreign_replies_ = 0;

 private:
  void on_status(dds::Reply r) {
    Track& t = tracks_[r.id];
    if (t.klass.empty()) t.klass = "external";
    if (ctl::is_duplicate_refusal(r) && t.duplicates_sent > t.duplicate_refusals + t.reuses) {
      ++t.duplicate_refusals;  // about the sample that reused the id, not the trajectory
      return;
    }
    if (r.outcome == dds::Outcome::kAccepted) {
      if (t.finals.size() > static_cast<std::size_t>(t.reuses)) {  // the id's trajectory ended
        if (t.duplicates_sent > t.duplicate_refusals + t.reuses) {
          ++t.reuses;
        } else {
          ++t.late_accepted;
        }
      }
      ++t.accepted;
      return;
    }
    // A reuse refused outright (the arm off, the slots full) has no ACCEPTED before its final.
    if (t.finals.size() > static_cast<std::size_t>(t.reuses) &&
        t.duplicates_sent > t.duplicate_refusals + t.reuses) {
      ++t.reuses;
    }
    t.finals.push_back(std::move(r));
  }

  dds::Participant participant_;
  dds::Topic<dds::CommandSample> command_topic_;
  dds::Topic<dds::CommandReplySample> reply_topic_;
  dds::Topic<dds::JointTrajectorySample> trajectory_topic_;
  dds::Topic<dds::TrajectoryStatusSample> status_topic_;
  dds::Topic<dds::ArmStatusSample> arm_topic_;
  dds::Writer<dds::CommandSample> command_writer_;
  dds::Reader<dds::CommandReplySample> reply_reader_;
  dds::Writer<dds::JointTrajectorySample> trajectory_writer_;
  dds::Reader<dds::TrajectoryStatusSample> status_reader_;
  dds::Reader<dds::ArmStatusSample> arm_reader_;
  std::optional<dds::ArmState> status_;
  std::uint64_t command_counter_ = 0;
  std::uint64_t trajectory_counter_ = 0;
  pid_t daemon_pid_ = -1;
  std::int64_t start_ms_ = 0;
  std::int64_t next_rss_ms_ = 0;
};

/// The seeded generator of the stream.
class Stream {
 public:
  explicit Stream(std::uint64_t seed) : rng_(seed) {}

  double uniform(double lo = 0.0, double hi = 1.0) {
    return std::uniform_real_distribution<double>(lo, hi)(rng_);
  }
  int pick(int n) { return std::uniform_int_distribution<int>(0, n - 1)(rng_); }
  bool chance(double p) { return uniform() < p; }

  /// Smooth and well inside every limit: |Δp| ≤ 0.4 rad per segment of 0.3–0.8 s within
  /// ±0.8 rad (soft limits ±1.2), so |v| ≲ 2.5 rad/s and |a| ≲ 30 rad/s² (limits 10, 500).
  trajectory::JointTrajectory valid() {
    trajectory::JointTrajectory t;
    switch (pick(3)) {
      case 0:
        t.joint_names = {"joint_10"};
        break;
      case 1:
        t.joint_names = {"joint_11"};
        break;
      default:
        t.joint_names = chance(0.5) ? std::vector<std::string>{"joint_10", "joint_11"}
                                    : std::vector<std::string>{"joint_11", "joint_10"};
    }
    const std::size_t n = t.joint_names.size();
    const int points = 1 + pick(5);
    const int fields = pick(3);  // 0 positions only, 1 + velocities, 2 + accelerations
    std::vector<double> p(n);
    for (auto& x : p) x = uniform(-0.3, 0.3);
    double time = 0.0;
    for (int i = 0; i < points; ++i) {
      trajectory::TrajectoryPoint q;
      time += uniform(0.3, 0.8);
      q.time_from_start = time;
      for (auto& x : p) x = std::clamp(x + uniform(-0.4, 0.4), -0.8, 0.8);
      q.positions = p;
      const bool last = i + 1 == points;
      if (fields >= 1) {
        for (std::size_t j = 0; j < n; ++j) q.velocities.push_back(last ? 0.0 : uniform(-0.3, 0.3));
      }
      if (fields == 2) q.accelerations.assign(n, 0.0);
      t.points.push_back(std::move(q));
    }
    return t;
  }

  /// Within the validation limits (|v| ≤ 9.4 < 10 rad/s, |a| ≤ 289 < 500 rad/s²) but beyond what
  /// max_torque = 5 N·m gives the end effector: after a calm 0.5 s segment to rest at 0 (from
  /// wherever the desired state is), ±0.5 rad swings in 0.1 s quintic segments. The tracking
  /// error grows past path_tolerance (0.2 rad): the daemon aborts the motion.
  trajectory::JointTrajectory aggressive() {
    trajectory::JointTrajectory t;
    t.joint_names = {"joint_10", "joint_11"};
    t.points.push_back({{0.0, 0.0}, {0.0, 0.0}, {0.0, 0.0}, 0.5});
    double time = 0.5;
    for (int i = 0; i < 8; ++i) {
      trajectory::TrajectoryPoint q;
      time += 0.1;
      q.time_from_start = time;
      const double p = (i % 2 == 0) ? 0.5 : 0.0;
      q.positions = {p, p};
      q.velocities = {0.0, 0.0};
      q.accelerations = {0.0, 0.0};
      t.points.push_back(std::move(q));
    }
    return t;
  }

 private:
  std::mt19937_64 rng_;
};

trajectory::JointTrajectory one_point(std::vector<std::string> names, std::vector<double> p,
                                      double time) {
  trajectory::JointTrajectory t;
  t.joint_names = std::move(names);
  t.points.push_back({std::move(p), {}, {}, time});
  return t;
}

/// Sends one invalid trajectory of a random class. @return its id.
std::string send_invalid(SoakRun& run, Stream& s, Totals& totals) {
  using Sample = dds::JointTrajectorySample;
  const int k = s.pick(13);
  std::string id;
  std::string klass;
  auto go = [&](const std::string& c, const trajectory::JointTrajectory& t,
                const std::string& expect, bool wire,
                const std::function<void(Sample&)>& corrupt = {},
                const std::string& arm_field = {}) {
    klass = c;
    id = run.send(t, c, expect, wire, corrupt, {}, arm_field);
  };
  switch (k) {
    case 0: {
      auto t = one_point({"joint_10"}, {0.1}, 1.0);
      t.points.push_back({{0.2}, {}, {}, s.chance(0.5) ? 1.0 : 0.5});
      go("times", t, "non_increasing_time", false);
      break;
    }
    case 1:
      go("zero_time", one_point({"joint_11"}, {0.1}, 0.0), "non_increasing_time", false);
      break;
    case 2:
      go("position", one_point({"joint_10"}, {s.chance(0.5) ? 1.3 : -1.35}, 2.0), "position_limit",
         false);
      break;
    case 3: {
      auto t = one_point({"joint_11"}, {0.1}, 1.0);
      t.points[0].velocities = {12.0};
      go("velocity", t, "velocity_limit", false);
      break;
    }
    case 4: {
      auto t = one_point({"joint_10"}, {0.1}, 1.0);
      t.points[0].velocities = {0.0};
      t.points[0].accelerations = {900.0};
      go("acceleration", t, "acceleration_limit", false);
      break;
    }
    case 5:
      go("unknown_joint", one_point({"joint_99"}, {0.1}, 1.0), "unknown_joint", false);
      break;
    case 6:
      go("duplicate_joint", one_point({"joint_10", "joint_10"}, {0.1, 0.1}, 1.0), "duplicate_joint",
         false);
      break;
    case 7: {
      trajectory::JointTrajectory t;
      t.joint_names = {"joint_10"};
      for (int i = 0; i < 300; ++i) t.points.push_back({{0.0}, {}, {}, 0.01 * (i + 1)});
      go("too_many_points", t, "too_many_points", false);
      break;
    }
    case 8:
      go("nan", one_point({"joint_10", "joint_11"}, {0.1, std::nan("")}, 1.0), "non_finite", true);
      break;
    case 9: {
      trajectory::JointTrajectory t;
      t.joint_names = {"joint_10"};
      go("empty", t, "empty", true);
      break;
    }
    case 10: {
      trajectory::JointTrajectory t;
      t.points.push_back({{}, {}, {}, 1.0});
      go("no_joints", t, "no_joints", true);
      break;
    }
    case 11:
      go("bad_time", one_point({"joint_10"}, {0.1}, 1.0), "bad_time", true,
         [](Sample& x) { x.points._buffer[0].time_from_start.nanosec = 2'000'000'000u; });
      break;
    default:
      if (s.chance(0.5)) {
        go("wrong_arm", one_point({"joint_10"}, {0.1}, 1.0), "wrong_arm", true, {},
           "soak-other-arm");
      } else {
        go("size_mismatch", one_point({"joint_10"}, {0.1, 0.2}, 1.0), "size_mismatch", true);
      }
  }
  ++totals.invalid;
  ++totals.sent_class[klass];
  return id;
}

dds::CommandKind random_command(Stream& s, const SoakRun& run, control::ControlMode& mode) {
  const auto state = run.status() ? run.status()->state : dds::SupervisorState::kDisabled;
  if (state == dds::SupervisorState::kDisabled && s.chance(0.7)) return dds::CommandKind::kEnable;
  if ((state == dds::SupervisorState::kFault || state == dds::SupervisorState::kEstop) &&
      s.chance(0.7)) {
    return dds::CommandKind::kReset;
  }
  const double u = s.uniform();
  if (u < 0.15) return dds::CommandKind::kEnable;
  if (u < 0.22) return dds::CommandKind::kDisable;
  if (u < 0.37) return dds::CommandKind::kHold;
  if (u < 0.52) return dds::CommandKind::kCancel;
  if (u < 0.62) return dds::CommandKind::kReset;
  mode = static_cast<control::ControlMode>(s.pick(3));
  return dds::CommandKind::kSetMode;
}

/// Brings the arm back to enabled after a fault or e-stop (reset, then enable; bounded).
void recover(SoakRun& run) {
  for (int attempt = 0; attempt < 20; ++attempt) {
    run.pump_for(100);
    if (run.torque_on()) return;
    const auto state = run.status() ? run.status()->state : dds::SupervisorState::kDisabled;
    if (state == dds::SupervisorState::kFault || state == dds::SupervisorState::kEstop) {
      (void)run.command(dds::CommandKind::kReset);
    } else {
      (void)run.command(dds::CommandKind::kEnable);
    }
  }
}

TEST(SoakTest, RandomTrafficLeavesTheDaemonAliveFlatInMemoryWithEveryRequestAnsweredOnce) {
  const std::int64_t test_start = now_ms();
  integration::assert_loopback_only();
  const double soak_s =
      g_soak_seconds > 0 ? g_soak_seconds : env_double("TROCAR_SOAK_SECONDS", kDefaultSoakSeconds);
  const std::uint64_t seed =
      g_seed_given ? g_seed
                   : (std::getenv("TROCAR_SOAK_SEED") != nullptr
                          ? std::strtoull(std::getenv("TROCAR_SOAK_SEED"), nullptr, 10)
                          : kDefaultSeed);
  ASSERT_GE(soak_s, 15.0) << "TROCAR_SOAK_SECONDS must leave room for start-up and the drain";
  std::printf("[ soak ] seed %llu (TROCAR_SOAK_SEED), %.0f s (TROCAR_SOAK_SECONDS)%s\n",
              static_cast<unsigned long long>(seed), soak_s, kSanitized ? ", sanitized build" : "");
  const std::int64_t drive_end =
      test_start + static_cast<std::int64_t>(soak_s * 1000.0) - kEndReserveMs;

  // Domain 100 (integration tests use 90–98): TROCAR_IT_DOMAIN_BASE moves it like theirs.
  integration::Harness h(10);
  const std::string arm = integration::arm_for();
  // The shipped sim config, with max_points lowered below the IDL bound (see the header).
  std::string config;
  {
    Process p({integration::kTrocard, "--print-default-config"}, h.dir() + "/default.yaml");
    ASSERT_EQ(p.wait_exit(10000).value_or(-1), 0);
    config = p.output();
  }
  const std::regex max_points("\n  max_points: [0-9]+\n");
  ASSERT_TRUE(std::regex_search(config, max_points)) << config;
  config = std::regex_replace(config, max_points, "\n  max_points: 256\n");
  // The ASan+UBSan build (-O1) cannot keep 1 ms: measured, 26790 ticks in 58 s with 24926
  // overruns, so the supervisor faults on max_consecutive_overruns all the time and nothing but
  // refusals is exercised. It runs at 4 ms, with the shipped plant file's control_period set to
  // match (substeps unchanged: RK4 at h = 0.4 ms, ω·h ≈ 0.12, still well inside its stability
  // region). The sanitizers look at memory, not timing; the plain build keeps the shipped 1 ms.
  const double period_s = kSanitized ? 0.004 : 0.001;
  if (kSanitized) {
    std::string plant = integration::read_file(TROCAR_SOAK_PLANT_FILE);
    const std::regex control_period("control_period: [0-9.e-]+");
    ASSERT_TRUE(std::regex_search(plant, control_period)) << TROCAR_SOAK_PLANT_FILE;
    plant = std::regex_replace(plant, control_period, "control_period: 0.004");
    const std::string plant_path = h.write("plant.yaml", plant);
    const std::regex period("\nperiod_s: [0-9.e-]+\n");
    const std::regex plant_file("plant_file: \"\"");
    ASSERT_TRUE(std::regex_search(config, period)) << config;
    ASSERT_TRUE(std::regex_search(config, plant_file)) << config;
    config = std::regex_replace(config, period, "\nperiod_s: 0.004\n");
    config = std::regex_replace(config, plant_file, "plant_file: \"" + plant_path + "\"");
  }
  const std::string config_path = h.write("soak.yaml", config);
  // One RT stall of 150 ms at 45 % of the run (the hidden test hook of trocard).
  const auto stall_tick = static_cast<std::uint64_t>(soak_s * 0.45 / period_s);
  if (kSanitized) {
    // Bounded quarantine: use-after-free is still caught for recent frees, and it fills in the
    // first 20 % of the run instead of growing RSS over the whole of it.
    const char* a = std::getenv("ASAN_OPTIONS");
    const std::string opts = std::string(a != nullptr ? a : "") + ":quarantine_size_mb=8";
    setenv("ASAN_OPTIONS", opts.c_str(), 1);
  }
  auto d = h.start_daemon(arm, {"--config", config_path, "--test-stall-at-tick",
                                std::to_string(stall_tick), "--test-stall-ms", "150"});
  ASSERT_TRUE(d->running()) << d->output();

  SoakRun run(arm, h.domain());
  ASSERT_TRUE(run.wait_matched(10000)) << "the soak client did not match trocard";
  run.set_daemon(d->pid(), test_start);
  run.pump_for(200);
  ASSERT_TRUE(run.status().has_value()) << "no ArmStatus";
  const std::uint64_t ticks_at_start = run.status()->counters.ticks;

  Stream s(seed);
  Totals totals;
  int stall_seen_overruns = -1;
  // Faults at fixed fractions of the drive phase, in turn.
  const std::int64_t drive_start = now_ms();
  const std::int64_t drive_ms = std::max<std::int64_t>(drive_end - drive_start, 1000);
  std::vector<std::int64_t> fault_at;
  for (double f : {0.12, 0.24, 0.36, 0.55, 0.67, 0.79, 0.90}) {
    fault_at.push_back(drive_start + static_cast<std::int64_t>(f * static_cast<double>(drive_ms)));
  }
  std::size_t next_fault = 0;
  // trocarctl's trajectory for the killed client: slow, 4 s, well inside the limits.
  const std::string slow_csv =
      h.write("slow.csv", "time_from_start,joint_10,joint_11\n2.0,0.2,-0.1\n4.0,-0.1,0.1\n");
  std::vector<std::unique_ptr<Process>> killed;

  ASSERT_TRUE(run.command(dds::CommandKind::kEnable).has_value());
  while (now_ms() < drive_end) {
    ASSERT_TRUE(d->running()) << "trocard died:\n" << d->output();
    run.pump();
    if (stall_seen_overruns < 0 && run.status() &&
        run.status()->counters.ticks > stall_tick + static_cast<std::uint64_t>(1.0 / period_s)) {
      stall_seen_overruns = static_cast<int>(run.status()->overruns);
    }
    // A fault takes up to ~6 s (recovery, the killed client's hold): none close to the end.
    if (next_fault < fault_at.size() && now_ms() >= fault_at[next_fault] &&
        drive_end - now_ms() > 6000) {
      const std::size_t kind = next_fault % 3;
      ++next_fault;
      ++totals.fault;
      recover(run);
      if (kind == 0) {
        // E-stop: always accepted, latched; reset is refused during the quick stop.
        const auto r = run.command(dds::CommandKind::kEstop);
        ASSERT_TRUE(r.has_value());
        EXPECT_EQ(r->outcome, dds::Outcome::kSucceeded) << r->reason_text;
        ++totals.estops;
        EXPECT_TRUE(run.pump_until(
            [&] { return run.status() && run.status()->state == dds::SupervisorState::kEstop; },
            2000));
        recover(run);
      } else if (kind == 1) {
        const std::string id = run.send(s.aggressive(), "fault", "", false);
        ++totals.aggressive;
        EXPECT_TRUE(run.wait_final(id, 5000)) << id;
        run.pump_for(300);
        recover(run);
      } else {
        // A client killed mid-trajectory: the daemon must hold and say why. trocarctl's send is
        // accepted even while a hold ramp still decelerates (it starts from the ramp's rest), but
        // one that replaces a running trajectory is stitched from that one's desired position
        // and velocity, and from a fast one near a limit the stitch leaves the soft limits (the
        // daemon rightly refuses it, position_limit; CI saw it once). So end what runs first.
        (void)run.command(dds::CommandKind::kCancel);
        EXPECT_TRUE(run.pump_until(
            [&] {
              return run.in_flight().empty() && run.status() &&
                     run.status()->active_trajectory_id.empty();
            },
            3000))
            << "the running trajectory did not end after cancel";
        auto p = h.ctl_background(arm, {"send", "--file", slow_csv, "--wait"});
        const auto tracked = [&] {
          for (const auto& id : run.in_flight()) {
            if (run.tracks_[id].klass == "external" && run.status() &&
                run.status()->active_trajectory_id == id) {
              return true;
            }
          }
          return p->wait_exit(0).has_value();
        };
        const bool tracking = run.pump_until(tracked, 8000) && !p->wait_exit(0).has_value();
        ASSERT_NE(p, nullptr);
        EXPECT_TRUE(tracking) << p->output();
        p->kill(SIGKILL);
        EXPECT_TRUE(p->wait_exit(5000).has_value());
        ++totals.clients_killed;
        EXPECT_TRUE(run.pump_until(
            [&] { return run.status() && run.status()->state == dds::SupervisorState::kHolding; },
            4000))
            << "no hold after the client was killed";
        killed.push_back(std::move(p));
      }
      continue;
    }
    const double u = s.uniform();
    if (u < 0.33) {
      const std::string id = run.send(s.valid(), "valid", "", false);
      ++totals.valid;
      EXPECT_TRUE(run.wait_answered(id)) << id;
      if (s.chance(0.3)) (void)run.wait_final(id, 6000);  // let some finish
    } else if (u < 0.53) {
      // With torque off the daemon answers "stopped" before it validates: switch it on first so
      // that each class meets its own check (valid trajectories cover the "stopped" path).
      if (!run.torque_on()) recover(run);
      const std::string id = send_invalid(run, s, totals);
      EXPECT_TRUE(run.wait_answered(id)) << id;
    } else if (u < 0.57) {
      // Reuse the id of the trajectory that was just accepted, while it surely is still in flight
      // (nothing else was sent since and it runs ≥ 0.3 s): refused (duplicate_id), the running
      // one goes on. (An id whose trajectory has ended may be reused; that is not a duplicate.)
      const std::string id = run.send(s.valid(), "valid", "", false);
      ++totals.valid;
      EXPECT_TRUE(run.wait_answered(id)) << id;
      const Track& t = run.tracks_[id];
      if (t.accepted > 0 && t.finals.empty()) {
        (void)run.send(s.valid(), "dup", "duplicate_id", false, {}, id);
        ++totals.duplicate;
        EXPECT_TRUE(run.wait_answered(id)) << id;
      }
    } else if (u < 0.90) {
      control::ControlMode mode = control::ControlMode::kPd;
      const dds::CommandKind kind = random_command(s, run, mode);
      EXPECT_TRUE(run.command(kind, mode).has_value()) << dds::to_string(kind);
    } else {
      run.pump_for(static_cast<std::int64_t>(s.uniform(50, 400)));
    }
  }

  // Drain: end what still runs, then every accepted trajectory must have its outcome.
  (void)run.command(dds::CommandKind::kCancel);
  if (!run.pump_until([&] { return run.in_flight().empty(); }, 2500)) {
    (void)run.command(dds::CommandKind::kDisable);
    EXPECT_TRUE(run.pump_until([&] { return run.in_flight().empty(); }, 2500));
  }
  run.pump_for(400);  // late duplicates would show up here; ArmStatus has caught up (0.1 s)
  ASSERT_TRUE(d->running()) << "trocard died:\n" << d->output();
  run.pump_for(0);
  ASSERT_TRUE(run.status().has_value());
  const dds::ArmState final_status = *run.status();

  // ---- every trajectory: exactly one outcome, refusals with their reason ----
  int succeeded = 0, aborted = 0, replaced = 0, cancelled = 0, rejected = 0, external = 0;
  int refused_valid = 0, refused_stitch = 0, dup_refusals = 0;
  for (const auto& [id, t] : run.tracks_) {
    if (t.klass == "external") ++external;
    EXPECT_EQ(t.finals.size(), 1u + static_cast<std::size_t>(t.reuses))
        << id << " (" << t.klass << ") got " << t.finals.size() << " outcomes, " << t.reuses
        << " reuse(s) of the id after it had ended";
    EXPECT_EQ(t.late_accepted, 0) << id << ": ACCEPTED after its outcome";
    EXPECT_EQ(t.duplicate_refusals + t.reuses, t.duplicates_sent) << id;
    dup_refusals += t.duplicate_refusals;
    // Each outcome: the trajectory's, and one per reuse of its id.
    for (const dds::Reply& f : t.finals) {
      switch (f.outcome) {
        case dds::Outcome::kSucceeded:
          ++succeeded;
          break;
        case dds::Outcome::kAborted:
          ++aborted;
          break;
        case dds::Outcome::kReplaced:
          ++replaced;
          break;
        case dds::Outcome::kCancelled:
          ++cancelled;
          break;
        case dds::Outcome::kRejected:
          ++rejected;
          break;
        case dds::Outcome::kAccepted:
          break;
      }
      if (f.outcome == dds::Outcome::kRejected) {
        EXPECT_NE(f.reason_code, 0) << id << ": " << f.reason_text;
        EXPECT_NE(f.reason_text.find(": "), std::string::npos) << id << ": " << f.reason_text;
      }
      if (!t.expect.empty() && t.klass != "dup") {
        // An invalid one is never accepted; a semantic class may meet the arm off first (stopped)
        // or every submission slot in flight (busy); the wire classes never depend on the state.
        EXPECT_EQ(f.outcome, dds::Outcome::kRejected) << id << " (" << t.klass << ")";
        EXPECT_EQ(t.accepted, 0) << id << " (" << t.klass << ") was accepted";
        if (starts_with(f.reason_text, t.expect + ":")) {
          ++totals.exact_reason[t.klass];
        } else {
          EXPECT_FALSE(t.wire) << id << " (" << t.klass << "): " << f.reason_text;
          EXPECT_TRUE(starts_with(f.reason_text, "stopped:") || starts_with(f.reason_text, "busy:"))
              << id << " (" << t.klass << "): " << f.reason_text;
        }
      }
      if (t.klass == "valid" && f.outcome == dds::Outcome::kRejected) {
        // A valid trajectory is refused only for the arm being off or the slots being full. One
        // sent while a hold ramp decelerates starts from the ramp's rest, so its stitch never
        // inherits the braking (K1, README.md); the summary still counts refusals on the stitch.
        if (f.reason_text.find("on the way from the current desired state") != std::string::npos) {
          ++refused_stitch;
        } else {
          ++refused_valid;
        }
        EXPECT_TRUE(starts_with(f.reason_text, "stopped:") || starts_with(f.reason_text, "busy:"))
            << id << ": " << f.reason_text;
      }
      if (t.klass == "external") {
        // trocarctl's trajectory, killed mid-move: aborted for the lost publisher.
        EXPECT_EQ(f.outcome, dds::Outcome::kAborted) << id << ": " << f.reason_text;
        EXPECT_EQ(f.reason_code, 106) << id << ": " << f.reason_text;
      }
    }
  }
  for (const auto& [klass, n] : totals.sent_class) {
    EXPECT_GT(totals.exact_reason[klass], 0)
        << klass << ": none of " << n << " was refused with its own reason";
  }
  EXPECT_EQ(external, totals.clients_killed);

  // ---- every command: exactly one reply, refusals with their reason ----
  int cmd_ok = 0, cmd_refused = 0;
  std::map<std::string, int> refusal_names;
  for (const auto& [id, c] : run.commands_) {
    EXPECT_EQ(c.replies.size(), 1u) << id << " (" << dds::to_string(c.kind) << ")";
    if (c.replies.empty()) continue;
    const dds::Reply& r = c.replies.front();
    if (r.outcome == dds::Outcome::kSucceeded) {
      ++cmd_ok;
    } else {
      ++cmd_refused;
      EXPECT_EQ(r.outcome, dds::Outcome::kRejected) << id;
      EXPECT_GE(r.reason_code, 100) << id << ": " << r.reason_text;
      const auto colon = r.reason_text.find(':');
      EXPECT_NE(colon, std::string::npos) << id << ": " << r.reason_text;
      ++refusal_names[r.reason_text.substr(0, colon)];
    }
  }
  EXPECT_EQ(run.malformed_, 0);
  EXPECT_EQ(run.foreign_replies_, 0);

  // ---- the daemon's counters add up to what the client saw ----
  const trocar_v1_ArmCounters& c = final_status.counters;
  const auto sent_total = static_cast<std::uint64_t>(run.trajectories_sent_ + external);
  EXPECT_EQ(c.trajectories_received, sent_total);
  EXPECT_EQ(c.trajectories_rejected, static_cast<std::uint64_t>(rejected + dup_refusals));
  EXPECT_EQ(c.trajectories_succeeded, static_cast<std::uint64_t>(succeeded));
  EXPECT_EQ(c.trajectories_aborted, static_cast<std::uint64_t>(aborted));
  // Replaced and cancelled have no counter of their own: they are what is left.
  EXPECT_EQ(c.trajectories_received - c.trajectories_rejected - c.trajectories_succeeded -
                c.trajectories_aborted,
            static_cast<std::uint64_t>(replaced + cancelled));
  EXPECT_EQ(c.commands_received, static_cast<std::uint64_t>(run.commands_sent_));
  EXPECT_EQ(c.commands_rejected, static_cast<std::uint64_t>(cmd_refused));
  EXPECT_EQ(c.liveliness_lost, static_cast<std::uint64_t>(totals.clients_killed));
  // The stall was one long tick: the loop counted it as an overrun and went on.
  EXPECT_GE(stall_seen_overruns, 1) << "no overrun after the 150 ms stall at tick " << stall_tick;
  EXPECT_GT(c.ticks, ticks_at_start);
  // The stream did what it says: something of every kind happened.
  EXPECT_GT(succeeded, 0);
  EXPECT_GT(replaced + cancelled, 0);
  EXPECT_GT(cmd_ok, 0);
  EXPECT_GT(cmd_refused, 0);
  EXPECT_GE(totals.estops, 1);
  EXPECT_GE(totals.aggressive, 1);
  EXPECT_GE(totals.clients_killed, 1);

  // ---- memory: flat after the first 20 % ----
  std::printf("[ soak ] RSS of trocard (t s: KiB):");
  for (const auto& [t, kib] : run.rss_)
    std::printf(" %.0f:%lld", static_cast<double>(t) / 1000.0, static_cast<long long>(kib));
  std::printf("\n");
  const auto run_ms = static_cast<std::int64_t>(soak_s * 1000.0);
  std::int64_t baseline = -1, peak = -1;
  for (const auto& [t, kib] : run.rss_) {
    EXPECT_GT(kib, 0) << "VmRSS not readable at " << t << " ms";
    if (t < run_ms / 5) continue;
    if (baseline < 0) baseline = kib;
    peak = std::max(peak, kib);
  }
  ASSERT_GE(baseline, 0) << "no RSS sample after the first 20 % of the run";
  const std::int64_t growth = peak - baseline;
  std::printf(
      "[ soak ] RSS after 20 %%: baseline %lld KiB, peak %lld KiB, growth %lld KiB "
      "(bound %lld KiB)\n",
      static_cast<long long>(baseline), static_cast<long long>(peak),
      static_cast<long long>(growth), static_cast<long long>(kRssBoundKiB));
  EXPECT_LT(growth, kRssBoundKiB);

  std::string states, refusals;
  for (const auto& [n, v] : run.states_seen_) states += " " + n + "=" + std::to_string(v);
  for (const auto& [n, v] : refusal_names) refusals += " " + n + "=" + std::to_string(v);
  std::printf(
      "[ soak ] summary: seed %llu, %.1f s, ticks %llu, overruns %llu | trajectories %d sent "
      "(valid %d, invalid %d, duplicate-id %d, fault %d) + %d trocarctl: succeeded %d, aborted %d, "
      "replaced %d, cancelled %d, rejected %d (+%d duplicate-id; valid ones refused while off/busy "
      "%d, on the stitch %d) | commands %d: done %d, refused %d (%s ) | faults: e-stop %d, "
      "over-torque %d, client "
      "killed %d, RT stall 1 | daemon counters: received %llu, rejected %llu, succeeded %llu, "
      "aborted %llu, commands %llu/%llu refused, liveliness_lost %llu | states seen:%s\n",
      static_cast<unsigned long long>(seed), static_cast<double>(now_ms() - test_start) / 1000.0,
      static_cast<unsigned long long>(c.ticks),
      static_cast<unsigned long long>(final_status.overruns), run.trajectories_sent_, totals.valid,
      totals.invalid, totals.duplicate, totals.aggressive, external, succeeded, aborted, replaced,
      cancelled, rejected, dup_refusals, refused_valid, refused_stitch, run.commands_sent_, cmd_ok,
      cmd_refused, refusals.c_str(), totals.estops, totals.aggressive, totals.clients_killed,
      static_cast<unsigned long long>(c.trajectories_received),
      static_cast<unsigned long long>(c.trajectories_rejected),
      static_cast<unsigned long long>(c.trajectories_succeeded),
      static_cast<unsigned long long>(c.trajectories_aborted),
      static_cast<unsigned long long>(c.commands_received),
      static_cast<unsigned long long>(c.commands_rejected),
      static_cast<unsigned long long>(c.liveliness_lost), states.c_str());
  std::string fault_outcomes;
  for (const auto& [id, t] : run.tracks_) {
    if (t.klass == "fault" && !t.finals.empty()) {
      fault_outcomes += "\n         " + id + ": " + dds::to_string(t.finals.front().outcome) + " " +
                        t.finals.front().reason_text;
    }
  }
  std::printf("[ soak ] over-torque trajectories:%s\n", fault_outcomes.c_str());
  std::string per_class;
  for (const auto& [klass, n] : totals.sent_class) {
    per_class +=
        " " + klass + "=" + std::to_string(totals.exact_reason[klass]) + "/" + std::to_string(n);
  }
  std::printf("[ soak ] invalid classes (refused with their own reason / sent):%s\n",
              per_class.c_str());

  // ---- the controlled stop: exit 0 (and, in the ASan build, no leak report) ----
  integration::stop_daemon(*d);
}

}  // namespace
}  // namespace trocar::soak

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  // What gtest left: --soak-seconds N, --soak-seed N (over the environment).
  for (int i = 1; i + 1 < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--soak-seconds")
      trocar::soak::g_soak_seconds = std::atof(argv[++i]);
    else if (a == "--soak-seed") {
      trocar::soak::g_seed = std::strtoull(argv[++i], nullptr, 10);
      trocar::soak::g_seed_given = true;
    }
  }
  return RUN_ALL_TESTS();
}
