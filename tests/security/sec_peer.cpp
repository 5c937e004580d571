// One DDS Security identity of the security tests, in its own process (Cyclone loads one security
// configuration per domain and process, so every identity is a process, as on the cart).
//
//   sec_peer ROLE --domain D --config FILE --arm ARM [--seconds S] [--marker TEXT]
//
// ROLE
//   daemon   reads Command and JointTrajectory of ARM (the daemon's QoS, partition ARM) and
//            publishes JointTelemetry (joint name TEXT) and ArmStatus of ARM every 20 ms.
//   console  writes a Command and a JointTrajectory for ARM every 100 ms (ids TEXT-<n>).
//   monitor  reads JointTelemetry of ARM.
//   create   creates the participant and the trocar topics, nothing else.
// Protocol on stdout, one line each, flushed: READY once every entity exists; MATCHED <topic> <n>
// whenever a match count changes; COMMAND/TRAJECTORY/TELEMETRY <arm> <id> per received sample;
// WROTE <topic> <n> once per second; REFUSED <what>: <error> when Cyclone refuses an entity
// (access control); DONE <received> at the end. A participant that cannot be created prints
// "ERROR <what>" on stderr and exits 1 (Cyclone's own messages precede it on stderr).
#include <dds/dds.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <thread>

#include "trocar/dds/domain.hpp"
#include "trocar/dds/endpoint.hpp"
#include "trocar/dds/participant.hpp"
#include "trocar/dds/qos.hpp"

namespace {

using namespace trocar::dds;
using Clock = std::chrono::steady_clock;

struct Args {
  std::string role;
  int domain = -1;
  std::string config;
  std::string arm;
  double seconds = 5.0;
  std::string marker = "joint0";
};

void say(const std::string& line) {
  std::fputs((line + "\n").c_str(), stdout);
  std::fflush(stdout);
}

[[noreturn]] void usage(const char* why) {
  std::fprintf(stderr,
               "sec_peer: %s\nusage: sec_peer daemon|console|monitor|create --domain D --config "
               "FILE --arm ARM [--seconds S] [--marker TEXT]\n",
               why);
  std::exit(2);
}

Args parse(int argc, char** argv) {
  if (argc < 2) usage("no role");
  Args a;
  a.role = argv[1];
  for (int i = 2; i < argc; i += 2) {
    const std::string key = argv[i];
    if (i + 1 >= argc) usage(("missing value of " + key).c_str());
    const std::string value = argv[i + 1];
    if (key == "--domain") {
      a.domain = std::atoi(value.c_str());
    } else if (key == "--config") {
      a.config = value;
    } else if (key == "--arm") {
      a.arm = value;
    } else if (key == "--seconds") {
      a.seconds = std::atof(value.c_str());
    } else if (key == "--marker") {
      a.marker = value;
    } else {
      usage(("unknown option " + key).c_str());
    }
  }
  if (a.domain < 0 || a.domain > trocar::dds::kMaxDomainId) usage("--domain 0..232 required");
  if (a.config.empty()) usage("--config required");
  if (a.arm.empty() && a.role != "create") usage("--arm required");
  return a;
}

/// Match counts reported once per change.
class MatchReporter {
 public:
  explicit MatchReporter(std::string topic) : topic_(std::move(topic)) {}
  void report(std::uint32_t count) {
    if (count != last_) {
      last_ = count;
      say("MATCHED " + topic_ + " " + std::to_string(count));
    }
  }

