#include "arm.hpp"

#include <dirent.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <numbers>
#include <sstream>
#include <thread>

#include "trocar/base/clock.hpp"
#include "trocar/hal/joint_bus.hpp"
#include "trocar/ideal_bus/ideal_bus.hpp"
#include "trocar/rt/rt_thread.hpp"
#include "trocar/runtime/control_loop.hpp"
#include "trocar/runtime/service.hpp"
#include "trocar/testing/allocation_counter.hpp"
#include "trocar/trajectory/polynomial.hpp"

namespace trocar::perf {
namespace {

using base::monotonic_ns;

std::unique_ptr<hal::JointBus> make_perf_bus(const ArmOptions& o, const app::DaemonConfig& c) {
  if (o.bus == "fake" || o.bus == "fake-arm")
    return std::make_unique<ideal_bus::IdealBus>(c.joint_names(), c.period_s);
  return app::make_bus(c);
}

trajectory::JointTrajectory make_trajectory(const std::vector<std::string>& names,
                                            const std::vector<double>& start, double duration_s,
                                            std::size_t max_points,
                                            const std::vector<double>& amplitude) {
  trajectory::JointTrajectory t;
  t.joint_names = names;
  constexpr double kAmplitude = 0.3, kPeriod = 2.0;
  const double w = 2.0 * std::numbers::pi / kPeriod;
  // Within trajectory.max_points (quintic between points: a 2 s cosine needs few of them).
  const double room = static_cast<double>(std::max<std::size_t>(max_points, 64) - 16);
  const double spacing = std::max(0.01, duration_s / room);
  const int points = static_cast<int>(std::ceil(duration_s / spacing));
  for (int k = 1; k <= points; ++k) {
    const double ts = spacing * k;
    trajectory::TrajectoryPoint p;
    for (std::size_t j = 0; j < names.size(); ++j) {
      const double a =
          (j % 2 == 0 ? 1.0 : -1.0) * (amplitude.empty() ? kAmplitude : amplitude[j]) / 2.0;
      p.positions.push_back(start[j] + a * (1.0 - std::cos(w * ts)));
      p.velocities.push_back(a * w * std::sin(w * ts));
      p.accelerations.push_back(a * w * w * std::cos(w * ts));
    }
    p.time_from_start = ts;
    t.points.push_back(std::move(p));
  }
  return t;
}

// Drains every non-RT output of the loop (all POD: nothing here allocates).
void drain(runtime::ControlLoop& loop) {
  safety::CommandReply reply;
  while (loop.poll_reply(reply)) {
  }
  safety::SupervisorEvent event;
  while (loop.poll_event(event)) {
  }
  trajectory::Outcome outcome;
  while (loop.poll_outcome(outcome)) {
  }
}

// CPU time [ns] of thread `tid` of this process: schedstat, else utime + stime.
double thread_cpu_ns(long tid) {
  const std::string base = "/proc/self/task/" + std::to_string(tid);
  std::ifstream ss(base + "/schedstat");
  double run_ns = 0;
  if (ss >> run_ns) return run_ns;
  std::ifstream st(base + "/stat");
  std::string line;
  std::getline(st, line);
  const auto close = line.rfind(')');
  if (close == std::string::npos) return 0;
  std::istringstream rest(line.substr(close + 2));
  std::string field;
  double utime = 0, stime = 0;
  for (int i = 3; i <= 15 && rest >> field; ++i) {
    if (i == 14) utime = std::stod(field);
    if (i == 15) stime = std::stod(field);
  }
  return (utime + stime) * 1e9 / static_cast<double>(sysconf(_SC_CLK_TCK));
}

// The RT thread: the thread of this process that is not the caller and used the most CPU.
long find_rt_thread() {
  const long self = static_cast<long>(gettid());
  long best = -1;
  double best_cpu = -1;
  if (DIR* d = opendir("/proc/self/task")) {
    while (const dirent* e = readdir(d)) {
      if (e->d_name[0] == '.') continue;
      const long tid = std::strtol(e->d_name, nullptr, 10);
      if (tid == self) continue;
      const double cpu = thread_cpu_ns(tid);
      if (cpu > best_cpu) {
        best_cpu = cpu;
        best = tid;
      }
    }
    closedir(d);
  }
  return best;
}

double percentile_us(std::vector<std::int64_t>& v, double q) {
  if (v.empty()) return 0.0;
  const auto k = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size()))) - 1;
  const auto idx = std::min(k, v.size() - 1);
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(idx), v.end());
  return static_cast<double>(v[idx]) * 1e-3;
}

