#include "flops.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <span>
#include <string>
#include <vector>

#include "trocar/control/controller.hpp"
#include "trocar/control/drnn.hpp"
#include "trocar/testing/allocation_counter.hpp"

// The scalar kernel must stay scalar even at -O3 (the vector kernel is the vectorised one): an
// empty asm that takes every chain in its own register stops the compiler from packing them.
#if defined(__GNUC__) && defined(__x86_64__)
#define TROCAR_PERF_SCALAR_BARRIER(a, b, c, d) asm("" : "+x"(a), "+x"(b), "+x"(c), "+x"(d))
#else
#define TROCAR_PERF_SCALAR_BARRIER(a, b, c, d) ((void)0)
#endif

// Every round's sigmoids must be stored as the network stores them: without this the compiler
// keeps the rounds' results in registers and overlaps the rounds, which doubled the measured rate
// (313 against 162 M/s) beyond anything Drnn::forward() can reach.
#if defined(__GNUC__)
#define TROCAR_PERF_MEMORY_BARRIER(p, q) asm volatile("" : : "r"(p), "r"(q) : "memory")
#else
#define TROCAR_PERF_MEMORY_BARRIER(p, q) ((void)(p), (void)(q))
#endif

namespace trocar::perf {
namespace {

using Clock = std::chrono::steady_clock;

volatile double g_sink = 0.0;  // keeps the kernels' results alive

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// 12 independent x ← x·a + b chains (2 FLOP each): enough chains to cover the multiply and add
// latencies, so the figure is the scalar throughput.
double scalar_kernel(long iterations, double a, double b) {
  double x0 = 1.0, x1 = 1.1, x2 = 1.2, x3 = 1.3, x4 = 1.4, x5 = 1.5;
  double x6 = 1.6, x7 = 1.7, x8 = 1.8, x9 = 1.9, x10 = 2.0, x11 = 2.1;
  for (long i = 0; i < iterations; ++i) {
    x0 = x0 * a + b;
    x1 = x1 * a + b;
    x2 = x2 * a + b;
    x3 = x3 * a + b;
    x4 = x4 * a + b;
    x5 = x5 * a + b;
    x6 = x6 * a + b;
    x7 = x7 * a + b;
    x8 = x8 * a + b;
    x9 = x9 * a + b;
    x10 = x10 * a + b;
    x11 = x11 * a + b;
    TROCAR_PERF_SCALAR_BARRIER(x0, x1, x2, x3);
    TROCAR_PERF_SCALAR_BARRIER(x4, x5, x6, x7);
    TROCAR_PERF_SCALAR_BARRIER(x8, x9, x10, x11);
  }
  return x0 + x1 + x2 + x3 + x4 + x5 + x6 + x7 + x8 + x9 + x10 + x11;
}
constexpr double kScalarFlopsPerIteration = 24.0;

// 32 chains in an array the compiler vectorises at the build's ISA.
double vector_kernel(long iterations, double a, double b) {
  alignas(64) double x[32];
  for (int k = 0; k < 32; ++k) x[k] = 1.0 + 0.01 * k;
  for (long i = 0; i < iterations; ++i) {
    for (int k = 0; k < 32; ++k) x[k] = x[k] * a + b;
  }
  double s = 0.0;
  for (int k = 0; k < 32; ++k) s += x[k];
  return s;
}
constexpr double kVectorFlopsPerIteration = 64.0;

// Best rate over chunks of `chunk` iterations, run until `seconds` have passed (bounded time;
// the best chunk is the least disturbed one on a shared machine).
template <class Fn>
double best_rate(Fn fn, double work_per_iteration, double seconds, long chunk) {
  double best = 0.0;
  const auto start = Clock::now();
  int runs = 0;
  while (seconds_since(start) < seconds || runs < 3) {
    const auto t0 = Clock::now();
    g_sink = g_sink + fn(chunk);
    const double dt = std::max(seconds_since(t0), 1e-9);
    best = std::max(best, work_per_iteration * static_cast<double>(chunk) / dt);
    ++runs;
  }
  return best;
}

// Times `run(steps)` (one call per batch of steps, each a whole n-joint step) for about
// `seconds`: a warm-up, then batches of ≈ 40000 joint-steps, best and median batch per step, the
// heap allocations of every timed batch counted.
template <class Run>
StepTiming time_steps(int joints, double seconds, Run& run) {
  run(2000);  // warm-up: caches, branch predictors, the networks past their first steps
  const long per_batch = std::max(100L, 40000L / joints);
  std::vector<double> batch_ns;
  batch_ns.reserve(1024);
  StepTiming t;
  t.joints = joints;
  const testing::ScopedAllocationCounter allocations;
  const auto start = Clock::now();
  while ((seconds_since(start) < seconds || batch_ns.size() < 5) && batch_ns.size() < 1024) {
    const auto t0 = Clock::now();
    run(per_batch);
    batch_ns.push_back(seconds_since(t0) * 1e9 / static_cast<double>(per_batch));
    t.steps += static_cast<std::uint64_t>(per_batch);
  }
  t.allocations = allocations.count();
  std::sort(batch_ns.begin(), batch_ns.end());
  t.median_ns = batch_ns[batch_ns.size() / 2];
  t.min_ns = batch_ns.front();
  return t;
}

}  // namespace

FlopCount count_flops(const control::DrnnConfig& drnn) {
  FlopCount f;
  const double h = drnn.hidden;
  const double m = control::input_count(drnn);
  f.hidden = drnn.hidden;
  f.inputs = static_cast<int>(m);
  // Controller::step per joint: velocity filter (−, ÷, −, ×, +), e and ė (2 −), PD (2 ×, +),
  // the input scaling (3 ÷), eq 14's U = N + PD (+), the clamp test (|·|, compare).
  f.pd = 5 + 2 + 3 + 3 + 1 + 2;
  // Drnn::forward: input sum and ‖x‖² (3m), √; eq 24 u_j = ω2·H + Σ ω1·x (1 + 2m per unit);
  // eq 29 α (3), eq 30 β (3m) and their finite-check sums (1 + m), eq 25 O (2) per unit.
  f.forward = 3 * m + 1 + h * (1 + 2 * m + 3 + 3 * m + 1 + m + 2);
  // Drnn::learn: |ω3|max (2 per unit), the Theorem 1 bounds and min (≈ 12), per unit g (1),
  // eq 28 ω1 (3m) + check (m), eq 27 ω2 (3), eq 26 ω3 (3), check (2).
  f.learn = 2 * h + 12 + h * (1 + 4 * m + 3 + 3 + 2);
  f.sigmoids = h;
  // The equations alone: e, ė, kp·e + kd·ė, U = N + PD (6) and the input scaling (3 ÷); per unit
  // eq 24 (1 + 2m), eq 25 (2), eq 29 (3), eq 30 (3m), ε·ω(3) (1), eq 26 (2), eq 27 (3), eq 28
  // (1 + 2m); per step ‖x‖ (2m), |ω3|max (2h), the Lemma 1 bounds (≈ 8) and δ3·ε (1). F' = F(1 − F)
  // is in the sigmoid evaluations.
  f.paper_minimum =
      6 + 3 + h * (1 + 2 * m + 2 + 3 + 3 * m + 1 + 2 + 3 + 1 + 2 * m) + 2 * m + 2 * h + 8 + 1;
  return f;
}

MachineRates measure_rates(double seconds) {
  MachineRates r;
  const double a = 0.9999999, b = 1e-7;
  r.scalar_flops = best_rate([&](long n) { return scalar_kernel(n, a, b); },
                             kScalarFlopsPerIteration, seconds, 20000);
  r.vector_flops = best_rate([&](long n) { return vector_kernel(n, a, b); },
                             kVectorFlopsPerIteration, seconds, 10000);
  // eq 24's sigmoids over one network's hidden units (10), inputs nudged every round, two ways:
  // two units at a time as Drnn::forward() evaluates them (control::sigmoid_units), and as one
  // Eigen expression over all ten. The bound takes the faster: a lower bound must not charge the
  // sigmoids more than the best way of computing them costs.
  alignas(16) double u[10];
  alignas(16) double hv[10];
  alignas(16) double d[10];
  for (int j = 0; j < 10; ++j) u[j] = -2.0 + 0.4 * j;
  using Pair = Eigen::Array2d;
  const double pairwise = best_rate(
      [&](long n) {
        for (long i = 0; i < n; ++i) {
          for (int j = 0; j < 10; j += 2) {
            Eigen::Map<Pair> uj(u + j);
            uj += 1e-12;
            Pair f;
            Pair df;
            control::sigmoid_units<2>(uj, f, df);
            Eigen::Map<Pair>(hv + j) = f;
            Eigen::Map<Pair>(d + j) = df;
          }
          TROCAR_PERF_MEMORY_BARRIER(hv, d);
        }
        double sum = 0.0;
        for (int j = 0; j < 10; ++j) sum += d[j] + hv[j];
        return sum;
      },
      10.0, seconds, 2000);
  Eigen::VectorXd uv = Eigen::VectorXd::LinSpaced(10, -2.0, 2.0);
  Eigen::VectorXd hvv(10);
  Eigen::VectorXd dv(10);
  const double whole = best_rate(
      [&](long n) {
        for (long i = 0; i < n; ++i) {
          uv.array() += 1e-12;
          hvv.array() = (1.0 + (-uv.array()).exp()).inverse();
          dv.array() = hvv.array() * (1.0 - hvv.array());
          TROCAR_PERF_MEMORY_BARRIER(hvv.data(), dv.data());
        }
        return dv.sum();
      },
      10.0, seconds, 2000);
  r.sigmoid_per_s = std::max(pairwise, whole);
  r.sigmoid_pairwise_per_s = pairwise;
  r.sigmoid_whole_per_s = whole;
#if defined(__AVX512F__)
  r.isa = "AVX-512";
#elif defined(__AVX2__)
  r.isa = "AVX2";
#elif defined(__AVX__)
  r.isa = "AVX";
#elif defined(__SSE2__)
  r.isa = "SSE2 (x86-64 baseline, the build's ISA)";
#elif defined(__ARM_NEON)
  r.isa = "NEON";
#else
  r.isa = "scalar";
#endif
  return r;
}

StepTiming time_controller_step(const control::JointControllerConfig& joint, int joints,
                                double seconds) {
  using namespace trocar::control;
  ControllerConfig cfg;
  cfg.mode = ControlMode::kAdaptive;
  cfg.learning = true;
  for (int i = 0; i < joints; ++i) {
    JointControllerConfig j = joint;
    j.name = "joint_" + std::to_string(i + 1);
    j.drnn.seed = static_cast<std::uint64_t>(i + 1);
    cfg.joints.push_back(j);
  }
  Controller ctl(cfg);
  // Precomputed inputs (a slow sine per joint, as the daemon sees while tracking), so the figure
  // is the controller alone.
  constexpr std::size_t kFrames = 1024;
  const auto nj = static_cast<std::size_t>(joints);
  std::vector<JointReference> ref(kFrames * nj);
  std::vector<JointMeasurement> meas(ref.size());
  for (std::size_t f = 0; f < kFrames; ++f) {
    const double t = static_cast<double>(f) * 1e-3;
    for (std::size_t i = 0; i < nj; ++i) {
      const double p = 3.0 * t + static_cast<double>(i);
      ref[f * nj + i] = {0.3 * std::sin(p), 0.9 * std::cos(p), -2.7 * std::sin(p)};
      meas[f * nj + i] = {0.29 * std::sin(p), 0.88 * std::cos(p)};
    }
  }
  std::vector<JointControl> cmd(nj);
  std::size_t f = 0;
  auto run = [&](long steps) {
    for (long s = 0; s < steps; ++s) {
      const std::span<const JointReference> r(ref.data() + f * nj, nj);
      const std::span<const JointMeasurement> y(meas.data() + f * nj, nj);
      (void)ctl.step(r, y, cmd);
      f = (f + 1) % kFrames;
    }
    g_sink = g_sink + cmd[0].torque;
  };
  return time_steps(joints, seconds, run);
}

StepTiming time_networks(const control::DrnnConfig& drnn, int joints, double seconds) {
  using control::Drnn;
  std::vector<Drnn> nets;
  nets.reserve(static_cast<std::size_t>(joints));
  for (int i = 0; i < joints; ++i) {
    control::DrnnConfig c = drnn;
    c.seed = static_cast<std::uint64_t>(i + 1);
    nets.emplace_back(c);
  }
  // Precomputed inputs and training signals of the size Controller::step gives them (scaled
  // inputs of order 1, ε a PD torque of order 0.1 N·m), so the figure is the networks alone.
  constexpr std::size_t kFrames = 1024;
  constexpr std::size_t kStride = 4;
  const auto nj = static_cast<std::size_t>(joints);
  std::vector<double> x(kFrames * nj * kStride);
  std::vector<double> eps(kFrames * nj);
  for (std::size_t f = 0; f < kFrames; ++f) {
    const double t = static_cast<double>(f) * 1e-3;
    for (std::size_t i = 0; i < nj; ++i) {
      const double p = 3.0 * t + static_cast<double>(i);
      double* xi = x.data() + (f * nj + i) * kStride;
      xi[0] = 0.3 * std::sin(p);
      xi[1] = 0.9 * std::cos(p);
      xi[2] = -0.27 * std::sin(p);
      xi[3] = 1.0;  // the bias input, when the config has one
      eps[f * nj + i] = 0.05 * std::sin(p + 0.3);
    }
  }
  std::size_t f = 0;
  double out = 0.0;
  auto run = [&](long steps) {
    for (long s = 0; s < steps; ++s) {
      for (std::size_t i = 0; i < nj; ++i) {
        out += nets[i].forward(x.data() + (f * nj + i) * kStride);
        nets[i].learn(eps[f * nj + i]);
      }
      f = (f + 1) % kFrames;
    }
    g_sink = g_sink + out;
  };
  StepTiming t = time_steps(joints, seconds, run);
  for (const Drnn& n : nets) t.tripped += n.tripped() ? 1 : 0;
  return t;
}

}  // namespace trocar::perf
