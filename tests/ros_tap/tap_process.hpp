#pragma once
// Runs trocar-ros-tap (or any program) as a child process with its output in a file; every wait
// is bounded. Shared by the tap's tests and the ROS 2 profile's end-to-end test.

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace trocar::ros_tap::testing {

inline std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

/// A child process; killed (SIGKILL) when destroyed still running.
class Child {
 public:
  Child(std::vector<std::string> argv, std::string log) : log_(std::move(log)) {
    std::vector<char*> args;
    for (auto& a : argv) args.push_back(a.data());
    args.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, log_.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                     0644);
    posix_spawn_file_actions_adddup2(&fa, STDOUT_FILENO, STDERR_FILENO);
    posix_spawn_file_actions_addopen(&fa, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
    if (posix_spawnp(&pid_, args[0], &fa, nullptr, args.data(), environ) != 0) pid_ = -1;
    posix_spawn_file_actions_destroy(&fa);
  }
  ~Child() {
    if (pid_ > 0 && !code_) {
      ::kill(pid_, SIGKILL);
      (void)wait(std::chrono::seconds(5));
    }
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  /// The exit code (128 + signal when killed), nullopt when it is still running after `timeout`.
  std::optional<int> wait(std::chrono::milliseconds timeout) {
    if (code_ || pid_ <= 0) return pid_ <= 0 ? std::optional<int>(-1) : code_;
    const auto end = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      int st = 0;
      if (waitpid(pid_, &st, WNOHANG) == pid_) {
        code_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
        return code_;
      }
      if (std::chrono::steady_clock::now() > end) return std::nullopt;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }
  void kill(int sig) const {
    if (pid_ > 0 && !code_) ::kill(pid_, sig);
  }
  [[nodiscard]] std::string output() const { return read_text(log_); }

 private:
  pid_t pid_ = -1;
  std::optional<int> code_;
  std::string log_;
};

/// Runs a program to its end (at most `timeout`; a hung one is killed and reported as -1).
struct Run {
  int code = -1;
  std::string output;
};
inline Run run(const std::vector<std::string>& argv, const std::string& log,
               std::chrono::milliseconds timeout = std::chrono::seconds(60)) {
  Child c(argv, log);
  const auto code = c.wait(timeout);
  if (!code) c.kill(SIGKILL);
  return Run{code.value_or(-1), c.output()};
}

}  // namespace trocar::ros_tap::testing
