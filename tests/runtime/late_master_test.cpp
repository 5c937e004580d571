// The HIL's adaptive config (4 ms, joints 10 and 11 over CAN) on the sim backend in simulated time,
// with the timing a loaded qemu guest gives the master: cycles that run late (the drives hold the
// previous torque over the extra periods) and TPDOs that arrive a few cycles late (the master
// sees the same sample again, its age growing). Deterministic: a seeded schedule, the plant
// stepped per period, the loop ticked by the test.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "trocar/app/daemon_config.hpp"
#include "trocar/base/clock.hpp"
#include "trocar/control/controller.hpp"
#include "trocar/control/weights_io.hpp"
#include "trocar/hal/joint_bus.hpp"
#include "trocar/runtime/control_loop.hpp"
#include "trocar/scenario/paper_run.hpp"
#include "trocar/sim_bus/sim_bus.hpp"

namespace trocar::runtime {
namespace {

/// How often the master runs late and how often a TPDO comes late (per cycle).
struct Timing {
  double late_probability = 0.0;   ///< a cycle is 1 or 2 periods late
  double stale_probability = 0.0;  ///< a TPDO is 1 to 3 cycles late
  std::uint32_t seed = 1;
};

/// A JointBus in front of the sim backend that reproduces the guest's timing. A late cycle: the
/// plant runs the extra periods under the command the drives hold (the previous write) before
/// the master reads. A late TPDO: read() returns the previous sample, older by one cycle.
class LateMasterBus final : public hal::JointBus {
 public:
  LateMasterBus(sim_bus::SimBus& inner, const Timing& timing)
      : inner_(inner), timing_(timing), rng_(timing.seed) {}

  const std::vector<std::string>& joint_names() const noexcept override {
    return inner_.joint_names();
  }
  void configure() override {
    inner_.configure();
    last_.resize(inner_.joint_names().size());
    held_.resize(inner_.joint_names().size());
  }
  void activate() override { inner_.activate(); }
  void deactivate() noexcept override { inner_.deactivate(); }
  void shutdown() noexcept override { inner_.shutdown(); }
  void begin_cycle(std::int64_t cycle_ns) noexcept override { inner_.begin_cycle(cycle_ns); }
  bool poll_event(hal::BusEvent& out) noexcept override { return inner_.poll_event(out); }

  /// Periods the coming tick is late by (0, 1 or 2); drawn once per tick by the test.
  int draw_lateness() {
    late_by_ = uniform_(rng_) < timing_.late_probability ? 1 + static_cast<int>(rng_() % 2) : 0;
    // A TPDO late again only after a fresh one (else the runs chain into a stale-feedback fault).
    if (stale_left_ == 0 && last_fresh_ && uniform_(rng_) < timing_.stale_probability) {
      stale_left_ = 1 + static_cast<int>(rng_() % 3);
    }
    return late_by_;
  }

  hal::HalStatus read(std::span<hal::JointFeedback> feedback) noexcept override {
    for (int k = 0; k < late_by_ && have_held_; ++k) (void)inner_.write(held_);
    if (stale_left_ > 0 && have_last_) {
      --stale_left_;
      for (std::size_t j = 0; j < feedback.size(); ++j) {
        last_[j].age_cycles += 1;
        feedback[j] = last_[j];
      }
      ++stale_reads_;
      last_fresh_ = false;
      return hal::HalStatus::kStale;
    }
    const hal::HalStatus s = inner_.read(feedback);
    for (std::size_t j = 0; j < feedback.size(); ++j) last_[j] = feedback[j];
    have_last_ = true;
    last_fresh_ = true;
    return s;
  }
  hal::HalStatus write(std::span<const hal::JointCommand> command) noexcept override {
    std::copy(command.begin(), command.end(), held_.begin());
    have_held_ = true;
    return inner_.write(command);
  }

  [[nodiscard]] int stale_reads() const noexcept { return stale_reads_; }

