#pragma once
// Shared helpers of the DDS Security tests: files, shell commands (tools/trocar-pki), and child
// processes whose output is read line by line with bounded waits.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

extern char** environ;

namespace trocar::security_testing {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

// --- helpers ----------------------------------------------------------------------------------

inline std::string read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

inline void write_file(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
}

inline std::size_t count_of(const std::string& haystack, const std::string& needle) {
  std::size_t n = 0;
  for (auto pos = haystack.find(needle); pos != std::string::npos;
       pos = haystack.find(needle, pos + 1)) {
    ++n;
  }
  return n;
}

inline std::string replace_all(std::string text, const std::string& from, const std::string& to) {
  for (auto pos = text.find(from); pos != std::string::npos;
       pos = text.find(from, pos + to.size())) {
    text.replace(pos, from.size(), to);
  }
  return text;
}

inline std::string quote(const std::string& arg) {
  std::string q = "'";
  for (char c : arg) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

struct RunResult {
  int exit_code = -1;
  std::string output;  // stdout and stderr
};

/// Runs a shell command (at most 60 s), capturing stdout and stderr.
inline RunResult run(const std::string& command) {
  RunResult r;
  const std::string full = "timeout 60 " + command + " 2>&1";
  FILE* pipe = popen(full.c_str(), "r");
  if (pipe == nullptr) return r;
  std::array<char, 4096> buf{};
  while (std::fgets(buf.data(), static_cast<int>(buf.size()), pipe) != nullptr)
    r.output += buf.data();
  const int status = pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

inline RunResult pki(const std::string& args) {
  return run("env TROCAR_PKI_QUIET=1 " + quote(TROCAR_PKI) + " " + args);
}

/// A child process (sec_peer unless args[0] is a path): stdout read line by line through a pipe,
/// stderr into a file. Killed on destruction if still running.
class Peer {
 public:
  Peer(const std::vector<std::string>& args, const fs::path& stderr_path)
      : stderr_path_(stderr_path) {
    int fds[2];
    // Close-on-exec: later children must not inherit this pipe (dup2 clears it for stdout).
    if (pipe2(fds, O_CLOEXEC) != 0) throw std::runtime_error("pipe2");
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, fds[1], STDOUT_FILENO);
    posix_spawn_file_actions_addclose(&actions, fds[0]);
    posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, stderr_path.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
    std::vector<std::string> argv_s = args;
    if (argv_s.empty() || argv_s[0].find('/') == std::string::npos) {
      argv_s.insert(argv_s.begin(), TROCAR_SEC_PEER);
    }
    std::vector<char*> argv;
    for (auto& a : argv_s) argv.push_back(a.data());
    argv.push_back(nullptr);
    const int rc = posix_spawn(&pid_, argv[0], &actions, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    close(fds[1]);
    fd_ = fds[0];
    if (rc != 0) throw std::runtime_error("posix_spawn " + argv_s[0]);
  }
  ~Peer() {
    if (pid_ > 0) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
    if (fd_ >= 0) close(fd_);
  }
  Peer(const Peer&) = delete;
  Peer& operator=(const Peer&) = delete;

  /// Waits until a line starting with `prefix` has been printed. @return it, or nothing.
  std::optional<std::string> wait_for(std::string_view prefix, std::chrono::milliseconds timeout) {
    const auto end = Clock::now() + timeout;
    std::size_t checked = 0;
    while (true) {
      for (; checked < lines_.size(); ++checked) {
        if (lines_[checked].starts_with(prefix)) return lines_[checked];
      }
      if (eof_ || Clock::now() >= end) return std::nullopt;
      pump(end);
    }
  }

  /// Reads output for `duration` (or until the process closes its stdout).
  void drain(std::chrono::milliseconds duration) {
    const auto end = Clock::now() + duration;
    while (!eof_ && Clock::now() < end) pump(end);
    if (eof_ && Clock::now() < end) std::this_thread::sleep_until(end);
  }

  /// Waits for the process to end (reading its output). @return its exit code, -1 on timeout.
  int wait_exit(std::chrono::milliseconds timeout) {
    const auto end = Clock::now() + timeout;
    while (!eof_ && Clock::now() < end) pump(end);
    while (Clock::now() < end) {
      int status = 0;
      const pid_t r = waitpid(pid_, &status, WNOHANG);
      if (r == pid_) {
        pid_ = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      std::this_thread::sleep_for(10ms);
    }
    return -1;
  }

  [[nodiscard]] int count(std::string_view prefix) const {
    return static_cast<int>(std::count_if(
        lines_.begin(), lines_.end(), [&](const std::string& l) { return l.starts_with(prefix); }));
  }
  [[nodiscard]] bool any_contains(std::string_view text) const {
    return std::any_of(lines_.begin(), lines_.end(),
                       [&](const std::string& l) { return l.find(text) != std::string::npos; });
  }
  /// Highest "MATCHED <topic> n" printed.
  [[nodiscard]] int max_matched(const std::string& topic) const {
    int best = 0;
    for (const auto& l : lines_) {
      if (l.starts_with("MATCHED " + topic + " ")) {
        best = std::max(best, std::atoi(l.c_str() + 9 + topic.size()));
      }
    }
    return best;
  }
  [[nodiscard]] std::string output() const {
    std::string all;
    for (const auto& l : lines_) all += l + "\n";
    return all;
  }
  [[nodiscard]] std::string error_output() const { return read_file(stderr_path_); }
  /// Everything, for failure messages.
  [[nodiscard]] std::string dump() const {
    return "--- stdout\n" + output() + "--- stderr\n" + error_output();
  }

 private:
  void pump(Clock::time_point end) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now());
    pollfd p{fd_, POLLIN, 0};
    if (poll(&p, 1, static_cast<int>(std::max<long>(1, left.count()))) <= 0) return;
    std::array<char, 4096> buf{};
    const ssize_t n = read(fd_, buf.data(), buf.size());
    if (n <= 0) {
      eof_ = true;
      return;
    }
    partial_.append(buf.data(), static_cast<std::size_t>(n));
    for (auto nl = partial_.find('\n'); nl != std::string::npos; nl = partial_.find('\n')) {
      lines_.push_back(partial_.substr(0, nl));
      partial_.erase(0, nl + 1);
    }
  }

  pid_t pid_ = -1;
  int fd_ = -1;
  bool eof_ = false;
  fs::path stderr_path_;
  std::string partial_;
  std::vector<std::string> lines_;
};

/// Polls `pred` every 10 ms until it holds or `timeout` passes.
template <class Pred>
bool wait_until(Pred pred, std::chrono::milliseconds timeout) {
  const auto end = Clock::now() + timeout;
  while (!pred()) {
    if (Clock::now() > end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

/// Domain ids 90–99 from the pid (the plain DDS suites use 10–89); TROCAR_SEC_TEST_DOMAIN
/// overrides.
inline int test_domain() {
  if (const char* forced = std::getenv("TROCAR_SEC_TEST_DOMAIN")) return std::atoi(forced);
  return 90 + static_cast<int>(static_cast<unsigned>(getpid()) % 10);
}

}  // namespace trocar::security_testing
