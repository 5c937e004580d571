// Two processes over real loopback UDP: a trajectory arrives from another process, and when that
// process is killed (SIGKILL, no goodbye) the daemon-side reader sees its writer lose liveliness.

#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <string>

#include "dds_test_support.hpp"
#include "trocar/dds/convert.hpp"

extern char** environ;

namespace trocar::dds {
namespace {

using namespace testing;

/// A dds_test_peer child, killed and reaped on destruction.
class PeerProcess {
 public:
  explicit PeerProcess(const std::string& arm) {
    const std::string domain = std::to_string(test_domain_id());
    const std::string config = loopback_config();
    std::string path = TROCAR_DDS_TEST_PEER;
    char* argv[] = {path.data(), const_cast<char*>(domain.c_str()),
                    const_cast<char*>(config.c_str()), const_cast<char*>(arm.c_str()), nullptr};
    if (posix_spawn(&pid_, path.c_str(), nullptr, nullptr, argv, environ) != 0) pid_ = -1;
  }
  ~PeerProcess() { kill_now(); }
  PeerProcess(const PeerProcess&) = delete;
  PeerProcess& operator=(const PeerProcess&) = delete;

  [[nodiscard]] bool started() const noexcept { return pid_ > 0; }
  void kill_now() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      int status = 0;
      waitpid(pid_, &status, 0);
      pid_ = -1;
    }
  }

 private:
  pid_t pid_ = -1;
};

TEST(PeerProcessTest, TrajectoryFromAnotherProcessArrivesAndItsDeathIsNoticedByLiveliness) {
  const std::string arm = test_arm_id();
  Participant daemon(test_participant_options());
  Topic<JointTrajectorySample> topic(daemon);
  Reader<JointTrajectorySample> reader(daemon, topic, trajectory_qos(arm, std::chrono::seconds(1)));

  PeerProcess peer(arm);
  ASSERT_TRUE(peer.started()) << "cannot start " << TROCAR_DDS_TEST_PEER;
  std::string id;
  ASSERT_EQ(
      take_within(
          reader,
          [&](const JointTrajectorySample& s, const dds_sample_info_t&) {
            const Result<TrajectoryRequest> r = from_sample(s, IncomingOptions{arm, 0, 3600.0, 0});
            ASSERT_TRUE(r.ok()) << r.rejection().text;
            id = r.value().trajectory_id;
            EXPECT_EQ(r.value().trajectory.joint_names, (std::vector<std::string>{"j10", "j11"}));
          },
          1, 10s),
      1)
      << "no trajectory from the peer process within 10 s (discovery over loopback failed?)";
  EXPECT_EQ(id.rfind("peer/", 0), 0u);
  ASSERT_TRUE(wait_until([&] { return reader.liveliness_changed().alive_count == 1; }));

  peer.kill_now();  // SIGKILL: no unregister, no goodbye; only the 300 ms lease tells
  dds_liveliness_changed_status_t s{};
  const bool lost = wait_until(
      [&] {
        s = reader.liveliness_changed();
        return s.alive_count == 0;
      },
      5s);
  ASSERT_TRUE(lost) << "the killed peer's writer still counts as alive after 5 s";
}

}  // namespace
}  // namespace trocar::dds