 private:
  sim_bus::SimBus& inner_;
  Timing timing_;
  std::mt19937 rng_;
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};
  std::vector<hal::JointFeedback> last_;
  std::vector<hal::JointCommand> held_;
  bool have_last_ = false;
  bool have_held_ = false;
  bool last_fresh_ = false;
  int late_by_ = 0;
  int stale_left_ = 0;
  int stale_reads_ = 0;
};

struct TrackRun {
  std::vector<scenario::RunResult> results;
  std::string error;
  int late_ticks = 0;
  int stale_reads = 0;
  double max_abs_nn = 0.0;
  double max_abs_w3 = 0.0;  ///< the largest output weight |ω(3)| at the end (eq 26)
};

app::DaemonConfig hil_on_sim() {
  app::DaemonConfig c = app::load_daemon_config(TROCAR_HIL_CONFIG_PATH);
  c.backend = "sim";
  c.sim.real_time = false;
  c.sim.plant.integration.control_period = c.period_s;
  c.sim.plant.integration.substeps = 16;  // the drive emulator's (tests/hil)
  c.rt.heap_prefault_bytes = 1 << 20;
  return c;
}

/// The HIL tracking case (3 periods of the smoothed sawtooth) in simulated time.
TrackRun track(const app::DaemonConfig& c, const Timing& timing) {
  sim_bus::SimBus sim(c.sim);
  LateMasterBus bus(sim, timing);
  ControlLoop loop(c, bus);
  bus.configure();
  bus.activate();
  scenario::PaperRunSpec spec;
  spec.reference.shape = reference::Shape::kSawtooth;
  spec.reference.variant = reference::Variant::kSmoothed;
  spec.periods = 3;
  scenario::PaperRunClient client({spec}, 1e9);
  TrackRun run;
  // The client stamps the trajectory's start with CLOCK_MONOTONIC: simulated time starts behind
  // the clock and is brought up to it just before the client starts.
  std::int64_t now = base::monotonic_ns() - 1'000'000'000;
  // Disabled and at rest first, as the HIL case waits for the drives.
  for (int i = 0; i < 50; ++i) {
    loop.tick(now, 0, false);
    now += loop.period_ns();
  }
  now = std::max(now, base::monotonic_ns());
  client.on_start(loop);
  TelemetryRecord rec;
  trajectory::Outcome outcome;
  safety::CommandReply reply;
  for (int i = 0; i < 20000; ++i) {
    const int late = bus.draw_lateness();
    now += late * loop.period_ns();
    run.late_ticks += late > 0 ? 1 : 0;
    loop.tick(now, 0, late > 0);
    now += loop.period_ns();
    while (loop.poll_telemetry(rec)) {
      client.on_telemetry(rec);
      for (std::uint32_t j = 0; j < rec.joint_count; ++j) {
        run.max_abs_nn = std::max(run.max_abs_nn, std::abs(rec.joints[j].nn_torque));
      }
    }
    while (loop.poll_outcome(outcome)) client.on_outcome(loop, outcome);
    while (loop.poll_reply(reply)) client.on_reply(reply);
    if (!client.poll(loop)) break;
  }
  run.results = client.results();
  run.error = client.error();
  run.stale_reads = bus.stale_reads();
  // The learned weights at the end, through the weights file (what trocard saves on a stop).
  const std::string path = testing::TempDir() + "late-master-weights";
  loop.save_weights(path);
  control::Controller learned(c.controller);
  control::load_arm_file(learned, path);
  std::remove(path.c_str());
  for (int j = 0; j < learned.joint_count(); ++j) {
    run.max_abs_w3 = std::max(run.max_abs_w3, learned.network(j).state().w3.cwiseAbs().maxCoeff());
  }
  if (loop.status().state == safety::State::kFault) {
    run.error += (run.error.empty() ? "" : "; ") + loop.describe(loop.status().fault);
  }
  return run;
}

/// The worst figures over seeds 1..seeds of one timing.
struct Worst {
  int succeeded = 0;
  double max_abs_error = 0.0;
  double rmse = 0.0;
  double max_abs_w3 = 0.0;
  int late_ticks = 0;
  int stale_reads = 0;
};

Worst over_seeds(const app::DaemonConfig& c, double late, double stale, std::uint32_t seeds) {
  Worst w;
  for (std::uint32_t seed = 1; seed <= seeds; ++seed) {
    const TrackRun r = track(c, {late, stale, seed});
    const bool ok = r.error.empty() && r.results.size() == 1 && r.results[0].succeeded;
    w.succeeded += ok ? 1 : 0;
    if (!ok) {
      std::printf("seed %u: %s %s\n", seed, r.error.c_str(),
                  r.results.empty() ? "" : r.results[0].outcome.c_str());
    }
    for (const auto& res : r.results) {
      for (const auto& j : res.joints) {
        w.max_abs_error = std::max(w.max_abs_error, j.max_abs_error);
        w.rmse = std::max(w.rmse, j.rmse);
      }
    }
    w.max_abs_w3 = std::max(w.max_abs_w3, r.max_abs_w3);
    w.late_ticks += r.late_ticks;
    w.stale_reads += r.stale_reads;
  }
  std::printf(
      "late %.2f stale %.2f, %u seeds: %d succeeded, worst max|e| %.4f rad, worst RMSE %.5f rad, "
      "max |w3| %.2f; %d late cycles, %d late TPDOs\n",
      late, stale, seeds, w.succeeded, w.max_abs_error, w.rmse, w.max_abs_w3, w.late_ticks,
      w.stale_reads);
  return w;
}

TEST(LateMasterTest, HilConfigTracksTheSawtoothAsTheSimBackendDoesWhenTheMasterIsOnTime) {
  const Worst w = over_seeds(hil_on_sim(), 0.0, 0.0, 1);
  EXPECT_EQ(w.succeeded, 1);
  EXPECT_LT(w.rmse, 1e-3);  // measured 5.7e-4 (the HIL's bound over CAN is 2e-2)
  EXPECT_EQ(w.late_ticks + w.stale_reads, 0);
}

TEST(LateMasterTest, HilConfigTracksTheSawtoothThroughLateCyclesAndLateTpdos) {
  // 15 % of the cycles 1–2 periods late, 5 % of the TPDOs 1–3 cycles late: about what the qemu
  // guest gives on a loaded host (docs/BENCHMARKS.md, the HIL robustness runs).
  const Worst w = over_seeds(hil_on_sim(), 0.15, 0.05, 8);
  EXPECT_EQ(w.succeeded, 8);
  EXPECT_LT(w.max_abs_error, 0.12);  // measured 0.070 rad; the path tolerance is 0.2
  EXPECT_LT(w.rmse, 0.015);          // measured 0.0077 rad
  EXPECT_LT(w.max_abs_w3, 3.0);      // measured 1.6: the network stays within its clamp
  EXPECT_GT(w.late_ticks, 800);      // the schedule really stretched cycles (≈ 1600)
  EXPECT_GT(w.stale_reads, 500);     // and delayed TPDOs (≈ 1100)
}

TEST(LateMasterTest, ThePaperLawWindsItsNetworkUpOnLateTpdosWhereAntiWindupDoesNot) {
  app::DaemonConfig paper = hil_on_sim();
  paper.controller.anti_windup = false;
  const Worst wound = over_seeds(paper, 0.15, 0.15, 4);
  const Worst held = over_seeds(hil_on_sim(), 0.15, 0.15, 4);
  ASSERT_TRUE(held.max_abs_w3 > 0.0 && wound.max_abs_w3 > 0.0);
  // Measured: 13.4 against 1.6 (nominal timing: 1.4 either way).
  EXPECT_GT(wound.max_abs_w3, 5.0) << "the paper's law did not wind up: the case tests nothing";
  EXPECT_LT(held.max_abs_w3, 3.0);
  EXPECT_EQ(held.succeeded, 4);
}

}  // namespace
}  // namespace trocar::runtime
