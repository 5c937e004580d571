// The cost of the whole control tick (HAL read → supervisor → trajectory → controller → limits →
// HAL write → telemetry) in operation counts, never in wall-clock time: the instructions one
// ControlLoop::tick retires, counted exactly by single-stepping it (ptrace) in a child process.
// The count is the same on a quiet machine and beside a CPU hog; it only depends on the code and
// the tick's inputs (simulated time, the ideal HAL).

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/ptrace.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "trocar/app/daemon_config.hpp"
#include "trocar/ideal_bus/ideal_bus.hpp"
#include "trocar/runtime/control_loop.hpp"
#include "trocar/testing/allocation_counter.hpp"

namespace trocar::runtime {
namespace {

using app::DaemonConfig;

// The shipped config with `n` copies of its first joint (joint_1 .. joint_n), each with its own
// network seed: the arm the cost is judged on (every joint under PD + DRNN, learning on).
DaemonConfig with_joints(std::size_t n) {
  DaemonConfig c = app::parse_daemon_config(app::default_config_yaml(), "shipped");
  c.rt.heap_prefault_bytes = 1 << 20;
  const control::JointControllerConfig jc = c.controller.joints.front();
  const trajectory::JointLimits tl = c.trajectory.joints.front();
  const safety::JointSafetyConfig sc = c.safety.joints.front();
  c.controller.joints.assign(n, jc);
  c.trajectory.joints.assign(n, tl);
  c.safety.joints.assign(n, sc);
  for (std::size_t j = 0; j < n; ++j) {
    const std::string name = "joint_" + std::to_string(j + 1);
    c.controller.joints[j].name = name;
    c.controller.joints[j].drnn.seed = j + 1;
    c.trajectory.joints[j].name = name;
    c.safety.joints[j].name = name;
  }
  return c;
}

constexpr int kMeasuredTicks = 2;

// Exit codes of the measured child besides the allocation count (0..kMaxReported).
constexpr int kMaxReported = 100;
constexpr int kNotTracking = 201;
constexpr int kSetupFailed = 202;
constexpr int kNoWindowRoll = 203;

// The child: an arm of `joints` joints enabled and tracking a move of every joint, then
// kMeasuredTicks ticks, each between two SIGSTOPs its tracer counts the instructions between.
// A final empty region (SIGSTOP, SIGSTOP) gives the count of the markers alone. Exits with the
// heap allocations of the measured ticks.
[[noreturn]] void measured_child(std::size_t joints) {
  if (ptrace(PTRACE_TRACEME, 0, nullptr, nullptr) != 0) _exit(kSetupFailed);
  int code = kSetupFailed;
  try {
    const DaemonConfig c = with_joints(joints);
    ideal_bus::IdealBus bus(c.joint_names(), c.period_s);
    ControlLoop loop(c, bus);
    bus.configure();
    bus.activate();
    std::int64_t now = 1'000'000'000;
    auto tick = [&] {
      loop.tick(now, 0, false);
      now += loop.period_ns();
    };
    TelemetryRecord rec;
    auto drain = [&] {
      safety::CommandReply r;
      while (loop.poll_reply(r)) {
      }
      while (loop.poll_telemetry(rec)) {
      }
    };
    for (int i = 0; i < 5; ++i) tick();
    loop.send_command(safety::Command::kEnable);
    for (int i = 0; i < 20; ++i) tick();
    trajectory::JointTrajectory t;
    t.joint_names = c.joint_names();
    trajectory::TrajectoryPoint p;
    for (std::size_t j = 0; j < joints; ++j) p.positions.push_back(j % 2 == 0 ? 0.2 : -0.2);
    p.time_from_start = 2.0;
    t.points.push_back(p);
    if (!loop.submit(t).accepted) _exit(kSetupFailed);
    for (int i = 0; i < 300; ++i) {  // into tracking, past the networks' first steps
      tick();
      drain();
    }
    if (loop.status().state != safety::State::kTracking) _exit(kNotTracking);
    std::uint64_t allocations = 0;
    for (int i = 0; i < kMeasuredTicks; ++i) {
      raise(SIGSTOP);
      const testing::ScopedAllocationCounter counter;
      tick();
      allocations += counter.count();
      raise(SIGSTOP);
    }
    // Then the next tick that ends a statistics window: it also rolls the window's statistics and
    // copies every network's weights for the service thread (the rarer, heavier tick).
    const auto window_ticks =
        static_cast<std::uint64_t>(std::llround(c.stats_window_s / c.period_s));
    // The first window starts at tick 1, so tick k ends one when (k - 1) % window_ticks == 0.
    while (loop.ticks() % window_ticks != 0) {
      tick();
      drain();
    }
    {
      raise(SIGSTOP);
      const testing::ScopedAllocationCounter counter;
      tick();
      allocations += counter.count();
      raise(SIGSTOP);
    }
    if (loop.weights_snapshot().tick != loop.ticks()) _exit(kNoWindowRoll);
    raise(SIGSTOP);
    raise(SIGSTOP);
    code = static_cast<int>(std::min<std::uint64_t>(allocations, kMaxReported));
  } catch (...) {
    code = kSetupFailed;
  }
  _exit(code);
}

struct TickCount {
  std::vector<long> per_tick;  // instructions of each measured tick, the markers' own removed
  long window_roll_tick = -1;  // the same for the tick that ended a statistics window
  int exit_code = -1;
  std::string error;
};

// Single-steps the child from one SIGSTOP to the next: the instructions it retired in between.
long count_to_next_stop(pid_t child, std::string& error) {
  long steps = 0;
  int sig = 0;
  for (;;) {
    if (ptrace(PTRACE_SINGLESTEP, child, nullptr,
               reinterpret_cast<void*>(static_cast<long>(sig))) != 0) {
      error = std::string("PTRACE_SINGLESTEP: ") + std::strerror(errno);
      return -1;
    }
    int status = 0;
    if (waitpid(child, &status, 0) != child || !WIFSTOPPED(status)) {
      error = "the child ended while being stepped (status " + std::to_string(status) + ")";
      return -1;
    }
    if (WSTOPSIG(status) == SIGSTOP) return steps;
    sig = WSTOPSIG(status) == SIGTRAP ? 0 : WSTOPSIG(status);
    ++steps;
  }
}

// Lets the child run (not stepped) to its next SIGSTOP. @return false (error set) if it ended.
bool run_to_next_stop(pid_t child, std::string& error) {
  int sig = 0;
  for (;;) {
    if (ptrace(PTRACE_CONT, child, nullptr, reinterpret_cast<void*>(static_cast<long>(sig))) != 0) {
      error = std::string("PTRACE_CONT: ") + std::strerror(errno);
      return false;
    }
    int status = 0;
    if (waitpid(child, &status, 0) != child || !WIFSTOPPED(status)) {
      error = "the child ended while running to its next marker (status " + std::to_string(status) +
              ")";
      return false;
    }
    if (WSTOPSIG(status) == SIGSTOP) return true;
    sig = WSTOPSIG(status);
  }
}

TickCount count_tick_instructions(std::size_t joints) {
  TickCount r;
  const pid_t child = fork();
  if (child < 0) {
    r.error = std::string("fork: ") + std::strerror(errno);
    return r;
  }
  if (child == 0) measured_child(joints);
  int status = 0;
  // The first stop is the first marker (PTRACE_TRACEME makes the child's SIGSTOP a tracer stop).
  if (waitpid(child, &status, 0) != child || !WIFSTOPPED(status)) {
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.error = "the child did not reach its first tick (exit " + std::to_string(r.exit_code) + ")";
    return r;
  }
  std::vector<long> raw;
  for (int i = 0; i < kMeasuredTicks && r.error.empty(); ++i) {
    raw.push_back(count_to_next_stop(child, r.error));  // the tick
    if (!r.error.empty()) break;
    if (i + 1 < kMeasuredTicks) {
      (void)count_to_next_stop(child, r.error);  // to the next region
    } else {
      // The ticks up to the one that ends a window run unstepped (stepping them would take
      // minutes): nothing there is counted.
      (void)run_to_next_stop(child, r.error);
    }
  }
  long roll = -1;
  if (r.error.empty()) roll = count_to_next_stop(child, r.error);  // the tick ending a window
  if (r.error.empty()) (void)count_to_next_stop(child, r.error);   // to the empty region
  long markers = r.error.empty() ? count_to_next_stop(child, r.error) : -1;
  if (!r.error.empty()) {
    kill(child, SIGKILL);
    waitpid(child, &status, 0);
    return r;
  }
  ptrace(PTRACE_CONT, child, nullptr, nullptr);
  waitpid(child, &status, 0);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  for (const long n : raw) r.per_tick.push_back(n - markers);
  r.window_roll_tick = roll - markers;
  return r;
}

bool ptrace_permitted() {
  const pid_t child = fork();
  if (child == 0) _exit(ptrace(PTRACE_TRACEME, 0, nullptr, nullptr) == 0 ? 0 : 1);
  int status = 0;
  waitpid(child, &status, 0);
  return WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

// Per-joint work is the same at every joint count: the instructions a tick costs grow by the
// same amount for each joint added (no per-tick work that grows faster, such as a search over
// all joints per joint), and no measured tick allocates.
TEST(TickCostTest, InstructionsPerTickAreLinearInJointsAndTheTickAllocatesNothing) {
  if (!ptrace_permitted()) GTEST_SKIP() << "ptrace(PTRACE_TRACEME) is not permitted here";
  const std::vector<std::size_t> counts = {2, 4, 8, 16};
  std::vector<double> instructions;
  for (const std::size_t n : counts) {
    const TickCount t = count_tick_instructions(n);
    ASSERT_TRUE(t.error.empty()) << n << " joints: " << t.error;
    ASSERT_EQ(t.exit_code, 0) << n << " joints: " << kMeasuredTicks
                              << " ticks allocated (or the child failed: 201 not tracking, 202 "
                                 "setup failed, 203 no window roll where expected)";
    ASSERT_EQ(t.per_tick.size(), static_cast<std::size_t>(kMeasuredTicks));
    const long least = *std::min_element(t.per_tick.begin(), t.per_tick.end());
    const long most = *std::max_element(t.per_tick.begin(), t.per_tick.end());
    // Consecutive ticks tracking differ only in data-dependent branches (clamps, segment look-up).
    EXPECT_LE(static_cast<double>(most - least), 0.02 * static_cast<double>(least))
        << n << " joints: " << least << " to " << most << " instructions per tick";
    instructions.push_back(static_cast<double>(least));
    EXPECT_GT(t.window_roll_tick, least) << n << " joints: the tick ending a window was counted";
#if defined(TROCAR_TICK_INSTRUCTION_BUDGET)
    // The window's roll and the weights copy (a few hundred bytes per joint) stay small beside
    // the tick's own work: a tick that rolls costs at most half as much again (in the build the
    // budgets are measured on; a sanitizer's checks weigh the two differently).
    EXPECT_LE(static_cast<double>(t.window_roll_tick), 1.5 * static_cast<double>(least))
        << n << " joints: the tick ending a window costs " << t.window_roll_tick << " against "
        << least;
#endif
    std::printf("%zu joints: %ld instructions per tick, %ld for the tick ending a window\n", n,
                least, t.window_roll_tick);
  }
  // Marginal instructions per joint between successive counts: 2→4, 4→8, 8→16.
  std::vector<double> per_joint;
  for (std::size_t i = 1; i < counts.size(); ++i) {
    per_joint.push_back((instructions[i] - instructions[i - 1]) /
                        static_cast<double>(counts[i] - counts[i - 1]));
  }
  for (std::size_t i = 0; i < per_joint.size(); ++i) {
    EXPECT_NEAR(per_joint[i] / per_joint.back(), 1.0, 0.05)
        << "marginal instructions per joint " << counts[i] << "→" << counts[i + 1] << ": "
        << per_joint[i] << ", " << counts[counts.size() - 2] << "→" << counts.back() << ": "
        << per_joint.back();
  }
  std::printf("marginal instructions per joint: %.0f %.0f %.0f; per-tick constant %.0f\n",
              per_joint[0], per_joint[1], per_joint[2],
              instructions[0] - per_joint.back() * static_cast<double>(counts[0]));
#if defined(TROCAR_TICK_INSTRUCTION_BUDGET)
  // The per-joint budget of the optimised build this figure is measured on (GCC, Release, the
  // x86-64 baseline ISA; CMake defines the macro only there): 2240 instructions per joint-tick
  // for the 621 FLOP and 10 sigmoids of a joint's PD + DRNN step (tools/perf) and the loop's own
  // per-joint work (2528 before eqs 24, 26–30 ran across hidden units; 2308 before the network
  // kept its max |ω(3)| and the input scales became reciprocals). A change that costs more per
  // joint fails here.
  EXPECT_LE(per_joint.back(), 2300.0) << "instructions per joint-tick";
#endif
}

}  // namespace
}  // namespace trocar::runtime
