// trocar-bench replay: a recorded run sent again, at its own times, to a fresh trocard on the
// simulated arm, and the two runs compared tick by tick and request by request.
//
// Time base: the recording's first telemetry tick ↔ the replayed daemon's tick 1. Each recorded
// commanding message goes out at its publish_time (the writer's source timestamp) shifted by the
// offset between those two ticks' stamps; the absolute times inside it (a START_AT trajectory's
// start_time, a servo sample's stamp) are shifted by the same offset.
#include "replay.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>
#include <type_traits>

#include "recording.hpp"
#include "trocar/dds/endpoint.hpp"
#include "trocar/dds/loopback_config.hpp"
#include "trocar/dds/participant.hpp"
#include "trocar/dds/qos.hpp"

extern char** environ;

namespace trocar::bench {
namespace {

namespace fs = std::filesystem;
using std::chrono::milliseconds;
using std::chrono::seconds;

constexpr int kExitOk = 0;
constexpr int kExitDiffer = 1;
constexpr int kExitBadInput = 2;
/// Position errors below this [rad or m] are below any encoder's resolution: a joint that never
/// moves passes when both runs stay under it.
constexpr double kAbsoluteFloor = 1e-6;

/// Refusals that are the input's fault (exit 2).
class BadInput : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

std::int64_t realtime_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

void sleep_until_realtime(std::int64_t t_ns) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(t_ns / 1'000'000'000);
  ts.tv_nsec = static_cast<long>(t_ns % 1'000'000'000);
  while (clock_nanosleep(CLOCK_REALTIME, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw BadInput(path + ": cannot be read");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void write_text(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  if (!out) throw std::runtime_error(path.string() + ": cannot be written");
}

const char* outcome_name(int outcome) {
  static constexpr const char* kNames[] = {"ACCEPTED", "REJECTED", "SUCCEEDED",
                                           "ABORTED",  "REPLACED", "CANCELLED"};
  if (outcome < 0) return "(no answer)";
  if (outcome >= static_cast<int>(std::size(kNames))) return "(unknown)";
  return kNames[outcome];
}

void add_ns(trocar_v1_Time& t, std::int64_t offset_ns) {
  const std::int64_t ns = static_cast<std::int64_t>(t.sec) * 1'000'000'000 + t.nanosec + offset_ns;
  t.sec =
      static_cast<std::int32_t>(ns >= 0 ? ns / 1'000'000'000 : (ns - 999'999'999) / 1'000'000'000);
  t.nanosec = static_cast<std::uint32_t>(ns - static_cast<std::int64_t>(t.sec) * 1'000'000'000);
}

// ---- the replay's daemon config ----------------------------------------------------------------

/// The keys trocard's command line sets (DaemonInfo.overrides) and how the replay treats them.
void apply_override(YAML::Node& root, const std::string& line, std::size_t line_no) {
  const auto colon = line.find(": ");
  if (colon == std::string::npos) {
    throw BadInput("trocar.daemon overrides line " + std::to_string(line_no) + ": '" + line +
                   "' is not 'key.path: value'");
  }
  const std::string key = line.substr(0, colon);
  const std::string value = line.substr(colon + 2);
  // The replay sets its own arm, domain and DDS config; reliable telemetry is a flag, always on.
  if (key == "arm_id" || key == "dds.domain_id" || key == "dds.config" ||
      key == "dds.reliable_telemetry" || key == "dds.enabled") {
    return;
  }
  if (key == "log_level") {
    root["log_level"] = value;
    return;
  }
  throw BadInput("trocar.daemon overrides line " + std::to_string(line_no) + ": key '" + key +
                 "' (value '" + value + "') is not one trocard's command line sets");
}

struct PreparedConfig {
  fs::path path;
  double period_s = 0.001;
  /// dds.client_lease_s: the longest liveliness lease the daemon's readers accept.
  double client_lease_s = 0.5;
  std::string backend_note;  ///< "" or what --sim replaced
  std::string source;        ///< where the config came from, for the report
};

PreparedConfig prepare_config(const Recording& rec, const ReplayOptions& o, const fs::path& dir,
                              const std::string& arm, int domain) {
  PreparedConfig pc;
  std::string yaml;
  if (!o.config_file.empty()) {
    yaml = read_text(o.config_file);
    pc.source = o.config_file + " (--config)";
  } else {
    yaml = rec.config->config_yaml;
    pc.source =
        rec.config->source +
        (rec.config->config_path.empty() ? std::string() : " (" + rec.config->config_path + ")");
  }
  YAML::Node root;
  try {
    root = YAML::Load(yaml);
  } catch (const YAML::Exception& e) {
    throw BadInput(pc.source + ": not YAML: " + e.what());
  }
  if (!root.IsMap()) throw BadInput(pc.source + ": the daemon config is not a YAML mapping");
  if (rec.config) {
    std::istringstream lines(rec.config->overrides);
    std::string line;
    std::size_t n = 0;
    while (std::getline(lines, line)) {
      ++n;
      if (!line.empty()) apply_override(root, line, n);
    }
  }
  YAML::Node hal = root["hal"];
  const std::string backend = hal && hal["backend"] ? hal["backend"].as<std::string>() : "sim";
  if (backend != "sim") {
    if (!o.sim) {
      throw BadInput(pc.source + ": hal.backend: '" + backend +
                     "': the recording ran on hardware; replay runs the simulated arm only, and "
                     "--sim replaces the backend with sim (the same joints)");
    }
    hal["backend"] = "sim";
    hal.remove(backend);
    pc.backend_note = "hal.backend " + backend + " replaced by sim (--sim)";
  }
  // The plant the recorded daemon simulated, from its text: the recorded path need not exist here.
  if (rec.config && !rec.config->plant_yaml.empty()) {
    const fs::path plant = dir / "plant.yaml";
    write_text(plant, rec.config->plant_yaml);
    const std::string old = hal["sim"] && hal["sim"]["plant_file"]
                                ? hal["sim"]["plant_file"].as<std::string>()
                                : std::string();
    root["hal"]["sim"]["plant_file"] = plant.string();
    if (root["model"] && root["model"]["file"] && !old.empty() &&
        root["model"]["file"].as<std::string>() == old) {
      root["model"]["file"] = plant.string();
    }
  }
  root["arm_id"] = arm;
  // The replay must never load or overwrite the recorded arm's learned weights.
  root["state_directory"] = "";
  const fs::path dds_xml = dir / "cyclonedds-loopback.xml";
  write_text(dds_xml, dds::loopback_config_xml());
  root["dds"]["enabled"] = true;
  root["dds"]["domain_id"] = domain;
  root["dds"]["config"] = dds_xml.string();
  if (root["period_s"]) pc.period_s = root["period_s"].as<double>();
  if (root["dds"]["client_lease_s"]) pc.client_lease_s = root["dds"]["client_lease_s"].as<double>();
  pc.path = dir / "trocard.yaml";
  YAML::Emitter out;
  out << root;
  write_text(pc.path, std::string(out.c_str()) + "\n");
  return pc;
}

// ---- the daemon process ------------------------------------------------------------------------

pid_t spawn(const std::vector<std::string>& argv, const fs::path& log) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, args[0], &fa, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) throw std::runtime_error("cannot start " + argv[0] + ": " + std::strerror(rc));
  return pid;
}

std::string log_tail(const fs::path& log) {
  const std::string text = [&] {
    try {
      return read_text(log.string());
    } catch (const BadInput&) {
      return std::string();
    }
  }();
  return text.size() > 2000 ? text.substr(text.size() - 2000) : text;
}

/// Waits for the process (bounded); SIGKILL when it does not stop in time. @return its status.
int reap(pid_t pid, std::chrono::milliseconds limit) {
  const auto end = std::chrono::steady_clock::now() + limit;
  int status = 0;
  while (std::chrono::steady_clock::now() < end) {
    if (waitpid(pid, &status, WNOHANG) == pid) return status;
    std::this_thread::sleep_for(milliseconds(10));
  }
  kill(pid, SIGKILL);
  waitpid(pid, &status, 0);
  return status;
}

// ---- DDS ---------------------------------------------------------------------------------------

/// The replay's client side: the commanding writers with the daemon's readers' QoS (as trocarctl
/// makes them) and the readers of what the daemon answers.
struct ReplayClient {
  /// @param lease the writers' liveliness lease (at most the daemon's dds.client_lease_s, else
  ///   its readers do not match them).
  ReplayClient(int domain, const std::string& arm, std::chrono::nanoseconds lease)
      : participant(dds::ParticipantOptions{static_cast<dds_domainid_t>(domain),
                                            dds::loopback_config_xml()}),
        command_topic(participant),
        trajectory_topic(participant),
        move_topic(participant),
        servo_topic(participant),
        interpolate_topic(participant, dds::kInterpolateTopic),
        telemetry_topic(participant, "trocar/v1/joint_telemetry_reliable"),
        status_topic(participant),
        reply_topic(participant),
        stream_status_topic(participant),
        command(participant, command_topic, dds::command_qos(arm, lease)),
        trajectory(participant, trajectory_topic, dds::trajectory_qos(arm, lease)),
        move(participant, move_topic, dds::trajectory_qos(arm, lease)),
        servo(participant, servo_topic, dds::servo_qos(arm, lease)),
        interpolate(participant, interpolate_topic, dds::servo_qos(arm, lease)),
        // As trocar-record reads it: reliable, deep, a deadline no daemon misses.
        telemetry(participant, telemetry_topic,
                  std::move(dds::stream_qos(arm, seconds(3600)).keep_last(8192).reliable())),
        status(participant, status_topic, dds::reply_qos(arm)),
        reply(participant, reply_topic, dds::reply_qos(arm)),
        stream_status(participant, stream_status_topic,
                      std::move(dds::stream_status_qos(arm).keep_all())) {}

  [[nodiscard]] bool all_matched() const {
    return command.publication_matched().current_count > 0 &&
           trajectory.publication_matched().current_count > 0 &&
           move.publication_matched().current_count > 0 &&
           servo.publication_matched().current_count > 0 &&
           interpolate.publication_matched().current_count > 0;
  }

  dds::Participant participant;
  dds::Topic<dds::CommandSample> command_topic;
  dds::Topic<dds::JointTrajectorySample> trajectory_topic;
  dds::Topic<dds::JointMoveSample> move_topic;
  dds::Topic<dds::JointServoSample> servo_topic;
  dds::Topic<dds::JointServoSample> interpolate_topic;
  dds::Topic<dds::JointTelemetrySample> telemetry_topic;
  dds::Topic<dds::TrajectoryStatusSample> status_topic;
  dds::Topic<dds::CommandReplySample> reply_topic;
  dds::Topic<dds::StreamStatusSample> stream_status_topic;
  dds::Writer<dds::CommandSample> command;
  dds::Writer<dds::JointTrajectorySample> trajectory;
  dds::Writer<dds::JointMoveSample> move;
  dds::Writer<dds::JointServoSample> servo;
  dds::Writer<dds::JointServoSample> interpolate;
  dds::Reader<dds::JointTelemetrySample> telemetry;
  dds::Reader<dds::TrajectoryStatusSample> status;
  dds::Reader<dds::CommandReplySample> reply;
  dds::Reader<dds::StreamStatusSample> stream_status;
};

/// What the replayed daemon said, taken on a thread of its own every few ms.
struct Replayed {
  std::mutex mutex;
  std::vector<TickRow> telemetry;
  std::vector<OutcomeRow> answers;
  std::optional<StreamRow> stream;
  std::atomic<std::uint64_t> last_tick{0};
  std::atomic<bool> first{false};

  void take(ReplayClient& c) {
    std::lock_guard lock(mutex);
    (void)c.telemetry.take(
        [&](const dds::JointTelemetrySample& t, const dds_sample_info_t&) {
          telemetry.push_back(to_row(t));
          last_tick = std::max<std::uint64_t>(last_tick, t.tick);
          first = true;
        },
        1u << 20);
    (void)c.status.take([&](const dds::TrajectoryStatusSample& s,
                            const dds_sample_info_t&) { answers.push_back(to_row(s)); },
                        1u << 16);
    (void)c.reply.take([&](const dds::CommandReplySample& r,
                           const dds_sample_info_t&) { answers.push_back(to_row(r)); },
                       1u << 16);
    (void)c.stream_status.take(
        [&](const dds::StreamStatusSample& s, const dds_sample_info_t&) { stream = to_row(s); },
        1u << 16);
  }
};

/// The requests the recorded daemon answered (any answer, at any time).
using Answered = std::set<std::pair<std::string, std::string>>;

/// What send() did with one message.
enum class Sent { kWritten, kUnanswered, kFailed };

/// Decodes one recorded commanding message, points it at the replay's arm and time, writes it.
/// A command, trajectory or move the recorded daemon never answered is not written: it never
/// reached that daemon (a client that wrote before the daemon's reader had matched it, e.g. when
/// only the recorder's reader had), so the replayed daemon must not get it either.
/// @return what happened; `error` says what went wrong or the unanswered id.
Sent send(ReplayClient& c, const CommandMessage& m, const std::string& arm, std::int64_t offset_ns,
          const Answered& answered, std::string& error) {
  const auto bad = [&](const std::string& what) {
    error = m.topic + " message at publish_time " + std::to_string(m.publish_time_ns) + ": " + what;
    return Sent::kFailed;
  };
  const auto write = [&]<class T>(dds::Writer<T>& w, auto&& rewrite) -> Sent {
    dds::Sample<T> s;
    if (!decode_cdr(m.cdr, dds::TopicTraits<T>::descriptor(), &*s)) {
      return bad("does not decode as its IDL type");
    }
    std::string kind, id;
    if constexpr (std::is_same_v<T, dds::CommandSample>) {
      kind = "command";
      id = s->request_id;
    } else if constexpr (std::is_same_v<T, dds::JointTrajectorySample>) {
      kind = "trajectory";
      id = s->trajectory_id;
    } else if constexpr (std::is_same_v<T, dds::JointMoveSample>) {
      kind = "trajectory";
      id = s->move_id;
    }
    if (!kind.empty() && !answered.contains({kind, id})) {
      error = kind + " " + id;
      return Sent::kUnanswered;
    }
    if (!dds::set_string(s->arm_id, arm)) return bad("arm id does not fit");
    rewrite(*s);
    const dds_return_t rc = w.write(*s);
    return rc == DDS_RETCODE_OK ? Sent::kWritten : bad(dds::retcode_text(rc));
  };
  const auto none = [](auto&) {};
  if (m.topic == "trocar/v1/command") return write(c.command, none);
  if (m.topic == "trocar/v1/move_jp") return write(c.move, none);
  if (m.topic == "trocar/v1/joint_trajectory") {
    return write(c.trajectory, [&](dds::JointTrajectorySample& t) {
      if (t.start == trocar_v1_START_AT) add_ns(t.start_time, offset_ns);
    });
  }
  const auto servo = [&](dds::JointServoSample& s) { add_ns(s.stamp, offset_ns); };
  if (m.topic == "trocar/v1/servo_jp") return write(c.servo, servo);
  return write(c.interpolate, servo);
}

// ---- the comparison ----------------------------------------------------------------------------

struct JointStats {
  std::string name;
  std::size_t ticks = 0;
  double sum_err_rec = 0, sum_err_rep = 0, max_err_rec = 0, max_err_rep = 0;
  double sum_nn_rec = 0, sum_nn_rep = 0, max_dtheta = 0, sum_motion = 0;
  double theta0 = 0;
  [[nodiscard]] double rms(double sum) const {
    return ticks == 0 ? 0.0 : std::sqrt(sum / static_cast<double>(ticks));
  }
};

/// The last answer per request stamped at or before `cutoff_ns` (answers after the recording's
/// last tick, e.g. to the daemon's own stop, are not part of the recorded run).
std::map<std::pair<std::string, std::string>, OutcomeRow> last_answers(
    const std::vector<OutcomeRow>& answers, std::int64_t cutoff_ns) {
  std::map<std::pair<std::string, std::string>, OutcomeRow> out;
  for (const auto& a : answers) {
    if (a.stamp_ns <= cutoff_ns) out[{a.kind, a.id}] = a;
  }
  return out;
}

std::string fmt(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.4g", v);
  return b;
}

}  // namespace

int run_replay(const ReplayOptions& o) {
  const auto fail_input = [](const std::string& why) {
    std::fprintf(stderr, "trocar-bench replay: %s\n", why.c_str());
    return kExitBadInput;
  };
  Recording rec;
  try {
    rec = read_recording(o.file);
  } catch (const BadRecording& e) {
    return fail_input(e.what());
  }
  if (!rec.config && o.config_file.empty()) {
    return fail_input(o.file +
                      ": no daemon config in the recording (no trocar.daemon or trocar.config "
                      "metadata record: the recorder never heard the daemon's DaemonInfo; give "
                      "--config)");
  }
  if (rec.telemetry.empty()) {
    return fail_input(o.file +
                      ": no telemetry on trocar/v1/joint_telemetry_reliable (the recorded trocard "
                      "needs --dds-reliable-telemetry): nothing to compare with");
  }
  const std::string recorded_arm = rec.config ? rec.config->arm_id : std::string("arm0");
  const std::string arm = o.arm_id.empty() ? recorded_arm : o.arm_id;
  if (arm.empty() || arm.size() > dds::kMaxArmIdLength) {
    return fail_input("--arm-id '" + arm + "': must have 1.." +
                      std::to_string(dds::kMaxArmIdLength) + " characters");
  }
  int recorded_domain = -1;
  if (const auto r = rec.metadata.find("trocar.recorder"); r != rec.metadata.end()) {
    if (const auto d = r->second.find("domain_id"); d != r->second.end()) {
      recorded_domain = std::atoi(d->second.c_str());
    }
  }
  int domain = o.domain >= 0 ? o.domain : 140 + static_cast<int>(getpid() % 60);
  if (domain == recorded_domain) {
    if (o.domain >= 0) {
      return fail_input("--domain " + std::to_string(domain) +
                        " is the recorded one: the replay runs on a fresh domain");
    }
    domain = domain == 199 ? 140 : domain + 1;
  }

  const std::string self = fs::read_symlink("/proc/self/exe").string();
  const std::string trocard =
      o.trocard.empty() ? (fs::path(self).parent_path() / "trocard").string() : o.trocard;
  char dir_template[] = "/tmp/trocar-replay.XXXXXX";
  if (mkdtemp(dir_template) == nullptr) {
    std::fprintf(stderr, "trocar-bench replay: cannot create a temp dir: %s\n",
                 std::strerror(errno));
    return kExitBadInput;
  }
  const fs::path dir = dir_template;
  struct DirRemover {
    fs::path p;
    ~DirRemover() {
      std::error_code ec;
      fs::remove_all(p, ec);
    }
  } remover{dir};

  PreparedConfig pc;
  try {
    pc = prepare_config(rec, o, dir, arm, domain);
  } catch (const BadInput& e) {
    return fail_input(e.what());
  } catch (const std::exception& e) {
    return fail_input(std::string("the daemon config: ") + e.what());
  }
  {
    const fs::path check_log = dir / "check.log";
    const pid_t pid = spawn({trocard, "--check-config", pc.path.string()}, check_log);
    const int status = reap(pid, seconds(30));
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
      return fail_input("trocard refuses the replay's config (from " + pc.source +
                        "): " + log_tail(check_log));
    }
  }

  // ---- run ----
  const std::int64_t period_ns = std::llround(pc.period_s * 1e9);
  const TickRow& rec_first = rec.telemetry.front();
  const TickRow& rec_last = rec.telemetry.back();
  const std::uint64_t rec_span = rec_last.tick - rec_first.tick;
  std::unique_ptr<ReplayClient> client;
  try {
    // Half the daemon's lease, as trocarctl does: a writer's lease must not exceed the reader's.
    client = std::make_unique<ReplayClient>(
        domain, arm, std::chrono::nanoseconds(std::llround(pc.client_lease_s * 0.5e9)));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "trocar-bench replay: DDS: %s\n", e.what());
    return kExitBadInput;
  }
  Replayed got;
  std::atomic<bool> taking{true};
  std::thread taker([&] {
    while (taking) {
      got.take(*client);
      std::this_thread::sleep_for(milliseconds(5));
    }
    got.take(*client);
  });
  struct Joiner {
    std::atomic<bool>& flag;
    std::thread& t;
    ~Joiner() {
      flag = false;
      if (t.joinable()) t.join();
    }
  } joiner{taking, taker};

  const fs::path log = dir / "trocard.log";
  const pid_t daemon =
      spawn({trocard, "--config", pc.path.string(), "--dds-reliable-telemetry"}, log);
  bool daemon_alive = true;
  const auto daemon_exited = [&] {
    int status = 0;
    if (daemon_alive && waitpid(daemon, &status, WNOHANG) == daemon) daemon_alive = false;
    return !daemon_alive;
  };
  // Bounds on waits for the daemon to come up: generous, they only turn a hang into an error.
  const auto up_by = std::chrono::steady_clock::now() + seconds(30);
  while (!got.first || !client->all_matched()) {
    if (daemon_exited() || std::chrono::steady_clock::now() > up_by) {
      if (!daemon_exited()) kill(daemon, SIGKILL);
      reap(daemon, seconds(5));
      return fail_input(std::string("the replayed trocard ") +
                        (daemon_alive ? "did not come up within 30 s" : "exited") + ": " +
                        log_tail(log));
    }
    std::this_thread::sleep_for(milliseconds(2));
  }
  std::int64_t rep_tick1_stamp = 0;
  std::uint64_t rep_first_tick = 0;
  {
    std::lock_guard lock(got.mutex);
    const TickRow& f = got.telemetry.front();
    rep_first_tick = f.tick;
    rep_tick1_stamp = f.stamp_ns - static_cast<std::int64_t>(f.tick - 1) * period_ns;
  }
  const std::int64_t offset_ns = rep_tick1_stamp - rec_first.stamp_ns;

  Answered answered;
  for (const auto& a : rec.answers) answered.insert({a.kind, a.id});
  std::vector<std::string> send_errors, unanswered;
  std::size_t sent = 0, late = 0;
  double worst_late_ms = 0;
  for (const CommandMessage& m : rec.commands) {
    const std::int64_t at = m.publish_time_ns + offset_ns;
    if (at > realtime_ns()) sleep_until_realtime(at);
    const double late_ms = static_cast<double>(realtime_ns() - at) / 1e6;
    if (late_ms > 5.0) {
      ++late;
      worst_late_ms = std::max(worst_late_ms, late_ms);
    }
    if (daemon_exited()) break;
    std::string err;
    switch (send(*client, m, arm, offset_ns, answered, err)) {
      case Sent::kWritten:
        ++sent;
        break;
      case Sent::kUnanswered:
        unanswered.push_back(err);
        break;
      case Sent::kFailed:
        send_errors.push_back(err);
        break;
    }
  }
  const std::uint64_t stop_tick = 1 + rec_span + o.margin_ticks;
  const auto run_by =
      std::chrono::steady_clock::now() +
      std::chrono::nanoseconds(static_cast<std::int64_t>(stop_tick) * period_ns * 4) + seconds(30);
  while (got.last_tick < stop_tick && !daemon_exited() &&
         std::chrono::steady_clock::now() < run_by) {
    std::this_thread::sleep_for(milliseconds(10));
  }
  const bool died = daemon_exited();
  if (!died) kill(daemon, SIGTERM);
  const int status = reap(daemon, seconds(15));
  std::this_thread::sleep_for(milliseconds(200));  // the last samples in flight
  taking = false;
  taker.join();

  // ---- compare ----
  const std::int64_t cutoff_rec = rec_last.stamp_ns;
  const auto rec_out = last_answers(rec.answers, cutoff_rec);
  const auto rep_out = last_answers(got.answers, cutoff_rec + offset_ns);
  std::set<std::pair<std::string, std::string>> ids;
  for (const auto& [k, v] : rec_out) ids.insert(k);
  for (const auto& [k, v] : rep_out) ids.insert(k);

  std::map<std::uint64_t, const TickRow*> rep_by_rel;
  for (const auto& t : got.telemetry) {
    if (t.tick >= 1) rep_by_rel[t.tick - 1] = &t;
  }
  std::vector<JointStats> joints;
  for (const auto& n : rec_first.names) joints.push_back({.name = n});
  for (std::size_t j = 0; j < joints.size(); ++j) {
    if (j < rec_first.position.size()) joints[j].theta0 = rec_first.position[j];
  }
  std::ofstream csv;
  if (!o.out_csv.empty()) {
    csv.open(o.out_csv);
    if (!csv) return fail_input(o.out_csv + ": cannot be written");
    csv << "rel_tick,recorded_tick,replayed_tick";
    for (const auto& j : joints) {
      for (const char* c : {"theta_rec", "theta_rep", "err_rec", "err_rep", "nn_rec", "nn_rep"}) {
        csv << ',' << j.name << '_' << c;
      }
    }
    csv << '\n';
    csv.precision(9);
  }
  std::size_t common = 0;
  std::vector<std::string> missing_joints;
  for (const auto& r : rec.telemetry) {
    const std::uint64_t rel = r.tick - rec_first.tick;
    const auto it = rep_by_rel.find(rel);
    if (it == rep_by_rel.end()) continue;
    const TickRow& p = *it->second;
    ++common;
    if (csv.is_open()) csv << rel << ',' << r.tick << ',' << p.tick;
    for (std::size_t j = 0; j < joints.size(); ++j) {
      JointStats& s = joints[j];
      const auto pj = std::find(p.names.begin(), p.names.end(), s.name);
      if (pj == p.names.end() || j >= r.position.size() || j >= r.position_error.size() ||
          j >= r.nn_torque.size()) {
        if (csv.is_open()) csv << ",,,,,,";
        continue;
      }
      const auto k = static_cast<std::size_t>(pj - p.names.begin());
      if (k >= p.position.size() || k >= p.position_error.size() || k >= p.nn_torque.size()) {
        continue;
      }
      ++s.ticks;
      s.sum_err_rec += r.position_error[j] * r.position_error[j];
      s.sum_err_rep += p.position_error[k] * p.position_error[k];
      s.max_err_rec = std::max(s.max_err_rec, std::abs(r.position_error[j]));
      s.max_err_rep = std::max(s.max_err_rep, std::abs(p.position_error[k]));
      s.sum_nn_rec += r.nn_torque[j] * r.nn_torque[j];
      s.sum_nn_rep += p.nn_torque[k] * p.nn_torque[k];
      s.max_dtheta = std::max(s.max_dtheta, std::abs(p.position[k] - r.position[j]));
      s.sum_motion += (r.position[j] - s.theta0) * (r.position[j] - s.theta0);
      if (csv.is_open()) {
        csv << ',' << r.position[j] << ',' << p.position[k] << ',' << r.position_error[j] << ','
            << p.position_error[k] << ',' << r.nn_torque[j] << ',' << p.nn_torque[k];
      }
    }
    if (csv.is_open()) csv << '\n';
  }

  // ---- report ----
  std::vector<std::string> differ;
  std::cout << "# trocar-bench replay\n\n"
            << "- recording: `" << o.file << "`, ticks " << rec_first.tick << ".." << rec_last.tick
            << " (" << rec.telemetry.size() << " telemetry samples), " << rec.commands.size()
            << " commanding messages\n"
            << "- config: " << pc.source << (pc.backend_note.empty() ? "" : "; " + pc.backend_note)
            << "; arm `" << arm << "`, DDS domain " << domain << " (recorded: " << recorded_domain
            << ")\n"
            << "- replayed: " << got.telemetry.size() << " telemetry samples (first tick "
            << rep_first_tick << "), " << common << " ticks compared; " << sent << " of "
            << rec.commands.size() << " messages sent, " << late << " more than 5 ms late (worst "
            << fmt(worst_late_ms) << " ms)\n";
  if (!unanswered.empty()) {
    std::cout << "- not sent (the recorded daemon never answered them, so never got them): ";
    for (std::size_t i = 0; i < unanswered.size(); ++i) {
      std::cout << (i == 0 ? "" : ", ") << unanswered[i];
    }
    std::cout << "\n";
  }
  if (rec.config && !rec.config->weights_status.empty()) {
    std::cout << "- recorded weights: " << rec.config->weights_status
              << "; the replay starts from the config's initial weights (state_directory \"\")\n";
  }
  std::cout << "\n| joint | ticks | RMS e rec | RMS e rep | max abs e rec | max abs e rep | max "
               "abs Δθ | RMS N rec | RMS N rep | allowed ΔRMS | |\n"
               "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|\n";
  for (const auto& s : joints) {
    const double rec_rms = s.rms(s.sum_err_rec);
    const double rep_rms = s.rms(s.sum_err_rep);
    const double allowed =
        std::max({o.tolerance * rec_rms, o.floor * s.rms(s.sum_motion), kAbsoluteFloor});
    const bool ok = s.ticks > 0 && std::abs(rep_rms - rec_rms) <= allowed;
    std::cout << "| " << s.name << " | " << s.ticks << " | " << fmt(rec_rms) << " | "
              << fmt(rep_rms) << " | " << fmt(s.max_err_rec) << " | " << fmt(s.max_err_rep) << " | "
              << fmt(s.max_dtheta) << " | " << fmt(s.rms(s.sum_nn_rec)) << " | "
              << fmt(s.rms(s.sum_nn_rep)) << " | " << fmt(allowed) << " | "
              << (ok ? "ok" : (s.ticks == 0 ? "MISSING" : (rep_rms > rec_rms ? "WORSE" : "BETTER")))
              << " |\n";
    if (!ok) {
      differ.push_back(s.ticks == 0 ? "joint " + s.name + ": not in the replayed telemetry"
                                    : "joint " + s.name + ": RMS position error " + fmt(rep_rms) +
                                          " replayed vs " + fmt(rec_rms) +
                                          " recorded (allowed difference " + fmt(allowed) + ")");
    }
  }
  std::cout << "\n| request | id | recorded | replayed | |\n|---|---|---|---|---|\n";
  const auto answer_text = [](const std::optional<OutcomeRow>& a) {
    if (!a) return std::string("(no answer)");
    std::string t = outcome_name(a->outcome);
    if (a->reason_code != 0)
      t += " (" + std::to_string(a->reason_code) + ": " + a->reason_text + ")";
    return t;
  };
  for (const auto& key : ids) {
    std::optional<OutcomeRow> a, b;
    if (const auto it = rec_out.find(key); it != rec_out.end()) a = it->second;
    if (const auto it = rep_out.find(key); it != rep_out.end()) b = it->second;
    const bool same = a && b && a->outcome == b->outcome && a->reason_code == b->reason_code;
    std::cout << "| " << key.first << " | " << key.second << " | " << answer_text(a) << " | "
              << answer_text(b) << " | " << (same ? "match" : "DIFFERS") << " |\n";
    if (!same) {
      differ.push_back(key.first + " " + key.second + ": recorded " + answer_text(a) +
                       ", replayed " + answer_text(b));
    }
  }
  if (rec.stream || got.stream) {
    const auto st = [](const std::optional<StreamRow>& s) {
      if (!s) return std::string("(none)");
      return std::to_string(s->streams_started) + " streams, " +
             std::to_string(s->samples_accepted) + " of " + std::to_string(s->samples_received) +
             " samples accepted, " + std::to_string(s->samples_refused) + " refused";
    };
    std::cout << "\nservo stream: recorded " << st(rec.stream) << "; replayed " << st(got.stream)
              << "\n";
  }
  for (const auto& e : send_errors) differ.push_back("not sent: " + e);
  if (died) {
    differ.push_back("the replayed trocard stopped by itself at tick " +
                     std::to_string(got.last_tick.load()) + ": " + log_tail(log));
  } else if (got.last_tick < 1 + rec_span) {
    differ.push_back("the replayed trocard ran " + std::to_string(got.last_tick.load()) +
                     " ticks, the recording " + std::to_string(rec_span + 1));
  }
  if (!WIFEXITED(status) || (WEXITSTATUS(status) != 0 && !died)) {
    std::cout << "\n(the replayed trocard's exit status: " << status << ")\n";
  }
  if (differ.empty()) {
    std::cout << "\nreplay matches the recording: every outcome, every joint's RMS error within "
                 "tolerance\n";
    return kExitOk;
  }
  std::cout << "\nreplay differs from the recording:\n";
  for (const auto& d : differ) {
    std::cout << "- " << d << "\n";
    std::fprintf(stderr, "trocar-bench replay: %s\n", d.c_str());
  }
  return kExitDiffer;
}

}  // namespace trocar::bench
