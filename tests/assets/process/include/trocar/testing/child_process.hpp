#pragma once
/// @file
/// A child process for tests that run real programs: stdout and stderr go to a log file, stdin
/// is /dev/null, the child starts with every signal unblocked and at its default disposition (a
/// test binary may block SIGTERM/SIGINT, and trocard must still be stoppable by them), every wait
/// is bounded, and a child still running when its ChildProcess is destroyed is killed (SIGKILL),
/// so a failed assertion never leaves a daemon behind.

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace trocar::testing {

/// The whole text of a file ("" if it cannot be read).
inline std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

/// A child process; see the file comment.
class ChildProcess {
 public:
  /// Starts argv[0] (an absolute path, or a name looked up in PATH) with its output in `log`.
  /// A program that cannot be started leaves pid() at -1 and wait_exit() returns -1.
  ChildProcess(std::vector<std::string> argv, std::string log) : log_(std::move(log)) {
    std::vector<char*> args;
    for (auto& a : argv) args.push_back(a.data());
    args.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, log_.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                     0644);
    posix_spawn_file_actions_adddup2(&fa, STDOUT_FILENO, STDERR_FILENO);
    posix_spawn_file_actions_addopen(&fa, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
    posix_spawnattr_t attr;
    posix_spawnattr_init(&attr);
    sigset_t none, all;
    sigemptyset(&none);
    sigfillset(&all);
    posix_spawnattr_setsigmask(&attr, &none);
    posix_spawnattr_setsigdefault(&attr, &all);
    posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
    const int rc = posix_spawnp(&pid_, args[0], &fa, &attr, args.data(), environ);
    posix_spawn_file_actions_destroy(&fa);
    posix_spawnattr_destroy(&attr);
    if (rc != 0) pid_ = -1;
    cmd_ = argv.empty() ? "" : argv[0];
    for (std::size_t i = 1; i < argv.size(); ++i) cmd_ += " " + argv[i];
  }
  ~ChildProcess() {
    if (running()) {
      ::kill(pid_, SIGKILL);
      (void)wait_exit(5000);
    }
  }
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  [[nodiscard]] bool running() const { return pid_ > 0 && !status_; }
  [[nodiscard]] pid_t pid() const { return pid_; }
  void kill(int sig) const {
    if (running()) ::kill(pid_, sig);
  }
  /// Waits for the exit. @return the exit code, 128 + signal, -1 if it never started, or
  /// nullopt when it is still running after `timeout_ms`.
  std::optional<int> wait_exit(std::int64_t timeout_ms) {
    if (status_) return status_;
    if (pid_ <= 0) return -1;
    const std::int64_t end = monotonic_ms() + timeout_ms;
    for (;;) {
      int st = 0;
      if (waitpid(pid_, &st, WNOHANG) == pid_) {
        status_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
        return status_;
      }
      if (monotonic_ms() > end) return std::nullopt;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }
  /// What the child has written so far.
  [[nodiscard]] std::string output() const { return read_text(log_); }
  /// The command line, for failure messages.
  [[nodiscard]] const std::string& command() const { return cmd_; }

  static std::int64_t monotonic_ms() {
    timespec ts{};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<std::int64_t>(ts.tv_sec) * 1000 + ts.tv_nsec / 1'000'000;
  }

 private:
  pid_t pid_ = -1;
  std::optional<int> status_;
  std::string log_;
  std::string cmd_;
};

/// A program run to its end.
struct RunResult {
  int code = -1;  ///< exit code, 128 + signal; -1: did not start or hung (killed).
  std::string output;
};

/// Runs a program to its end, at most `timeout_ms` (a hung one is killed and reported as -1).
inline RunResult run(const std::vector<std::string>& argv, const std::string& log,
                     std::int64_t timeout_ms = 60000) {
  ChildProcess c(argv, log);
  std::optional<int> code = c.wait_exit(timeout_ms);
  if (!code) {
    c.kill(SIGKILL);
    (void)c.wait_exit(5000);
  }
  return RunResult{code.value_or(-1), c.output()};
}

}  // namespace trocar::testing