 private:
  std::string topic_;
  std::uint32_t last_ = 0;
};

/// Creates an entity (a unique_ptr), or reports REFUSED (access control) and returns null.
template <class Make>
auto try_create(const std::string& what, Make make) -> decltype(make()) {
  try {
    return make();
  } catch (const Error& e) {
    say("REFUSED " + what + ": " + e.what());
    return nullptr;
  }
}

int run_daemon(const Participant& p, const Args& a) {
  Topic<CommandSample> command_topic(p);
  Topic<JointTrajectorySample> trajectory_topic(p);
  Topic<JointTelemetrySample> telemetry_topic(p);
  Topic<ArmStatusSample> status_topic(p);
  Reader<CommandSample> commands(p, command_topic, command_qos(a.arm));
  Reader<JointTrajectorySample> trajectories(p, trajectory_topic, trajectory_qos(a.arm));
  Writer<JointTelemetrySample> telemetry(p, telemetry_topic, stream_qos(a.arm));
  Writer<ArmStatusSample> status(p, status_topic, arm_status_qos(a.arm));
  say("READY");

  Sample<JointTelemetrySample> t;
  (void)set_string(t->arm_id, a.arm);
  resize_sequence(t->name, 1);
  (void)set_string(t->name._buffer[0], a.marker);
  resize_sequence(t->position, 1);
  Sample<ArmStatusSample> s;
  (void)set_string(s->arm_id, a.arm);

  MatchReporter command_matches("command"), trajectory_matches("trajectory"),
      telemetry_matches("telemetry");
  int received = 0;
  const auto end = Clock::now() + std::chrono::duration<double>(a.seconds);
  auto next_publish = Clock::now();
  while (Clock::now() < end) {
    command_matches.report(commands.subscription_matched().current_count);
    trajectory_matches.report(trajectories.subscription_matched().current_count);
    telemetry_matches.report(telemetry.publication_matched().current_count);
    (void)commands.take([&](const CommandSample& c, const dds_sample_info_t&) {
      say(std::string("COMMAND ") + c.arm_id + " " + c.request_id);
      ++received;
    });
    (void)trajectories.take([&](const JointTrajectorySample& j, const dds_sample_info_t&) {
      say(std::string("TRAJECTORY ") + j.arm_id + " " + j.trajectory_id);
      ++received;
    });
    if (Clock::now() >= next_publish) {
      next_publish += std::chrono::milliseconds(20);
      ++t->tick;
      t->position._buffer[0] = 0.001 * static_cast<double>(t->tick);
      (void)telemetry.write(*t);
      (void)status.write(*s);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  say("DONE " + std::to_string(received));
  return 0;
}

int run_console(const Participant& p, const Args& a) {
  Topic<CommandSample> command_topic(p);
  Topic<JointTrajectorySample> trajectory_topic(p);
  auto commands = try_create("command writer", [&] {
    return std::make_unique<Writer<CommandSample>>(p, command_topic, command_qos(a.arm));
  });
  auto trajectories = try_create("trajectory writer", [&] {
    return std::make_unique<Writer<JointTrajectorySample>>(p, trajectory_topic,
                                                           trajectory_qos(a.arm));
  });
  say("READY");
  MatchReporter command_matches("command"), trajectory_matches("trajectory");
  Sample<CommandSample> c;
  (void)set_string(c->arm_id, a.arm);
  c->kind = trocar_v1_COMMAND_ENABLE;
  Sample<JointTrajectorySample> j;
  (void)set_string(j->arm_id, a.arm);
  j->start = trocar_v1_START_NOW;
  resize_sequence(j->joint_names, 1);
  (void)set_string(j->joint_names._buffer[0], "j0");
  resize_sequence(j->points, 1);
  resize_sequence(j->points._buffer[0].positions, 1);
  j->points._buffer[0].time_from_start.sec = 1;

  int written = 0;
  const auto end = Clock::now() + std::chrono::duration<double>(a.seconds);
  auto next_report = Clock::now() + std::chrono::seconds(1);
  while (Clock::now() < end) {
    if (commands) command_matches.report(commands->publication_matched().current_count);
    if (trajectories) trajectory_matches.report(trajectories->publication_matched().current_count);
    const std::string id = a.marker + "-" + std::to_string(written);
    (void)set_string(c->request_id, id);
    (void)set_string(j->trajectory_id, id);
    if (commands && commands->write(*c) == DDS_RETCODE_OK) ++written;
    if (trajectories) (void)trajectories->write(*j);
    if (Clock::now() >= next_report) {
      next_report += std::chrono::seconds(1);
      say("WROTE command " + std::to_string(written));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  say("DONE " + std::to_string(written));
  return 0;
}

int run_monitor(const Participant& p, const Args& a) {
  Topic<JointTelemetrySample> telemetry_topic(p);
  Reader<JointTelemetrySample> telemetry(p, telemetry_topic, stream_qos(a.arm));
  // A monitor may read, never command: Cyclone refuses even the command topic (a participant
  // may only create topics its permissions let it publish or subscribe).
  auto command_topic =
      try_create("command topic", [&] { return std::make_unique<Topic<CommandSample>>(p); });
  std::unique_ptr<Writer<CommandSample>> commands;
  if (command_topic) {
    commands = try_create("command writer", [&] {
      return std::make_unique<Writer<CommandSample>>(p, *command_topic, command_qos(a.arm));
    });
  }
  say("READY");
  MatchReporter telemetry_matches("telemetry");
  int received = 0;
  const auto end = Clock::now() + std::chrono::duration<double>(a.seconds);
  while (Clock::now() < end) {
    telemetry_matches.report(telemetry.subscription_matched().current_count);
    (void)telemetry.take([&](const JointTelemetrySample& t, const dds_sample_info_t&) {
      if (received++ < 3) {
        say(std::string("TELEMETRY ") + t.arm_id + " " +
            (t.name._length > 0 ? t.name._buffer[0] : "-"));
      }
    });
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  say("DONE " + std::to_string(received));
  return 0;
}

int run_create(const Participant& p) {
  Topic<CommandSample> command_topic(p);
  Topic<JointTrajectorySample> trajectory_topic(p);
  say("READY");
  say("DONE 0");
  return 0;
}

/// The participant's GUID as Cyclone prints it in its logs (four 32-bit words of the prefix).
std::string guid_text(const Participant& p) {
  dds_guid_t g{};
  if (dds_get_guid(p.get(), &g) != DDS_RETCODE_OK) return "?";
  char text[64];
  std::snprintf(text, sizeof text, "%02x%02x%02x%02x:%02x%02x%02x%02x:%02x%02x%02x%02x", g.v[0],
                g.v[1], g.v[2], g.v[3], g.v[4], g.v[5], g.v[6], g.v[7], g.v[8], g.v[9], g.v[10],
                g.v[11]);
  return text;
}

}  // namespace

int main(int argc, char** argv) {
  const Args a = parse(argc, argv);
  std::unique_ptr<Participant> participant;
  try {
    participant = std::make_unique<Participant>(
        ParticipantOptions{static_cast<dds_domainid_t>(a.domain), a.config});
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ERROR participant: %s\n", e.what());
    return 1;
  }
  say("PARTICIPANT " + guid_text(*participant));
  try {
    if (a.role == "daemon") return run_daemon(*participant, a);
    if (a.role == "console") return run_console(*participant, a);
    if (a.role == "monitor") return run_monitor(*participant, a);
    if (a.role == "create") return run_create(*participant);
    usage(("unknown role " + a.role).c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ERROR %s: %s\n", a.role.c_str(), e.what());
    return 1;
  }
}