bool wait_state(runtime::ControlLoop& loop, safety::State want, double timeout_s) {
  const std::int64_t end = monotonic_ns() + static_cast<std::int64_t>(timeout_s * 1e9);
  while (monotonic_ns() < end) {
    drain(loop);
    if (loop.status().state == want) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return false;
}

}  // namespace

bool is_arm_bus(const std::string& bus) noexcept { return bus == "sim-arm" || bus == "fake-arm"; }

app::DaemonConfig make_config(const ArmOptions& o) {
  app::DaemonConfig c =
      is_arm_bus(o.bus)
          ? app::parse_daemon_config(app::sim_arm_config_yaml(), "<trocard-sim-arm.yaml>")
          : app::parse_daemon_config(app::default_config_yaml(), "<trocard default config>");
  c.arm_id = o.arm_id;
  c.dds.enabled = false;
  c.log_level = "warn";
  c.rt.fifo = o.fifo;
  c.rt.priority = o.priority;
  c.rt.lock_memory = o.lock_memory;
  if (o.bus == "fake") {
    // n copies of the first shipped joint, each with its own network seed.
    const control::JointControllerConfig jc = c.controller.joints.front();
    const trajectory::JointLimits tl = c.trajectory.joints.front();
    const safety::JointSafetyConfig sc = c.safety.joints.front();
    c.controller.joints.clear();
    c.trajectory.joints.clear();
    c.safety.joints.clear();
    for (int i = 0; i < o.joints; ++i) {
      const std::string name = "joint_" + std::to_string(i + 1);
      c.controller.joints.push_back(jc);
      c.controller.joints.back().name = name;
      // The ideal bus's joints are rigid: no transmission, so no shaping and no model.
      c.controller.joints.back().transmission = control::TransmissionConfig{};
      c.controller.joints.back().drnn.seed = static_cast<std::uint64_t>(i + 1);
      c.trajectory.joints.push_back(tl);
      c.trajectory.joints.back().name = name;
      c.safety.joints.push_back(sc);
      c.safety.joints.back().name = name;
    }
    // The fake bus replaces the plant; validate() only compares the plant's tracked count.
    c.sim.plant.scenario.tracked.assign(static_cast<std::size_t>(o.joints), 10);
    c.sim.plant_file.clear();
  } else if (is_arm_bus(o.bus)) {
    c.sim.real_time = false;  // the stepped run is simulated time
  } else if (o.joints != static_cast<int>(c.controller.joints.size())) {
    throw std::runtime_error("the sim backend tracks joints 10–11 only: use --bus fake for " +
                             std::to_string(o.joints) + " joints");
  }
  app::validate(c);
  return c;
}

