// A second process for the DDS tests: joins the test domain with the loopback config, publishes
// one JointTrajectory (liveliness lease 300 ms) for the given arm, says "ready" and waits to be
// killed. Usage: dds_test_peer <domain id> <config> <arm id>

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include "trocar/dds/convert.hpp"

int main(int argc, char** argv) {
  using namespace trocar::dds;
  if (argc != 4) {
    std::fprintf(stderr, "usage: dds_test_peer <domain id> <config> <arm id>\n");
    return 2;
  }
  try {
    Participant participant({static_cast<dds_domainid_t>(std::atoi(argv[1])), argv[2]});
    const std::string arm = argv[3];
    Topic<JointTrajectorySample> topic(participant);
    Writer<JointTrajectorySample> writer(participant, topic,
                                         trajectory_qos(arm, std::chrono::milliseconds(300)));
    TrajectoryRequest request;
    request.trajectory_id = "peer/" + std::to_string(getpid());
    request.trajectory.joint_names = {"j10", "j11"};
    request.trajectory.points = {{{0.1, 0.2}, {}, {}, 1.0}};
    Sample<JointTrajectorySample> sample;
    to_sample(arm, request, *sample);
    // Transient-local is not part of the trajectory QoS: wait for the reader before writing.
    for (int i = 0; i < 500 && writer.publication_matched().current_count == 0; ++i) usleep(10'000);
    if (writer.write(*sample) != DDS_RETCODE_OK) return 1;
    std::printf("ready\n");
    std::fflush(stdout);
    for (;;) pause();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dds_test_peer: %s\n", e.what());
    return 1;
  }
}
