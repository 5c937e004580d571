// Google Benchmark: one Controller::step() of n joints, h = 10, adaptive mode, learning on.
#include <benchmark/benchmark.h>

#include <cmath>
#include <string>
#include <vector>

#include "trocar/control/controller.hpp"

namespace {

void BM_AdaptiveStep(benchmark::State& state) {
  using namespace trocar::control;
  const int n = static_cast<int>(state.range(0));
  ControllerConfig cfg;
  cfg.mode = ControlMode::kAdaptive;
  for (int i = 0; i < n; ++i) {
    JointControllerConfig j;
    j.name = "joint_" + std::to_string(i + 1);
    j.drnn.hidden = 10;
    j.drnn.init_output_weight = 0.1;  // all three layers learn from the first step
    j.drnn.seed = static_cast<std::uint64_t>(i + 1);
    cfg.joints.push_back(j);
  }
  Controller ctl(cfg);
  // Inputs are precomputed so the figure is the controller's cost alone.
  constexpr std::size_t kFrames = 1024;
  const auto nj = static_cast<std::size_t>(n);
  std::vector<JointReference> ref(kFrames * nj);
  std::vector<JointMeasurement> meas(ref.size());
  for (std::size_t f = 0; f < kFrames; ++f) {
    const double t = static_cast<double>(f) * 1e-3;
    for (std::size_t i = 0; i < nj; ++i) {
      const double p = t + static_cast<double>(i);
      ref[f * nj + i] = {0.5 * std::sin(p), 0.5 * std::cos(p), -0.5 * std::sin(p)};
      meas[f * nj + i] = {0.49 * std::sin(p), 0.48 * std::cos(p)};
    }
  }
  std::vector<JointControl> cmd(nj);
  std::size_t f = 0;
  for (auto _ : state) {
    const std::span<const JointReference> r(ref.data() + f * nj, nj);
    const std::span<const JointMeasurement> y(meas.data() + f * nj, nj);
    benchmark::DoNotOptimize(ctl.step(r, y, cmd));
    benchmark::DoNotOptimize(cmd.data());
    f = (f + 1) % kFrames;
  }
  state.counters["ns_per_joint"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * n,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_AdaptiveStep)->Arg(2)->Arg(11)->Arg(44)->Unit(benchmark::kNanosecond);

}  // namespace

BENCHMARK_MAIN();