ArmResult run_arm(const ArmOptions& o) {
  ArmResult r;
  r.rss_start_kib = read_rss_kib("self");
  try {
    const app::DaemonConfig c = make_config(o);
    // As runtime::Service does before it creates any thread (trocard's stacks under mlockall).
    rt::set_default_thread_stack(rt::thread_stack_bytes(c.rt));
    r.thread_stack_bytes = static_cast<double>(rt::thread_stack_bytes(c.rt));
    r.heap_prefault_bytes = static_cast<double>(c.rt.heap_prefault_bytes);
    r.telemetry_bytes = static_cast<double>(c.telemetry_ring) *
                        static_cast<double>(sizeof(runtime::TelemetryRecord));
    {
      // trajectory::Plan: per point a time, per point and joint a knot and a segment.
      const double n = static_cast<double>(c.joint_names().size());
      const double points = static_cast<double>(c.trajectory.max_points);
      r.trajectory_bytes =
          static_cast<double>(c.trajectory.submission_slots) *
          (points * 8.0 + points * n * static_cast<double>(sizeof(trajectory::JointState)) +
           (points - 1.0) * n * static_cast<double>(sizeof(trajectory::Segment)));
    }
    std::unique_ptr<hal::JointBus> bus = make_perf_bus(o, c);
    runtime::ControlLoop loop(c, *bus);
    r.rss_constructed_kib = read_rss_kib("self");
    const auto period_ns = loop.period_ns();
    const auto expected =
        static_cast<std::size_t>(o.duration_s * 1e9 / static_cast<double>(period_ns));
    std::vector<std::int64_t> wake, compute;
    wake.reserve(expected + 1000);
    compute.reserve(expected + 1000);

    loop.start();
    r.rt_report = loop.rt_report();
    while (loop.ticks() < 2) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    r.rss_started_kib = read_rss_kib("self");
    if (loop.send_command(safety::Command::kEnable) == 0)
      throw std::runtime_error("command ring full");
    if (!wait_state(loop, safety::State::kEnabled, 3.0)) {
      throw std::runtime_error(std::string("not enabled within 3 s (state ") +
                               safety::to_string(loop.status().state) + ")");
    }
    // Start from where the joints are (the trajectory's own first point continues from there).
    runtime::TelemetryRecord rec;
    std::vector<double> start(c.joint_names().size(), 0.0);
    while (loop.poll_telemetry(rec)) {
      for (std::size_t j = 0; j < start.size(); ++j) start[j] = rec.joints[j].position;
    }
    trajectory::JointTrajectory t =
        make_trajectory(c.joint_names(), start, o.duration_s + 1.5, c.trajectory.max_points, {});
    const std::int64_t t_start = monotonic_ns() + 20'000'000;
    t.start_time_ns = t_start;
    const trajectory::SubmitResult sr = loop.submit(t);
    if (!sr.accepted) throw std::runtime_error("trajectory refused: " + sr.text);
    // The window: 0.2 s after the trajectory starts (learning transient), then duration_s.
    const std::int64_t w0 = t_start + 200'000'000;
    const std::int64_t w1 = w0 + static_cast<std::int64_t>(o.duration_s * 1e9);
    while (monotonic_ns() < w0) {
      drain(loop);
      while (loop.poll_telemetry(rec)) {
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    const long rt_tid = find_rt_thread();
    const double cpu0 = rt_tid > 0 ? thread_cpu_ns(rt_tid) : 0.0;
    const std::uint64_t ticks0 = loop.ticks();
    const std::uint64_t alloc0 = testing::total_allocations();
    const std::uint64_t overruns0 = loop.status().overruns;
    std::uint64_t last_tick = 0;
    // Service side in the window: sleep, drain into the reserved vectors. No allocation here, so
    // the process-wide count is the RT thread's.
    while (monotonic_ns() < w1) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
      drain(loop);
      while (loop.poll_telemetry(rec)) {
        if (rec.time_ns < w0 || rec.time_ns >= w1) continue;
        if (last_tick != 0 && rec.tick > last_tick + 1)
          r.telemetry_lost += rec.tick - last_tick - 1;
        last_tick = rec.tick;
        if (rec.state != safety::State::kTracking) continue;
        if (wake.size() < wake.capacity()) {
          wake.push_back(rec.wake_latency_ns);
          compute.push_back(rec.compute_ns);
        }
      }
    }
    const std::uint64_t alloc1 = testing::total_allocations();
    const std::uint64_t ticks1 = loop.ticks();
    const double cpu1 = rt_tid > 0 ? thread_cpu_ns(rt_tid) : 0.0;
    r.split = read_memory_split("self");  // after the allocation window: it allocates
    r.overruns = loop.status().overruns - overruns0;
    r.final_state = safety::to_string(loop.status().state);
    loop.stop();
    bus->shutdown();

    const double dticks = static_cast<double>(std::max<std::uint64_t>(1, ticks1 - ticks0));
    r.allocations_per_tick = static_cast<double>(alloc1 - alloc0) / dticks;
    r.rt_cpu_ns_per_tick = (cpu1 - cpu0) / dticks;
    r.ticks = wake.size();
    if (wake.empty())
      throw std::runtime_error("no tracking tick recorded (state " + r.final_state + ")");
    double sum = 0;
    for (const auto v : compute) sum += static_cast<double>(v);
    r.compute_mean_us = sum / static_cast<double>(compute.size()) * 1e-3;
    r.wake_p50_us = percentile_us(wake, 0.5);
    r.wake_p99_us = percentile_us(wake, 0.99);
    r.wake_p999_us = percentile_us(wake, 0.999);
    r.wake_max_us = static_cast<double>(*std::max_element(wake.begin(), wake.end())) * 1e-3;
    r.compute_p50_us = percentile_us(compute, 0.5);
    r.compute_p99_us = percentile_us(compute, 0.99);
  } catch (const std::exception& e) {
    r.error = e.what();
  }
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  r.maxrss_kib = ru.ru_maxrss;
  return r;
}

void print_arm_result(const ArmResult& r) {
  std::printf("perf-arm ticks %llu\n", static_cast<unsigned long long>(r.ticks));
  std::printf("perf-arm telemetry_lost %llu\n", static_cast<unsigned long long>(r.telemetry_lost));
  std::printf("perf-arm wake_p50_us %.3f\nperf-arm wake_p99_us %.3f\n", r.wake_p50_us,
              r.wake_p99_us);
  std::printf("perf-arm wake_p999_us %.3f\nperf-arm wake_max_us %.3f\n", r.wake_p999_us,
              r.wake_max_us);
  std::printf("perf-arm compute_p50_us %.4f\nperf-arm compute_p99_us %.4f\n", r.compute_p50_us,
              r.compute_p99_us);
  std::printf("perf-arm compute_mean_us %.4f\n", r.compute_mean_us);
  std::printf("perf-arm rt_cpu_ns_per_tick %.1f\n", r.rt_cpu_ns_per_tick);
  std::printf("perf-arm allocations_per_tick %.6f\n", r.allocations_per_tick);
  std::printf("perf-arm overruns %llu\n", static_cast<unsigned long long>(r.overruns));
  std::printf("perf-arm maxrss_kib %ld\n", r.maxrss_kib);
  std::printf(
      "perf-arm rss_start_kib %.0f\nperf-arm rss_constructed_kib %.0f\n"
      "perf-arm rss_started_kib %.0f\n",
      r.rss_start_kib, r.rss_constructed_kib, r.rss_started_kib);
  const MemorySplit& m = r.split;
  std::printf(
      "perf-arm mem_ok %d\nperf-arm mem_rss_kib %.0f\nperf-arm mem_binary_kib %.0f\n"
      "perf-arm mem_libraries_kib %.0f\nperf-arm mem_thread_stacks_kib %.0f\n"
      "perf-arm mem_thread_stacks %d\nperf-arm mem_arenas_kib %.0f\n"
      "perf-arm mem_main_heap_kib %.0f\nperf-arm mem_main_stack_kib %.0f\n"
      "perf-arm mem_anonymous_kib %.0f\nperf-arm mem_other_kib %.0f\n",
      m.ok ? 1 : 0, m.rss_kib, m.binary_kib, m.libraries_kib, m.thread_stacks_kib, m.thread_stacks,
      m.arenas_kib, m.main_heap_kib, m.main_stack_kib, m.anonymous_kib, m.other_kib);
  std::printf(
      "perf-arm cfg_trajectory_bytes %.0f\nperf-arm cfg_telemetry_bytes %.0f\n"
      "perf-arm cfg_heap_prefault_bytes %.0f\nperf-arm cfg_thread_stack_bytes %.0f\n",
      r.trajectory_bytes, r.telemetry_bytes, r.heap_prefault_bytes, r.thread_stack_bytes);
  std::printf("perf-arm final_state %s\n", r.final_state.empty() ? "-" : r.final_state.c_str());
  std::printf("perf-arm rt_report %s\n", r.rt_report.c_str());
  std::printf("perf-arm error %s\n", r.error.c_str());
  std::fflush(stdout);
}

bool parse_arm_result(const std::string& text, ArmResult& r) {
  std::istringstream in(text);
  std::string line;
  bool any = false;
  while (std::getline(in, line)) {
    if (line.rfind("perf-arm ", 0) != 0) continue;
    const std::string rest = line.substr(9);
    const auto sp = rest.find(' ');
    const std::string key = rest.substr(0, sp);
    const std::string value = sp == std::string::npos ? "" : rest.substr(sp + 1);
    any = true;
    auto num = [&] { return value.empty() ? 0.0 : std::stod(value); };
    if (key == "ticks")
      r.ticks = static_cast<std::uint64_t>(num());
    else if (key == "telemetry_lost")
      r.telemetry_lost = static_cast<std::uint64_t>(num());
    else if (key == "wake_p50_us")
      r.wake_p50_us = num();
    else if (key == "wake_p99_us")
      r.wake_p99_us = num();
    else if (key == "wake_p999_us")
      r.wake_p999_us = num();
    else if (key == "wake_max_us")
      r.wake_max_us = num();
    else if (key == "compute_p50_us")
      r.compute_p50_us = num();
    else if (key == "compute_p99_us")
      r.compute_p99_us = num();
    else if (key == "compute_mean_us")
      r.compute_mean_us = num();
    else if (key == "rt_cpu_ns_per_tick")
      r.rt_cpu_ns_per_tick = num();
    else if (key == "allocations_per_tick")
      r.allocations_per_tick = num();
    else if (key == "overruns")
      r.overruns = static_cast<std::uint64_t>(num());
    else if (key == "maxrss_kib")
      r.maxrss_kib = static_cast<long>(num());
    else if (key == "rss_start_kib")
      r.rss_start_kib = num();
    else if (key == "rss_constructed_kib")
      r.rss_constructed_kib = num();
    else if (key == "rss_started_kib")
      r.rss_started_kib = num();
    else if (key == "mem_ok")
      r.split.ok = num() != 0.0;
    else if (key == "mem_rss_kib")
      r.split.rss_kib = num();
    else if (key == "mem_binary_kib")
      r.split.binary_kib = num();
    else if (key == "mem_libraries_kib")
      r.split.libraries_kib = num();
    else if (key == "mem_thread_stacks_kib")
      r.split.thread_stacks_kib = num();
    else if (key == "mem_thread_stacks")
      r.split.thread_stacks = static_cast<int>(num());
    else if (key == "mem_arenas_kib")
      r.split.arenas_kib = num();
    else if (key == "mem_main_heap_kib")
      r.split.main_heap_kib = num();
    else if (key == "mem_main_stack_kib")
      r.split.main_stack_kib = num();
    else if (key == "mem_anonymous_kib")
      r.split.anonymous_kib = num();
    else if (key == "mem_other_kib")
      r.split.other_kib = num();
    else if (key == "cfg_trajectory_bytes")
      r.trajectory_bytes = num();
    else if (key == "cfg_telemetry_bytes")
      r.telemetry_bytes = num();
    else if (key == "cfg_heap_prefault_bytes")
      r.heap_prefault_bytes = num();
    else if (key == "cfg_thread_stack_bytes")
      r.thread_stack_bytes = num();
    else if (key == "final_state")
      r.final_state = value;
    else if (key == "rt_report")
      r.rt_report = value;
    else if (key == "error")
      r.error = value;
  }
  return any;
}

SteppedResult step_arm(const ArmOptions& o, std::uint64_t ticks) {
  SteppedResult r;
  try {
    const app::DaemonConfig c = make_config(o);
    std::unique_ptr<hal::JointBus> bus = make_perf_bus(o, c);
    // The whole arm runs as trocard runs it: with its models (deflection shaping on 10–11).
    const std::unique_ptr<runtime::LoopModels> models =
        is_arm_bus(o.bus) ? app::make_models(c) : nullptr;
    runtime::ControlLoop loop(c, *bus, models ? models->model : nullptr,
                              models ? models->link_model : nullptr);
    bus->configure();
    bus->activate();
    const std::int64_t period = loop.period_ns();
    std::int64_t now = monotonic_ns();
    auto tick = [&] {
      loop.tick(now, 0, false);
      now += period;
    };
    for (int i = 0; i < 3; ++i) tick();
    loop.send_command(safety::Command::kEnable);
    for (int i = 0; i < 2000 && loop.status().state != safety::State::kEnabled; ++i) {
      tick();
      drain(loop);
    }
    if (loop.status().state != safety::State::kEnabled) {
      throw std::runtime_error(std::string("not enabled (state ") +
                               safety::to_string(loop.status().state) + ")");
    }
    runtime::TelemetryRecord rec;
    std::vector<double> start(c.joint_names().size(), 0.0);
    while (loop.poll_telemetry(rec)) {
      for (std::size_t j = 0; j < start.size(); ++j) start[j] = rec.joints[j].position;
    }
    const double duration = static_cast<double>(ticks + 1000) * c.period_s + 1.0;
    // The whole arm's joints move a tenth of their soft range (its column has 0.16 m).
    std::vector<double> amplitude;
    if (is_arm_bus(o.bus)) {
      for (const trajectory::JointLimits& l : c.trajectory.joints) {
        amplitude.push_back(std::min(0.3, 0.1 * (l.max_position - l.min_position)));
      }
    }
    trajectory::JointTrajectory t =
        make_trajectory(c.joint_names(), start, duration, c.trajectory.max_points, amplitude);
    t.start_time_ns = now + 10 * period;
    const trajectory::SubmitResult sr = loop.submit(t);
    if (!sr.accepted) throw std::runtime_error("trajectory refused: " + sr.text);
    for (int i = 0; i < 500; ++i) {  // into tracking, past the learning transient
      tick();
      drain(loop);
      while (loop.poll_telemetry(rec)) {
      }
    }
    if (loop.status().state != safety::State::kTracking) {
      throw std::runtime_error(std::string("not tracking (state ") +
                               safety::to_string(loop.status().state) + ")");
    }
    constexpr std::uint64_t kBatch = 500;
    std::vector<double> batch_ns;
    batch_ns.reserve(ticks / kBatch + 2);
    const testing::ScopedAllocationCounter allocations;
    std::uint64_t done = 0;
    while (done < ticks) {
      const std::uint64_t n = std::min(kBatch, ticks - done);
      const std::int64_t t0 = monotonic_ns();
      for (std::uint64_t i = 0; i < n; ++i) tick();
      const std::int64_t t1 = monotonic_ns();
      if (batch_ns.size() < batch_ns.capacity()) {
        batch_ns.push_back(static_cast<double>(t1 - t0) / static_cast<double>(n));
      }
      drain(loop);
      while (loop.poll_telemetry(rec)) {
      }
      done += n;
    }
    r.allocations = allocations.count();
    r.ticks = done;
    r.final_state = safety::to_string(loop.status().state);
    std::sort(batch_ns.begin(), batch_ns.end());
    r.ns_per_tick = batch_ns.empty() ? 0.0 : batch_ns.front();
    r.median_ns = batch_ns.empty() ? 0.0 : batch_ns[batch_ns.size() / 2];
    bus->deactivate();
    bus->shutdown();
  } catch (const std::exception& e) {
    r.error = e.what();
  }
  return r;
}

}  // namespace trocar::perf
