// trocard as a process: sd_notify over a real AF_UNIX datagram socket (READY=1, WATCHDOG=1 only
// while the RT loop progresses, STOPPING=1), SIGTERM → exit 0, and --check-config exit codes.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;

struct Message {
  std::string text;
  double t = 0.0;  // seconds since the daemon was started
};

class NotifySocket {
 public:
  NotifySocket() {
    path_ = "/tmp/trocar-notify-" + std::to_string(getpid()) + ".sock";
    unlink(path_.c_str());
    fd_ = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::strncpy(addr.sun_path, path_.c_str(), sizeof(addr.sun_path) - 1);
    if (bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
      ADD_FAILURE() << "bind " << path_ << ": " << std::strerror(errno);
    }
    timeval tv{0, 20000};
    setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  }
  ~NotifySocket() {
    close(fd_);
    unlink(path_.c_str());
  }
  // One datagram may carry several newline-separated assignments.
  void receive(std::vector<Message>& out, Clock::time_point t0) {
    char buf[4096];
    const ssize_t n = recv(fd_, buf, sizeof buf - 1, 0);
    if (n <= 0) return;
    buf[n] = '\0';
    const double t = std::chrono::duration<double>(Clock::now() - t0).count();
    std::string s(buf);
    std::size_t start = 0;
    while (start < s.size()) {
      auto end = s.find('\n', start);
      if (end == std::string::npos) end = s.size();
      out.push_back({s.substr(start, end - start), t});
      start = end + 1;
    }
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  int fd_ = -1;
};

pid_t spawn(const std::vector<std::string>& args, const std::vector<std::string>& env_extra) {
  const pid_t pid = fork();
  if (pid == 0) {
    for (const auto& e : env_extra) putenv(const_cast<char*>(e.c_str()));
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  return pid;
}

int wait_exit(pid_t pid, double timeout_s) {
  const auto until = Clock::now() + std::chrono::duration<double>(timeout_s);
  int status = 0;
  while (Clock::now() < until) {
    if (waitpid(pid, &status, WNOHANG) == pid) {
      return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    }
    usleep(10000);
  }
  kill(pid, SIGKILL);
  waitpid(pid, &status, 0);
  return -1;
}

int run(const std::vector<std::string>& args) { return wait_exit(spawn(args, {}), 30.0); }

// Runs a shell command; returns its exit code and its stdout + stderr.
int run_capturing(const std::string& command, std::string& output) {
  output.clear();
  FILE* p = popen((command + " 2>&1").c_str(), "r");
  if (p == nullptr) return -1;
  char buf[4096];
  std::size_t n = 0;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) output.append(buf, n);
  const int status = pclose(p);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

std::string shipped_config() {
  std::string text;
  run_capturing(std::string(TROCARD_PATH) + " --print-default-config", text);
  return text;
}

TEST(TrocardProcessTest, NotifiesReadyPingsWatchdogOnlyWhileLoopProgressesAndStopsOnSigterm) {
  NotifySocket sock;
  std::vector<std::string> env = {"NOTIFY_SOCKET=" + sock.path(), "WATCHDOG_USEC=200000"};
  const auto t0 = Clock::now();
  // Stall the RT loop for 1.5 s once it has run 1000 ticks.
  // --no-dds: this test is about sd_notify; DDS has its own tests (tests/integration).
  const pid_t pid = spawn({TROCARD_FAULT_HOOKS_PATH, "--no-dds", "--log-level", "warn",
                           "--test-stall-at-tick", "1000", "--test-stall-ms", "1500"},
                          env);
  std::vector<Message> msgs;
  bool sent_term = false;
  bool exited = false;
  // SIGTERM once the pings have resumed after the stall and 5 more have arrived: judged by
  // events, not seconds (the loop reaches tick 1000 when the machine lets it; under ASan beside
  // other suites that took up to 9 s). Past 60 s the machine is too slow to judge.
  // The number of pings after the stall as the pings show it (-1: no stall seen yet).
  auto pings_after_stall = [&msgs] {
    double last = -1.0;
    int after = -1;
    for (const auto& m : msgs) {
      if (m.text != "WATCHDOG=1") continue;
      if (after >= 0) ++after;
      if (after < 0 && last >= 0.0 && m.t - last > 1.2) after = 0;
      last = m.t;
    }
    return after;
  };
  constexpr double kTooSlowS = 60.0;
  while (std::chrono::duration<double>(Clock::now() - t0).count() < kTooSlowS) {
    sock.receive(msgs, t0);
    if (!sent_term && pings_after_stall() >= 5) {
      kill(pid, SIGTERM);
      sent_term = true;
    }
    int status = 0;
    if (waitpid(pid, &status, WNOHANG) == pid) {
      exited = true;
      ASSERT_TRUE(sent_term) << "trocard exited by itself: status " << status;
      ASSERT_TRUE(WIFEXITED(status));
      EXPECT_EQ(WEXITSTATUS(status), 0) << "controlled stop must exit 0";
      break;
    }
  }
  if (!exited) {
    kill(pid, SIGKILL);
    waitpid(pid, nullptr, 0);
  }
  sock.receive(msgs, t0);
  std::string timeline;  // printed with any failure below
  for (const auto& m : msgs) timeline += "  " + std::to_string(m.t) + " " + m.text + "\n";
  ASSERT_TRUE(exited) << "machine too slow to judge: no stall and 5 pings after it, or no exit "
                         "after SIGTERM, within "
                      << kTooSlowS << " s (SIGTERM sent: " << sent_term << "); notifications:\n"
                      << timeline;
  SCOPED_TRACE("notifications (seconds since spawn):\n" + timeline);
  double ready_at = -1, stopping_at = -1;
  std::vector<double> pings;
  for (const auto& m : msgs) {
    if (m.text == "READY=1" && ready_at < 0) ready_at = m.t;
    if (m.text == "WATCHDOG=1") pings.push_back(m.t);
    if (m.text == "STOPPING=1") stopping_at = m.t;
  }
  ASSERT_GE(ready_at, 0.0) << "no READY=1";
  EXPECT_GT(stopping_at, ready_at) << "no STOPPING=1 after SIGTERM";
  ASSERT_GE(pings.size(), 10u);
  EXPECT_GE(pings.front(), ready_at);
  // The largest gap between pings is the stall (1.5 s; pings are every 50 ms otherwise), and
  // pings resume after it.
  double max_gap = 0.0, gap_end = 0.0;
  for (std::size_t i = 1; i < pings.size(); ++i) {
    if (pings[i] - pings[i - 1] > max_gap) {
      max_gap = pings[i] - pings[i - 1];
      gap_end = pings[i];
    }
  }
  EXPECT_GT(max_gap, 1.2) << "the watchdog kept being pinged while the loop was stalled";
  EXPECT_LT(max_gap, 3.0);
  EXPECT_LT(gap_end, pings.back() + 1e-9);
  int after = 0;
  for (double p : pings) after += p > gap_end ? 1 : 0;
  EXPECT_GE(after, 3) << "pings must resume when the loop progresses again";
}

TEST(TrocardProcessTest, CheckConfigExitsZeroForValidAndTwoForInvalid) {
  const std::string good = "/tmp/trocar-check-good-" + std::to_string(getpid()) + ".yaml";
  const std::string bad = "/tmp/trocar-check-bad-" + std::to_string(getpid()) + ".yaml";
  ASSERT_EQ(std::system((std::string(TROCARD_PATH) + " --print-default-config > " + good).c_str()),
            0);
  {
    std::ifstream in(good);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    text += "bogus_key: 1\n";
    std::ofstream(bad) << text;
  }
  EXPECT_EQ(run({TROCARD_PATH, "--check-config", good}), 0);
  EXPECT_EQ(run({TROCARD_PATH, "--check-config", bad}), 2);
  EXPECT_EQ(run({TROCARD_PATH, "--no-such-option"}), 2);
  unlink(good.c_str());
  unlink(bad.c_str());
}

// --check-config and the daemon agree on dds.domain_id: every id the loader accepts, trocard
// joins (its bridge creates the DDS participant there), up to Cyclone's own bound 232; beyond it
// both refuse, naming the key and the range.
TEST(TrocardProcessTest, StartsOnEveryDomainIdCheckConfigAcceptsAndBothRefuseTheOthers) {
  const std::string text = shipped_config();
  const std::string shipped_line = "  domain_id: 0\n";
  const auto at = text.find(shipped_line);
  ASSERT_NE(at, std::string::npos);
  const std::string arm = "proc-domain-" + std::to_string(getpid());
  for (const int d : {231, 232}) {
    const std::string path =
        "/tmp/trocar-domain-" + std::to_string(d) + "-" + std::to_string(getpid()) + ".yaml";
    std::string edited = text;
    edited.replace(at, shipped_line.size(), "  domain_id: " + std::to_string(d) + "\n");
    std::ofstream(path) << edited;
    std::string out;
    EXPECT_EQ(run_capturing(std::string(TROCARD_PATH) + " --check-config " + path, out), 0) << out;
    // Runs 1 s and stops by itself; 0 only if the DDS interface came up on that domain.
    EXPECT_EQ(run_capturing(std::string(TROCARD_PATH) + " --config " + path + " --arm-id " + arm +
                                " --log-level info --duration 1",
                            out),
              0)
        << out;
    EXPECT_NE(out.find("on domain " + std::to_string(d)), std::string::npos) << out;
    EXPECT_EQ(run_capturing(std::string(TROCARD_PATH) + " --dds-domain " + std::to_string(d) +
                                " --arm-id " + arm + " --log-level info --duration 1",
                            out),
              0)
        << out;
    EXPECT_NE(out.find("on domain " + std::to_string(d)), std::string::npos) << out;
    unlink(path.c_str());
  }
  for (const int d : {233, -1}) {
    const std::string path = "/tmp/trocar-domain-bad-" + std::to_string(getpid()) + ".yaml";
    std::string edited = text;
    edited.replace(at, shipped_line.size(), "  domain_id: " + std::to_string(d) + "\n");
    std::ofstream(path) << edited;
    std::string out;
    EXPECT_EQ(run_capturing(std::string(TROCARD_PATH) + " --check-config " + path, out), 2) << out;
    EXPECT_NE(out.find("dds.domain_id: " + std::to_string(d) + " must be in [0, 232]"),
              std::string::npos)
        << out;
    EXPECT_EQ(run_capturing(std::string(TROCARD_PATH) + " --config " + path + " --duration 1", out),
              2)
        << out;
    EXPECT_NE(out.find("dds.domain_id: " + std::to_string(d) + " must be in [0, 232]"),
              std::string::npos)
        << out;
    unlink(path.c_str());
  }
  std::string out;
  EXPECT_EQ(run_capturing(std::string(TROCARD_PATH) + " --dds-domain 233 --duration 1", out), 2)
      << out;
  EXPECT_NE(out.find("--dds-domain"), std::string::npos) << out;
  EXPECT_NE(out.find("232"), std::string::npos) << out;
}

}  // namespace
