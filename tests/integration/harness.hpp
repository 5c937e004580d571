#pragma once
// The integration harness: real trocard and trocarctl processes, real Cyclone DDS on loopback.
//
// Network scope: every process gets CYCLONEDDS_URI = the project's loopback config, trocarctl gets
// it explicitly (--dds-config) and trocard uses its built-in copy of the same file; the harness
// asserts that config (loopback_only()) before it starts anything. Each test case has its own
// domain id (90 + index; TROCAR_IT_DOMAIN_BASE overrides the base) and arm id (pid + test name),
// and ctest runs each case as its own test, so `ctest -j2` is safe. Every wait is bounded.

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "trocar/dds/loopback_config.hpp"
#include "trocar/testing/child_process.hpp"

extern char** environ;

namespace trocar::integration {

using namespace std::chrono_literals;

inline const std::string kTrocard = TROCAR_IT_TROCARD;
inline const std::string kTrocarctl = TROCAR_IT_TROCARCTL;
inline const std::string kLoopbackConfig = TROCAR_IT_LOOPBACK_CONFIG;

inline std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

inline std::int64_t now_ms() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000 + ts.tv_nsec / 1'000'000;
}

/// Asserts that the config every process of the harness uses keeps DDS on loopback.
inline void assert_loopback_only() {
  ASSERT_TRUE(dds::is_loopback_only(read_file(kLoopbackConfig)))
      << kLoopbackConfig << " does not bind to lo / disable multicast / list only 127.0.0.1";
  ASSERT_TRUE(dds::is_loopback_only(dds::loopback_config_xml()))
      << "the built-in config of trocard and trocarctl is not loopback-only";
  const char* uri = std::getenv("CYCLONEDDS_URI");
  ASSERT_NE(uri, nullptr) << "the harness must run with CYCLONEDDS_URI set (ctest sets it)";
  ASSERT_EQ(std::string(uri), "file://" + kLoopbackConfig);
}

/// Domain id of a test case.
inline int domain_for(int index) {
  const char* base = std::getenv("TROCAR_IT_DOMAIN_BASE");
  return (base ? std::atoi(base) : 90) + index;
}

/// An arm id unique to this process and test (≤ 32 characters).
inline std::string arm_for(const std::string& suffix = "") {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string id = "it" + std::to_string(getpid()) + "-" + info->name();
  if (id.size() > 24) id.resize(24);
  return id + suffix;
}

/// A scratch directory of the test case.
inline std::string scratch_dir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const auto dir = std::filesystem::temp_directory_path() /
                   ("trocar-it-" + std::to_string(getpid()) + "-" + info->name());
  std::filesystem::create_directories(dir);
  return dir.string();
}

/// A child process with stdout+stderr in a file (trocar::test_process).
using Process = trocar::testing::ChildProcess;

struct CtlRun {
  int code = -1;
  std::string output;
  std::int64_t elapsed_ms = 0;
};

/// The trajectory id in `trocarctl send`'s output ("trajectory ID: accepted ...").
inline std::string trajectory_id_of(const std::string& send_output) {
  std::smatch m;
  if (std::regex_search(send_output, m, std::regex("trajectory (\\S+): accepted"))) return m[1];
  return "";
}

/// Waits until `p`'s output holds `needle` (bounded).
inline bool wait_output(const Process& p, const std::string& needle, std::int64_t timeout_ms) {
  const std::int64_t end = now_ms() + timeout_ms;
  while (now_ms() < end) {
    if (p.output().find(needle) != std::string::npos) return true;
    std::this_thread::sleep_for(20ms);
  }
  return false;
}

/// One test case's arm(s) on its own domain.
class Harness {
 public:
  explicit Harness(int index) : domain_(domain_for(index)), dir_(scratch_dir()) {}
  /// The scratch directory (logs) stays when the test failed.
  ~Harness() {
    if (!::testing::Test::HasFailure()) {
      std::error_code ec;
      std::filesystem::remove_all(dir_, ec);
    }
  }
  Harness(const Harness&) = delete;
  Harness& operator=(const Harness&) = delete;

  [[nodiscard]] int domain() const { return domain_; }
  [[nodiscard]] const std::string& dir() const { return dir_; }

  /// trocarctl's global options for `arm`.
  [[nodiscard]] std::vector<std::string> ctl_args(const std::string& arm,
                                                  const std::vector<std::string>& args,
                                                  double timeout_s = 5.0) const {
    std::vector<std::string> v{
        kTrocarctl,     "--arm",         arm,        "--domain", std::to_string(domain_),
        "--dds-config", kLoopbackConfig, "--timeout"};
    std::ostringstream t;
    t << timeout_s;
    v.push_back(t.str());
    v.insert(v.end(), args.begin(), args.end());
    return v;
  }

