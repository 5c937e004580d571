// The recording's client: one process that writes only once each writer has matched both the
// daemon's reader and the recorder's (a client that writes as soon as one reader matched loses
// its first request to whichever reader matched late), then enables the arm, runs a trajectory,
// a move, a trajectory naming an unknown joint (rejected) and a hold, each after the previous
// one's outcome.
//
// Its lease is the daemon's default dds.client_lease_s halved, as trocarctl's.
//
//   replay_client DOMAIN ARM     exit 0: every request answered; 1 otherwise
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include "trocar/dds/endpoint.hpp"
#include "trocar/dds/loopback_config.hpp"

namespace {

using namespace trocar;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

template <class Reader, class Sample>
int wait_outcome(Reader& r, const std::string& id, std::chrono::seconds limit) {
  const auto end = Clock::now() + limit;
  while (Clock::now() < end) {
    int outcome = -1;
    (void)r.take(
        [&](const Sample& s, const dds_sample_info_t&) {
          const char* got = nullptr;
          if constexpr (requires { s.request_id; }) {
            got = s.request_id;
          } else {
            got = s.trajectory_id;
          }
          if (id == got && s.outcome != trocar_v1_OUTCOME_ACCEPTED) outcome = s.outcome;
        },
        64);
    if (outcome >= 0) {
      std::printf("%s: outcome %d\n", id.c_str(), outcome);
      // Replay reproduces send times, not causality: a request sent within a few ticks of the
      // outcome it waited for could, replayed, overtake it (a move replacing the trajectory
      // before its last tick). The gap keeps the run's order robust to the replay's jitter.
      std::this_thread::sleep_for(200ms);
      return outcome;
    }
    std::this_thread::sleep_for(2ms);
  }
  std::printf("%s: no outcome\n", id.c_str());
  return -1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: replay_client DOMAIN ARM\n");
    return 2;
  }
  const std::string arm = argv[2];
  dds::Participant p(dds::ParticipantOptions{static_cast<dds_domainid_t>(std::atoi(argv[1])),
                                             dds::loopback_config_xml()});
  dds::Topic<dds::CommandSample> command_topic(p);
  dds::Topic<dds::JointTrajectorySample> trajectory_topic(p);
  dds::Topic<dds::JointMoveSample> move_topic(p);
  dds::Topic<dds::CommandReplySample> reply_topic(p);
  dds::Topic<dds::TrajectoryStatusSample> status_topic(p);
  dds::Writer<dds::CommandSample> command(p, command_topic, dds::command_qos(arm, 250ms));
  dds::Writer<dds::JointTrajectorySample> trajectory(p, trajectory_topic,
                                                     dds::trajectory_qos(arm, 250ms));
  dds::Writer<dds::JointMoveSample> move(p, move_topic, dds::trajectory_qos(arm, 250ms));
  dds::Reader<dds::CommandReplySample> reply(p, reply_topic, dds::reply_qos(arm));
  dds::Reader<dds::TrajectoryStatusSample> status(p, status_topic, dds::reply_qos(arm));
  const auto end = Clock::now() + 20s;
  while (command.publication_matched().current_count < 2 ||
         trajectory.publication_matched().current_count < 2 ||
         move.publication_matched().current_count < 2 ||
         reply.subscription_matched().current_count < 1 ||
         status.subscription_matched().current_count < 1) {
    if (Clock::now() > end) {
      std::fprintf(stderr, "replay_client: the daemon and the recorder did not both match\n");
      return 1;
    }
    std::this_thread::sleep_for(5ms);
  }
  int failures = 0;
  const auto send_command = [&](const char* id, trocar_v1_CommandKind kind) {
    dds::Sample<dds::CommandSample> c;
    dds::set_string(c->arm_id, arm);
    dds::set_string(c->request_id, id);
    c->kind = kind;
    if (command.write(*c) != DDS_RETCODE_OK) ++failures;
    if (wait_outcome<decltype(reply), dds::CommandReplySample>(reply, id, 10s) < 0) ++failures;
  };
  const auto send_trajectory = [&](const char* id, std::vector<std::string> joints) {
    dds::Sample<dds::JointTrajectorySample> t;
    dds::set_string(t->arm_id, arm);
    dds::set_string(t->trajectory_id, id);
    t->start = trocar_v1_START_NOW;
    dds::resize_sequence(t->joint_names, static_cast<std::uint32_t>(joints.size()));
    for (std::uint32_t j = 0; j < joints.size(); ++j) {
      (void)dds::set_string(t->joint_names._buffer[j], joints[j]);
    }
    // 2 s of a 1 Hz sine (0.15 rad) from the hold pose, a point every 20 ms.
    constexpr std::uint32_t kPoints = 100;
    dds::resize_sequence(t->points, kPoints);
    for (std::uint32_t k = 0; k < kPoints; ++k) {
      const double s = 0.02 * (k + 1);
      std::vector<double> q(joints.size(), 0.15 * std::sin(2.0 * M_PI * s));
      dds::assign_sequence(t->points._buffer[k].positions, q);
      t->points._buffer[k].time_from_start.sec = static_cast<std::int32_t>(s);
      t->points._buffer[k].time_from_start.nanosec =
          static_cast<std::uint32_t>(std::llround((s - std::floor(s)) * 1e9));
    }
    if (trajectory.write(*t) != DDS_RETCODE_OK) ++failures;
    if (wait_outcome<decltype(status), dds::TrajectoryStatusSample>(status, id, 10s) < 0) {
      ++failures;
    }
  };
  send_command("enable-1", trocar_v1_COMMAND_ENABLE);
  send_trajectory("sine-1", {"joint_10", "joint_11"});
  {
    dds::Sample<dds::JointMoveSample> m;
    dds::set_string(m->arm_id, arm);
    dds::set_string(m->move_id, "move-1");
    dds::resize_sequence(m->name, 1);
    (void)dds::set_string(m->name._buffer[0], "joint_10");
    dds::assign_sequence(m->position, std::vector<double>{0.1});
    if (move.write(*m) != DDS_RETCODE_OK) ++failures;
    if (wait_outcome<decltype(status), dds::TrajectoryStatusSample>(status, "move-1", 10s) < 0) {
      ++failures;
    }
  }
  send_trajectory("unknown-joint-1", {"joint_10", "joint_99"});
  send_command("hold-1", trocar_v1_COMMAND_HOLD);
  return failures == 0 ? 0 : 1;
}