  /// Runs trocarctl to completion (bounded). A hung trocarctl is a failure (code -1).
  CtlRun ctl(const std::string& arm, const std::vector<std::string>& args, double timeout_s = 5.0,
             std::int64_t limit_ms = 60000) {
    const std::string log = dir_ + "/ctl-" + std::to_string(++runs_) + ".log";
    const std::int64_t t0 = now_ms();
    Process p(ctl_args(arm, args, timeout_s), log);
    const auto code = p.wait_exit(limit_ms);
    CtlRun r;
    r.elapsed_ms = now_ms() - t0;
    if (!code) p.kill(SIGKILL);
    r.code = code.value_or(-1);
    r.output = p.output();
    return r;
  }
  /// Starts trocarctl in the background.
  std::unique_ptr<Process> ctl_background(const std::string& arm,
                                          const std::vector<std::string>& args,
                                          double timeout_s = 5.0) {
    const std::string log = dir_ + "/ctl-bg-" + std::to_string(++runs_) + ".log";
    return std::make_unique<Process>(ctl_args(arm, args, timeout_s), log);
  }

  /// Starts trocard (sim config, this domain, `arm`) and waits until `trocarctl status` answers.
  std::unique_ptr<Process> start_daemon(const std::string& arm,
                                        const std::vector<std::string>& extra = {}) {
    std::vector<std::string> argv{kTrocard, "--arm-id", arm, "--dds-domain",
                                  std::to_string(domain_)};
    argv.insert(argv.end(), extra.begin(), extra.end());
    auto p = std::make_unique<Process>(argv, dir_ + "/trocard-" + arm + ".log");
    const CtlRun r = ctl(arm, {"status"}, 20.0, 30000);
    EXPECT_EQ(r.code, 0) << "trocard did not come up: " << r.output << "\n--- trocard:\n"
                         << p->output();
    // The daemon's own word on its DDS config: the built-in loopback one.
    EXPECT_NE(p->output().find("config: built-in loopback config"), std::string::npos)
        << p->output();
    return p;
  }

  /// The state in `trocarctl status --json` ("" if it failed).
  std::string state(const std::string& arm, std::string* json = nullptr) {
    const CtlRun r = ctl(arm, {"status", "--json"}, 3.0);
    if (json) *json = r.output;
    const auto k = r.output.find("\"state\":\"");
    if (r.code != 0 || k == std::string::npos) return "";
    const auto b = k + 9;
    return r.output.substr(b, r.output.find('"', b) - b);
  }

  /// Polls the state until it is `want` (bounded).
  bool wait_state(const std::string& arm, const std::string& want, std::int64_t timeout_ms) {
    const std::int64_t end = now_ms() + timeout_ms;
    while (now_ms() < end) {
      if (state(arm) == want) return true;
      std::this_thread::sleep_for(50ms);
    }
    return false;
  }

  /// The shipped sim config with the console stream's deadline set to `deadline_s`, written to
  /// the scratch directory. @return its path. The streaming tests use a deadline far above a busy
  /// machine's scheduling stalls (the test's console is an ordinary process: descheduled for
  /// longer than the shipped 20 ms, its stream would end, as it must, and the test could not
  /// judge what it checks); the deadline's own timing is tested in simulated time
  /// (stream_loop_test, stream_test) and measured by trocar-dds-bench --teleop.
  std::string stream_config(double deadline_s) const {
    std::string yaml = read_file(TROCAR_IT_SIM_CONFIG);
    const std::string key = "  deadline_s: 0.02\n";
    const auto at = yaml.find(key);
    EXPECT_NE(at, std::string::npos) << "the shipped config has no stream.deadline_s of 0.02";
    if (at != std::string::npos) {
      std::ostringstream v;
      v << "  deadline_s: " << deadline_s << "\n";
      yaml.replace(at, key.size(), v.str());
    }
    return write("trocard-stream.yaml", yaml);
  }

  /// Writes a file in the scratch directory. @return its path.
  std::string write(const std::string& name, const std::string& text) const {
    const std::string path = dir_ + "/" + name;
    std::ofstream(path) << text;
    return path;
  }

 private:
  int domain_;
  std::string dir_;
  int runs_ = 0;
};

/// Stops a daemon with SIGTERM and expects the controlled stop's exit 0.
inline void stop_daemon(Process& d) {
  d.kill(SIGTERM);
  const auto code = d.wait_exit(15000);
  ASSERT_TRUE(code.has_value()) << "trocard did not stop within 15 s after SIGTERM";
  EXPECT_EQ(*code, 0) << d.output();
}

}  // namespace trocar::integration
