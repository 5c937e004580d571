// trocar-perf: trocard's performance measured against this machine's own limits in the
// same run, printed as a Markdown table (or --json). `trocar-bench perf` is meant to forward here.
//
// Every figure stands beside a limit taken in the same run: the RT loop's wake-up latency beside
// cyclictest before and after it, the controller's time beside a FLOP count over the FLOP rate
// measured now, arms added beside the one-arm figures. Targets are printed as goals, never
// asserted: the run fails only on a usage error (the CTest check `perf_short` judges the JSON).
//
// `trocar-perf arm ...` is the internal child mode: one arm (runtime::ControlLoop on a HAL) in its
// own process, for the latency, memory and scale rows. Memory is also split by mapping (smaps:
// code, thread stacks, arenas, large allocations) beside what the config sizes.
//
// DDS rows: ddsperf ping-pong (the limit), then trocar-dds-bench (tools/trocarctl, exec'd from the
// bin dir; its Markdown output is parsed) with its own trocard, every participant on
// tools/config/cyclonedds-loopback.xml (CYCLONEDDS_URI and --dds-config).
#include <net/if.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "arm.hpp"
#include "flops.hpp"
#include "probes.hpp"
#include "report.hpp"
#include "trocar/app/daemon_config.hpp"
#include "trocar/dds/domain.hpp"
#include "trocar/tick/tick_record.hpp"

namespace {

using namespace trocar;
using namespace trocar::perf;

constexpr int kUsageError = 2;

struct Plan {
  bool short_mode = false;
  bool compute_only = false;      // --compute: machine limits and compute per tick only
  long cyclictest_loops = 30000;  // at 1 kHz: 30 s
  double arm_s = 30.0;            // 1-arm latency run
  double scale_s = 15.0;          // per arm count
  double rates_s = 0.3;           // per FLOP kernel
  double controller_s = 1.0;      // per joint count
  std::uint64_t stepped_ticks = 20000;
  double rss_s = 2.0;
  double ddsperf_s = 5.0;
  int dds_trajectories = 200;  // trocar-dds-bench: writes measured
  double dds_telemetry_s = 20.0;
  double dds_ddsperf_s = 5.0;
  int max_arms = 4;
  int priority = 80;
};

Plan short_plan(Plan p) {
  p.short_mode = true;
  p.cyclictest_loops = 1000;
  p.arm_s = 1.0;
  p.scale_s = 0.5;
  p.rates_s = 0.05;
  p.controller_s = 0.1;
  p.stepped_ticks = 2000;
  p.rss_s = 0.5;
  p.ddsperf_s = 2.0;  // ddsperf reports once a second
  // trocar-dds-bench's minimums (10 writes, 1 s of telemetry); its own ddsperf drops the first
  // second (discovery), so 3 s leave it 1 or 2 reports. About 8 s in all.
  p.dds_trajectories = 10;
  p.dds_telemetry_s = 1.0;
  p.dds_ddsperf_s = 3.0;
  return p;
}

std::string fmt(double v, int digits = 3) { return format_number(v, digits); }

std::optional<double> ratio(std::optional<double> a, std::optional<double> b) {
  if (!a || !b || *b <= 0.0) return std::nullopt;
  return *a / *b;
}

// Child `trocar-perf arm` processes, all started before any is waited for.
std::vector<ArmResult> run_arms(const std::string& self, const std::string& tmp, int count,
                                const std::string& bus, int joints, double seconds,
                                const Plan& plan, bool fifo, std::vector<long>& maxrss) {
  std::vector<Child> children;
  for (int i = 0; i < count; ++i) {
    const std::string id = "perfarm" + std::to_string(i + 1);
    std::vector<std::string> argv = {self,         "arm",
                                     "--arm-id",   id,
                                     "--bus",      bus,
                                     "--joints",   std::to_string(joints),
                                     "--duration", std::to_string(seconds),
                                     "--priority", std::to_string(plan.priority)};
    if (!fifo) argv.push_back("--no-fifo");
    children.push_back(spawn(argv, tmp + "/" + id + "-" + bus + std::to_string(joints) + ".log"));
  }
  std::vector<ArmResult> out;
  maxrss.clear();
  for (const Child& c : children) {
    const Finished f = finish(c, seconds + 30.0);
    ArmResult r;
    if (!parse_arm_result(f.out, r)) {
      r.error = "the arm process printed no result (exit " + std::to_string(f.exit_code) +
                (f.timed_out ? ", killed after its deadline" : "") + ")";
    }
    if (r.error.empty() && f.exit_code != 0) r.error = "exit " + std::to_string(f.exit_code);
    out.push_back(r);
    maxrss.push_back(f.maxrss_kib);
  }
  return out;
}

// What trocar-dds-bench prints (it has no machine-readable output: its Markdown is parsed).
struct DdsBench {
  bool ok = false;
  std::string error;
  double write_to_tick_median_us = 0, write_to_tick_p99_us = 0;
  long writes = 0;
  double ddsperf_rtt_median_us = 0;
  double telemetry_s = 0, telemetry_hz = 0;
  double best_expected = 0, best_received = 0, best_lost = 0;
  double reliable_expected = 0, reliable_received = 0, reliable_lost = 0;
  double ring_dropped = 0, overruns = 0;
};

DdsBench parse_dds_bench(const std::string& out) {
  DdsBench b;
  std::smatch m;
  const std::regex write(
      R"(\| JointTrajectory write[^|]*\| ([0-9.]+) us \| ([0-9.]+) us \| ([0-9]+) \|)");
  const std::regex rtt(R"(\| ddsperf ping-pong round trip[^|]*\| ([0-9.]+) us \|)");
  const std::regex window(R"(\| telemetry ([0-9.]+) s at ([0-9.]+) Hz \|)");
  const std::regex best(R"(\| best-effort reader[^|]*\| ([0-9]+) \| ([0-9]+) \| ([0-9]+) \|)");
  const std::regex reliable(R"(\| reliable recorder[^|]*\| ([0-9]+) \| ([0-9]+) \| ([0-9]+) \|)");
  const std::regex daemon(
      R"(daemon side during the window: ([0-9]+) records dropped by the RT ring; ([0-9]+) overruns)");
  bool have_write = false, have_best = false, have_reliable = false;
  std::istringstream in(out);
  std::string line;
  while (std::getline(in, line)) {
    if (std::regex_search(line, m, write)) {
      b.write_to_tick_median_us = std::stod(m[1]);
      b.write_to_tick_p99_us = std::stod(m[2]);
      b.writes = std::stol(m[3]);
      have_write = true;
    } else if (std::regex_search(line, m, rtt)) {
      b.ddsperf_rtt_median_us = std::stod(m[1]);
    } else if (std::regex_search(line, m, window)) {
      b.telemetry_s = std::stod(m[1]);
      b.telemetry_hz = std::stod(m[2]);
    } else if (std::regex_search(line, m, best)) {
      b.best_expected = std::stod(m[1]);
      b.best_received = std::stod(m[2]);
      b.best_lost = std::stod(m[3]);
      have_best = true;
    } else if (std::regex_search(line, m, reliable)) {
      b.reliable_expected = std::stod(m[1]);
      b.reliable_received = std::stod(m[2]);
      b.reliable_lost = std::stod(m[3]);
      have_reliable = true;
    } else if (std::regex_search(line, m, daemon)) {
      b.ring_dropped = std::stod(m[1]);
      b.overruns = std::stod(m[2]);
    }
  }
  b.ok = have_write && have_best && have_reliable && b.writes > 0 && b.telemetry_s > 0;
  if (!b.ok) b.error = "no result table in trocar-dds-bench's output";
  return b;
}

std::string trocard_dds_support(const std::string& trocard) {
  const Finished f = run_process({trocard, "--help"}, 10.0);
  return f.out.find("--dds-domain") != std::string::npos ? "yes" : "no";
}

// ------------------------------------------------------------------------------ CAN probe

/// What the HIL tracking case printed (tests/hil/hil_daemon_test.cpp, "HIL wire"/"HIL budget").
struct CanRun {
  bool ok = false;
  std::string error;
  std::string log;    ///< where its output went
  std::string where;  ///< "vcan in a qemu TCG guest" or "native vcan"
  double period_ms = 0, bit_rate = 0;
  double sync_to_tpdo_median_us = 0, sync_to_tpdo_p99_us = 0;
  double tpdo_to_rpdo_median_us = 0, tpdo_to_rpdo_p99_us = 0;
  double frames_per_cycle = 0, measured_load_pct = 0;
  double classic_2j_1khz_pct = 0, classic_11j_1khz_pct = 0;
  double fd_2j_1khz_5m_pct = 0, fd_11j_1khz_5m_pct = 0;
};

bool native_vcan() {
  const int fd = ::socket(PF_CAN, SOCK_RAW, 1);
  if (fd < 0) return false;
  ::close(fd);
  return ::if_nametoindex("vcan0") != 0;
}

CanRun parse_can_run(const std::string& out) {
  CanRun c;
  // Each "HIL wire"/"HIL budget" line's pattern and the figures its groups fill, in order.
  struct Field {
    const char* pattern;
    std::vector<double*> into;
  };
  const Field fields[] = {
      {R"(SYNC period mean ([0-9.]+) ms)", {&c.period_ms}},
      {R"(SYNC -> both TPDO1 median ([0-9.]+) us, p99 ([0-9.]+) us)",
       {&c.sync_to_tpdo_median_us, &c.sync_to_tpdo_p99_us}},
      {R"(TPDO1 -> next RPDO median ([0-9.]+) us, p99 ([0-9.]+) us)",
       {&c.tpdo_to_rpdo_median_us, &c.tpdo_to_rpdo_p99_us}},
      {R"(([0-9.]+) frames per cycle; measured load \(worst-case stuffing\) ([0-9.]+) % of )"
       R"(([0-9]+) bit/s)",
       {&c.frames_per_cycle, &c.measured_load_pct, &c.bit_rate}},
      {R"(classic CAN [0-9]+ bit/s, 2 joints, 1\.0 ms: .* load ([0-9.]+) %)",
       {&c.classic_2j_1khz_pct}},
      {R"(classic CAN [0-9]+ bit/s, 11 joints, 1\.0 ms: .* load ([0-9.]+) %)",
       {&c.classic_11j_1khz_pct}},
      {R"(CAN FD .* 2 joints, 1\.0 ms: load [0-9.]+ % at 2 Mbit/s data, ([0-9.]+) % at 5)",
       {&c.fd_2j_1khz_5m_pct}},
      {R"(CAN FD .* 11 joints, 1\.0 ms: load [0-9.]+ % at 2 Mbit/s data, ([0-9.]+) % at 5)",
       {&c.fd_11j_1khz_5m_pct}},
  };
  std::size_t found = 0;
  for (const Field& f : fields) {
    std::smatch m;
    if (!std::regex_search(out, m, std::regex(f.pattern))) continue;
    for (std::size_t i = 0; i < f.into.size(); ++i) *f.into[i] = std::stod(m[i + 1]);
    ++found;
  }
  c.ok = found == std::size(fields) && c.period_ms > 0 && c.bit_rate > 0;
  if (!c.ok) {
    c.error = "the HIL run printed " + std::to_string(found) + " of its " +
              std::to_string(std::size(fields)) + " figures";
  }
  return c;
}

CanRun run_can_probe(const std::string& bin_dir, const std::string& tmp) {
  const std::string source = TROCAR_PERF_SOURCE_DIR;
  const std::string test = bin_dir + "/hil_daemon_test";
  const std::string drive = bin_dir + "/trocar-sim-drive";
  const std::string config = source + "/tests/hil/trocard-canopen-hil.yaml";
  const std::string runner = source + "/tests/hil/run-in-qemu.sh";
  const std::string candump = access("/usr/bin/candump", X_OK) == 0 ? "/usr/bin/candump" : "";
  CanRun none;
  if (access(test.c_str(), X_OK) != 0 || access(drive.c_str(), X_OK) != 0) {
    none.error = "needs hil_daemon_test and trocar-sim-drive in " + bin_dir + " (a build tree)";
    return none;
  }
  if (candump.empty()) {
    none.error = "needs candump (Debian can-utils)";
    return none;
  }
  const std::string filter = "--gtest_filter=HilDaemonTest.Tracks*";
  std::vector<std::string> cmd;
  std::string where;
  if (native_vcan()) {
    cmd = {test, "--gtest_color=no", filter};
    where = "native vcan";
  } else {
    if (access(runner.c_str(), X_OK) != 0) {
      none.error = "this kernel has no vcan and the qemu runner " + runner + " is missing";
      return none;
    }
    cmd = {runner,
           "--timeout",
           "240",
           "--smp",
           "1",
           "--bin",
           drive,
           "--bin",
           test,
           "--bin",
           candump,
           "--file",
           config,
           "--run",
           "TROCAR_REQUIRE_VCAN=1 TROCAR_HIL_CONFIG=/data/trocard-canopen-hil.yaml "
           "TROCAR_DRIVE_EMULATOR=/bin/trocar-sim-drive TROCAR_CANDUMP=/bin/candump "
           "hil_daemon_test --gtest_color=no " +
               filter};
    where = "vcan in a qemu TCG guest";
  }
  std::vector<std::string> env;
  if (native_vcan()) {
    env = {"TROCAR_REQUIRE_VCAN=1", "TROCAR_HIL_CONFIG=" + config, "TROCAR_DRIVE_EMULATOR=" + drive,
           "TROCAR_CANDUMP=" + candump};
  }
  const std::string log = tmp + "/can.log";
  const Finished f = run_process(cmd, 300.0, log, env);
  {
    std::ofstream o(tmp + "/can.out");
    o << f.out;
  }
  CanRun c = parse_can_run(f.out);
  c.where = where;
  c.log = tmp + "/can.out";
  if (f.exit_code != 0) {
    c.ok = false;
    c.error = "the HIL tracking run exited " + std::to_string(f.exit_code) +
              (f.timed_out ? " (killed after its deadline)" : "") + " (output " + c.log + ")";
  }
  return c;
}

// ------------------------------------------------------------------------------ the tables

/// What every table reads and appends to: the plan, where the programs are, this run's scratch
/// directory and the rows so far (printed in the order they are added).
struct Run {
  Plan plan;
  std::string self;  ///< this executable: the arm processes are its `arm` mode
  std::string bin_dir;
  std::string tmp;  ///< this run's own temporary directory
  std::string trocard_path, bench_path, dds_bench_path;
  bool have_trocard = false, have_bench = false, have_dds_bench = false;
  int dds_domain = 97;        ///< the ddsperf ping-pong's
  int dds_bench_domain = 94;  ///< trocar-dds-bench's daemon (+2: the DDS trocard memory probe)
  bool keep_logs = false;     ///< set when a child failed: its logs are kept for reading
  std::chrono::steady_clock::time_point t_start;
  std::vector<Row> rows;

  void add(Row r) { rows.push_back(std::move(r)); }
  /// Progress on stderr (stdout is the table): what runs now and the time so far.
  void progress(const char* what) const {
    std::fprintf(stderr, "trocar-perf: %6.1f s  %s\n",
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count(),
                 what);
  }
};

/// The one-arm RT run and the cyclictest runs around it; the scale and memory tables reuse them.
struct WakeUp {
  bool fifo = false;
  std::string sched;  ///< the RT loop's scheduling, in words
  Cyclictest before, after;
  std::vector<ArmResult> one;  ///< the one arm process
  std::vector<long> rss_one;   ///< its peak RSS [KiB]

  /// The mean of `field` over the cyclictest runs that succeeded (none: nullopt).
  [[nodiscard]] std::optional<double> cyc_mean(double Cyclictest::*field) const {
    std::vector<double> v;
    if (before.ok) v.push_back(before.*field);
    if (after.ok) v.push_back(after.*field);
    if (v.empty()) return std::nullopt;
    double s = 0;
    for (double x : v) s += x;
    return s / static_cast<double>(v.size());
  }
  /// What cyc_mean() is, in words, with each run's figure or error.
  [[nodiscard]] std::string cyc_text(double Cyclictest::*field) const {
    auto one_text = [&](const Cyclictest& c) {
      return c.ok ? fmt(c.*field) + " µs" : "failed: " + c.error;
    };
    return "mean of cyclictest before (" + one_text(before) + ") and after (" + one_text(after) +
           ")";
  }
};

/// Table "Wake-up latency of the RT loop": one arm process at 1 kHz beside cyclictest run before
/// and after it, same period and priority.
WakeUp wake_up_table(Run& run) {
  WakeUp w;
  std::string fifo_why;
  w.fifo = fifo_permitted(run.plan.priority, fifo_why);
  w.sched =
      w.fifo ? "SCHED_FIFO " + std::to_string(run.plan.priority) : "SCHED_OTHER (" + fifo_why + ")";
  run.progress("cyclictest (before), the RT loop, cyclictest (after)");
  w.before = run_cyclictest(1000, run.plan.cyclictest_loops, run.plan.priority, w.fifo);
  w.one = run_arms(run.self, run.tmp, 1, "sim", 2, run.plan.arm_s, run.plan, w.fifo, w.rss_one);
  w.after = run_cyclictest(1000, run.plan.cyclictest_loops, run.plan.priority, w.fifo);
  const ArmResult& a1 = w.one.front();

  const std::string wake_note =
      "runtime::ControlLoop RT thread + sim backend (2 joints tracking, "
      "learning on) in its own process, " +
      w.sched + ", 1 kHz; " + std::to_string(a1.ticks) + " ticks; " + a1.rt_report;
  struct WakeRow {
    const char* id;
    const char* what;
    double ArmResult::*arm;
    double Cyclictest::*cyc;
    const char* target;
  };
  const WakeRow wake_rows[] = {
      {"wake_p50", "wake-up latency p50", &ArmResult::wake_p50_us, &Cyclictest::p50_us, ""},
      {"wake_p99", "wake-up latency p99", &ArmResult::wake_p99_us, &Cyclictest::p99_us,
       "≤ 1.2× cyclictest p99"},
      {"wake_p999", "wake-up latency p99.9", &ArmResult::wake_p999_us, &Cyclictest::p999_us, ""},
      {"wake_max", "wake-up latency max", &ArmResult::wake_max_us, &Cyclictest::max_us, ""},
  };
  for (const WakeRow& wr : wake_rows) {
    Row r;
    r.id = wr.id;
    r.group =
        "Wake-up latency of the RT loop at 1 kHz (beside cyclictest, same period and priority)";
    r.metric = wr.what;
    r.unit = "µs";
    r.target = wr.target;
    if (!a1.error.empty()) {
      r.not_measured = "the arm process failed: " + a1.error;
    } else {
      r.figure = a1.*(wr.arm);
    }
    r.limit = w.cyc_mean(wr.cyc);
    r.limit_text = w.cyc_text(wr.cyc);
    r.ratio = ratio(r.figure, r.limit);
    if (std::string(wr.id) == "wake_p50") r.note = wake_note;
    if (std::string(wr.id) == "wake_max") {
      r.note = "cyclictest: " + (w.before.ok ? w.before.command : w.before.error) + " (" +
               std::to_string(w.before.samples) + " + " + std::to_string(w.after.samples) +
               " samples); overruns in the loop run: " + std::to_string(a1.overruns);
    }
    run.add(r);
  }
  return w;
}

/// Table "Scale": 1 to plan.max_arms arm processes at once (the 1-arm row is the wake-up run).
void scale_table(Run& run, const WakeUp& wake) {
  run.progress("scale: more arm processes");
  std::vector<std::vector<ArmResult>> scale{wake.one};
  for (int n = 2; n <= run.plan.max_arms; ++n) {
    std::vector<long> rss;
    scale.push_back(
        run_arms(run.self, run.tmp, n, "sim", 2, run.plan.scale_s, run.plan, wake.fifo, rss));
  }
  std::optional<double> cpu_one;
  for (std::size_t k = 0; k < scale.size(); ++k) {
    const int n = static_cast<int>(k + 1);
    double p99 = 0, worst_p99 = 0, worst_max = 0, cpu = 0, comp = 0;
    std::string err;
    for (const ArmResult& r : scale[k]) {
      if (!r.error.empty()) err = r.error;
      p99 += r.wake_p99_us;
      worst_p99 = std::max(worst_p99, r.wake_p99_us);
      worst_max = std::max(worst_max, r.wake_max_us);
      cpu += r.rt_cpu_ns_per_tick;
      comp += r.compute_p50_us;
    }
    const double dn = static_cast<double>(n);
    const std::string group = "Scale: 1 to " + std::to_string(run.plan.max_arms) +
                              " arm processes on one host (2 joints each, sim backend, DDS off, " +
                              wake.sched + ")";
    Row w;
    w.id = "scale_" + std::to_string(n) + "arm_wake_p99";
    w.group = group;
    w.metric = std::to_string(n) + " arm" + (n > 1 ? "s" : "") + ": wake-up p99 (mean over arms)";
    w.unit = "µs";
    Row c;
    c.id = "scale_" + std::to_string(n) + "arm_tick_cpu";
    c.group = group;
    c.metric = std::to_string(n) + " arm" + (n > 1 ? "s" : "") +
               ": RT-thread CPU per tick (mean over arms)";
    c.unit = "µs";
    if (!err.empty()) {
      w.not_measured = c.not_measured = "an arm process failed: " + err;
    } else {
      w.figure = p99 / dn;
      c.figure = cpu / dn * 1e-3;
      if (n == 1) cpu_one = c.figure;
    }
    w.limit = wake.cyc_mean(&Cyclictest::p99_us);
    w.limit_text = "cyclictest p99 (mean of before/after, 1 thread)";
    w.ratio = ratio(w.figure, w.limit);
    w.note = "worst arm p99 " + fmt(worst_p99) + " µs, worst max " + fmt(worst_max) + " µs" +
             (n == 1 ? "; the 1-arm row is the wake-up run above" : "");
    c.limit = cpu_one;
    c.limit_text = "1 arm alone";
    c.ratio = ratio(c.figure, c.limit);
    c.target = "flat (per-arm cost independent of arms)";
    c.note = "loop compute p50 " + fmt(comp / dn) +
             " µs from telemetry (includes the sim plant's "
             "RK4 step inside HAL write; schedstat CPU includes wake-up and sleep)";
    run.add(w);
    run.add(c);
  }
}

/// The FLOP bound of one joint-tick: the analytic count over the rates measured in this run.
struct FlopBound {
  FlopCount flops;
  double per_joint_ns = 0;         ///< at the vector rate
  double per_joint_scalar_ns = 0;  ///< at the scalar rate
};

/// Table "Machine limits measured in this run": the FLOP and sigmoid rates, the FLOP count of a
/// joint-tick and the bound they give.
FlopBound machine_limits_table(Run& run, const control::JointControllerConfig& joint) {
  FlopBound bound;
  bound.flops = count_flops(joint.drnn);
  const FlopCount& flops = bound.flops;
  run.progress("FLOP-rate kernels");
  const MachineRates rates = measure_rates(run.plan.rates_s);
  bound.per_joint_ns =
      1e9 * (flops.arithmetic() / rates.vector_flops + flops.sigmoids / rates.sigmoid_per_s);
  bound.per_joint_scalar_ns =
      1e9 * (flops.arithmetic() / rates.scalar_flops + flops.sigmoids / rates.sigmoid_per_s);
  const std::string g = "Machine limits measured in this run (calibrated kernels)";
  Row s;
  s.id = "rate_scalar";
  s.group = g;
  s.metric = "scalar FLOP rate (12 independent multiply-add chains)";
  s.figure = rates.scalar_flops * 1e-9;
  s.unit = "GFLOP/s";
  s.note = "-ffp-contract=off (ISO C++): a multiply-add is 2 FLOP";
  run.add(s);
  Row v = s;
  v.id = "rate_vector";
  v.metric = "vector FLOP rate (32 chains, vectorised)";
  v.figure = rates.vector_flops * 1e-9;
  v.note = std::string("ISA: ") + rates.isa;
  run.add(v);
  Row e = s;
  e.id = "rate_sigmoid";
  e.metric = "sigmoid F and F' per hidden unit (eq 24, 10 units)";
  e.figure = rates.sigmoid_per_s * 1e-6;
  e.unit = "M/s";
  {
    char buf[160];
    std::snprintf(buf, sizeof buf,
                  "Eigen's vectorised exp; the faster of two units at a time as Drnn::forward "
                  "(%.0f M/s) and one expression over the 10 (%.0f M/s)",
                  rates.sigmoid_pairwise_per_s * 1e-6, rates.sigmoid_whole_per_s * 1e-6);
    e.note = buf;
  }
  run.add(e);
  Row f;
  f.id = "flops_per_joint";
  f.group = g;
  f.metric = "FLOP per joint-tick (analytic, PD + DRNN, h = " + std::to_string(flops.hidden) +
             ", " + std::to_string(flops.inputs) + " inputs)";
  f.figure = flops.arithmetic();
  f.unit = "FLOP";
  f.note = "PD/eq 14 " + fmt(flops.pd) + " + eqs 23–25, 29–30 " + fmt(flops.forward) +
           " + eqs 26–28, 31–32 " + fmt(flops.learn) + ", plus " + fmt(flops.sigmoids) +
           " sigmoid evaluations";
  run.add(f);
  Row b;
  b.id = "bound_per_joint";
  b.group = g;
  b.metric = "roofline-style lower bound per joint-tick";
  b.figure = bound.per_joint_ns;
  b.unit = "ns";
  b.note =
      "FLOP / vector rate + sigmoids / sigmoid rate; at the scalar rate: " +
      fmt(bound.per_joint_scalar_ns) +
      " ns (data fits in L1: compute-bound); with the paper's equations alone (" +
      fmt(flops.paper_minimum) + " FLOP: no finite-checks, shared products once): " +
      fmt(1e9 * (flops.paper_minimum / rates.vector_flops + flops.sigmoids / rates.sigmoid_per_s)) +
      " ns";
  run.add(b);
  return bound;
}

/// The timed controller steps and stepped ticks; the memory table reports their allocations.
struct Compute {
  std::vector<StepTiming> timings;  ///< Controller::step at 2, 11 and 44 joints
  SteppedResult st2;                ///< ControlLoop::tick, 2 joints, sim backend
  SteppedResult st11;               ///< ControlLoop::tick, 11 joints, fake HAL
  SteppedResult arm_fake;           ///< ControlLoop::tick, the whole-arm config, fake HAL
  SteppedResult arm_sim;            ///< the same on its sim backend (the 11-body plant)
  StepTiming networks11;            ///< the 11 networks alone (forward + learn)
};

/// The group of the compute table's rows.
constexpr const char* kComputeGroup =
    "Compute per tick: control::Controller::step, adaptive, learning on (beside the FLOP bound)";

/// Table "Compute per tick", first part: Controller::step for 2, 11 and 44 joints beside the FLOP
/// bound, and its linearity in joints.
std::vector<StepTiming> controller_step_rows(Run& run, const control::JointControllerConfig& joint,
                                             const FlopBound& bound) {
  run.progress("Controller::step for 2, 11, 44 joints");
  std::vector<StepTiming> timings;
  for (const int n : {2, 11, 44})
    timings.push_back(time_controller_step(joint, n, run.plan.controller_s));
  const std::string cg = kComputeGroup;
  for (const StepTiming& t : timings) {
    const double dn = t.joints;
    Row r;
    r.id = "compute_tick_" + std::to_string(t.joints) + "j";
    r.group = cg;
    r.metric = std::to_string(t.joints) + " joints" + (t.joints == 44 ? " (4 arms' worth)" : "") +
               ": time per tick";
    r.figure = t.min_ns;
    r.unit = "ns";
    r.limit = bound.per_joint_ns * dn;
    r.limit_text = "FLOP bound";
    r.ratio = ratio(r.figure, r.limit);
    r.target = t.joints == 11 ? "< 2000 ns" : "";
    r.note = "best batch, as the rate kernels (median " + fmt(t.median_ns) + " ns), " +
             std::to_string(t.steps) + " steps; ratio to the scalar bound " +
             fmt(t.min_ns / (bound.per_joint_scalar_ns * dn)) + "×";
    run.add(r);
    Row j;
    j.id = "compute_joint_" + std::to_string(t.joints) + "j";
    j.group = cg;
    j.metric = std::to_string(t.joints) + " joints: time per joint-tick";
    j.figure = t.min_ns / dn;
    j.unit = "ns";
    j.limit = bound.per_joint_ns;
    j.limit_text = "FLOP bound per joint";
    j.ratio = ratio(j.figure, j.limit);
    j.target = "linear in joints";
    j.note = fmt(bound.flops.arithmetic() / (t.min_ns / dn)) + " GFLOP/s achieved (median " +
             fmt(t.median_ns / dn) + " ns)";
    run.add(j);
  }
  Row l;
  l.id = "compute_linearity";
  l.group = cg;
  l.metric = "per-joint cost at 44 joints / at 2 joints";
  l.figure = (timings[2].min_ns / 44.0) / (timings[0].min_ns / 2.0);
  l.unit = "";
  l.limit = 1.0;
  l.limit_text = "linear";
  l.ratio = l.figure;
  l.target = "≈ 1 (linear in joints)";
  run.add(l);
  return timings;
}

/// An arm of `joints` joints on `bus` ("sim" or "fake"), every other option the default.
ArmOptions arm_options(int joints, const char* bus) {
  ArmOptions o;
  o.joints = joints;
  o.bus = bus;
  return o;
}

/// Rows network_tick_11j and loop_rest_11j: the 11 networks alone (Drnn::forward then learn on
/// precomputed inputs) against the FLOP bound, and what the rest of the whole tick costs beside
/// the room 1.5× the bound leaves it. The bound charges the networks' arithmetic and sigmoids
/// only, so these two rows say how far item 4's goal is from the networks' own cost.
void network_rows(Run& run, Compute& c, const FlopBound& bound, const control::DrnnConfig& drnn) {
  c.networks11 = time_networks(drnn, 11, run.plan.controller_s);
  Row r;
  r.id = "network_tick_11j";
  r.group = kComputeGroup;
  r.metric = "11 networks alone (Drnn::forward + learn, precomputed inputs): time per tick";
  if (c.networks11.tripped == 0)
    r.figure = c.networks11.min_ns;
  else
    r.not_measured =
        std::to_string(c.networks11.tripped) + " networks tripped: the figure would not be theirs";
  r.unit = "ns";
  r.limit = bound.per_joint_ns * 11.0;
  r.limit_text = "FLOP bound";
  r.ratio = ratio(r.figure, r.limit);
  r.note = "best batch (median " + fmt(c.networks11.median_ns) + " ns), " +
           std::to_string(c.networks11.steps) + " steps, " + std::to_string(c.networks11.tripped) +
           " networks tripped, " + std::to_string(c.networks11.allocations) +
           " allocations; the bound also counts the " + fmt(bound.flops.pd) +
           " FLOP of PD per joint";
  run.add(r);
  Row rest;
  rest.id = "loop_rest_11j";
  rest.group = kComputeGroup;
  rest.metric =
      "the whole tick less the networks (PD, supervisor, trajectory, reference, telemetry, HAL)";
  rest.unit = "ns";
  if (!c.st11.error.empty())
    rest.not_measured = c.st11.error;
  else if (!r.figure)
    rest.not_measured = "no figure for network_tick_11j";
  else
    rest.figure = c.st11.ns_per_tick - c.networks11.min_ns;
  rest.limit = 1.5 * bound.per_joint_ns * 11.0 - c.networks11.min_ns;
  rest.limit_text = "what 1.5 × FLOP bound leaves beside the networks";
  rest.ratio = ratio(rest.figure, rest.limit);
  rest.target = "≤ 1 for item 4";
  rest.note = "loop_tick_11j_bound less network_tick_11j; per joint " +
              fmt(rest.figure.value_or(0.0) / 11.0) + " ns against " + fmt(*rest.limit / 11.0) +
              " ns";
  run.add(rest);
}

/// Table "Compute per tick", second part: the whole ControlLoop::tick stepped on this thread (HAL
/// read, supervisor, trajectory sample, controller, limits, HAL write, telemetry push), with the
/// allocation counter running, beside Controller::step alone.
void loop_tick_rows(Run& run, Compute& c, const FlopBound& bound) {
  run.progress("ControlLoop::tick stepped (time, allocations)");
  c.st2 = step_arm(arm_options(2, "sim"), run.plan.stepped_ticks);
  c.st11 = step_arm(arm_options(11, "fake"), run.plan.stepped_ticks);
  const SteppedResult st12 = step_arm(arm_options(2, "fake"), run.plan.stepped_ticks);
  auto loop_row = [&](const char* id, const char* what, const SteppedResult& s, double ctl_ns,
                      const char* ctl_text, const std::string& target, const std::string& note) {
    Row r;
    r.id = id;
    r.group = kComputeGroup;
    r.metric = what;
    r.unit = "ns";
    if (!s.error.empty())
      r.not_measured = s.error;
    else
      r.figure = s.ns_per_tick;
    r.limit = ctl_ns;
    r.limit_text = ctl_text;
    r.ratio = ratio(r.figure, r.limit);
    r.target = target;
    r.note = note + "; best of " + std::to_string(s.ticks / 500) + " batches (median " +
             fmt(s.median_ns) + " ns), final state " + s.final_state;
    run.add(r);
  };
  loop_row("loop_tick_2j_fake", "whole ControlLoop::tick, 2 joints, fake HAL", st12,
           c.timings[0].min_ns, "Controller::step alone", "",
           "supervisor + trajectory + telemetry overhead over the controller");
  loop_row("loop_tick_11j_fake", "whole ControlLoop::tick, 11 joints, fake HAL", c.st11,
           c.timings[1].min_ns, "Controller::step alone", "< 2000 ns",
           "the fake HAL costs ~nothing: this is the daemon's own tick");
  loop_row("loop_tick_2j_sim", "whole ControlLoop::tick, 2 joints, sim backend", c.st2,
           c.timings[0].min_ns, "Controller::step alone", "",
           "includes the simulated plant (Table 1 arm, 10 RK4 substeps) inside HAL write");
  // The whole 11-joint tick against 1.5x the FLOP bound measured in this run: the cost target of
  // the whole arm.
  loop_row("loop_tick_11j_bound", "whole ControlLoop::tick, 11 joints, fake HAL", c.st11,
           1.5 * bound.per_joint_ns * 11.0, "1.5 × FLOP bound", "≤ 1.5× the FLOP bound",
           "the row loop_tick_11j_fake against 1.5 × 11 × bound_per_joint");
  // The second shipped config, the whole arm, as trocard runs it (with its models).
  run.progress("ControlLoop::tick of the whole-arm config (fake HAL, sim backend)");
  c.arm_fake = step_arm(arm_options(8, "fake-arm"), run.plan.stepped_ticks);
  c.arm_sim = step_arm(arm_options(8, "sim-arm"),
                       std::max<std::uint64_t>(500, run.plan.stepped_ticks / 10));
  loop_row("loop_tick_arm_fake",
           "whole ControlLoop::tick, trocard-sim-arm.yaml (8 joints, shaping on 10–11), fake HAL",
           c.arm_fake, 1.5 * bound.per_joint_ns * 8.0, "1.5 × FLOP bound (8 joints)",
           "≤ 1.5× the FLOP bound",
           "the daemon's own tick on the whole arm: the link-side model (8-dof RNEA at t, t ± T) "
           "of deflection shaping included");
  loop_row("loop_tick_arm_sim", "whole ControlLoop::tick, trocard-sim-arm.yaml, sim backend",
           c.arm_sim, c.arm_fake.ns_per_tick, "the same tick on the fake HAL", "",
           "includes the 11-body plant (8 driven, 3 passive on brakes, 2 rotors; 10 RK4 "
           "substeps) inside HAL write");
}

/// Table "Compute per tick": controller_step_rows() then loop_tick_rows().
Compute compute_table(Run& run, const control::JointControllerConfig& joint,
                      const FlopBound& bound) {
  Compute c;
  c.timings = controller_step_rows(run, joint, bound);
  loop_tick_rows(run, c, bound);
  network_rows(run, c, bound, joint.drnn);
  return c;
}

/// The group of the memory table's rows.
constexpr const char* kMemoryGroup = "Memory and allocations";

/// Row rss_trocard_2j: trocard's peak RSS on its own shipped config with DDS turned off.
void trocard_rss_row(Run& run) {
  Row r;
  r.id = "rss_trocard_2j";
  r.group = kMemoryGroup;
  r.metric = "peak RSS of trocard, 2 joints (sim backend, DDS off)";
  r.unit = "MiB";
  r.target = "< 32 MiB (at 11 joints)";
  if (!run.have_trocard) {
    r.not_measured = "no trocard at " + run.trocard_path;
  } else {
    // trocard's own shipped config (the binary may be older or newer than this tool's sources).
    std::string yaml = run_process({run.trocard_path, "--print-default-config"}, 10.0).out;
    const auto p = yaml.find("dds:\n  enabled: true");
    if (p != std::string::npos) yaml.replace(p, 20, "dds:\n  enabled: false");
    const auto a = yaml.find("arm_id: arm0");
    if (a != std::string::npos) yaml.replace(a, 12, "arm_id: perfrss");
    const std::string cfg = run.tmp + "/trocard-perf.yaml";
    std::ofstream(cfg) << yaml;
    const Finished f = run_process({run.trocard_path, "--config", cfg, "--log-level", "warn",
                                    "--duration", std::to_string(run.plan.rss_s)},
                                   run.plan.rss_s + 20.0, run.tmp + "/trocard-rss.log");
    if (f.exit_code != 0) {
      r.not_measured = "trocard exited " + std::to_string(f.exit_code) + " (log " + run.tmp +
                       "/trocard-rss.log)";
      run.keep_logs = true;
    } else {
      r.figure = static_cast<double>(f.maxrss_kib) / 1024.0;
      r.note = run.trocard_path + " --duration " + fmt(run.plan.rss_s) +
               " s, arm disabled (nothing enables it without DDS); shipped config, mlockall "
               "in effect (every mapped page resident)";
    }
  }
  run.add(r);
}

/// trocard as shipped, with DDS: its smaps while idle and its peak RSS (the row's figure).
struct DdsTrocard {
  MemorySplit split;
  std::optional<double> rss_mib;
};

/// Row rss_trocard_2j_dds: trocard as shipped (DDS on, loopback only), idle, its smaps sampled
/// while it runs.
DdsTrocard trocard_dds_rss_row(Run& run) {
  DdsTrocard out;
  Row r;
  r.id = "rss_trocard_2j_dds";
  r.group = kMemoryGroup;
  r.metric = "peak RSS of trocard, 2 joints (sim backend, DDS on)";
  r.unit = "MiB";
  r.target = "< 32 MiB (at 11 joints)";
  const std::string uri = loopback_cyclone_uri();
  if (!run.have_trocard) {
    r.not_measured = "no trocard at " + run.trocard_path;
  } else if (uri.empty()) {
    r.not_measured = "no loopback Cyclone config (tools/config/cyclonedds-loopback.xml) found";
  } else {
    const double seconds = std::max(1.5, run.plan.rss_s + 1.0);
    const int domain = run.dds_bench_domain + 2;
    const Child c =
        spawn({run.trocard_path, "--arm-id", "perfrssdds", "--dds-domain", std::to_string(domain),
               "--dds-config", uri.substr(7), "--log-level", "warn", "--duration", fmt(seconds)},
              run.tmp + "/trocard-rss-dds.log", {"CYCLONEDDS_URI=" + uri});
    std::this_thread::sleep_for(std::chrono::duration<double>(seconds - 0.5));
    if (c.pid > 0) out.split = read_memory_split(std::to_string(c.pid));
    const Finished f = finish(c, seconds + 20.0);
    if (f.exit_code != 0) {
      r.not_measured = "trocard exited " + std::to_string(f.exit_code) + " (log " + run.tmp +
                       "/trocard-rss-dds.log)";
      run.keep_logs = true;
    } else {
      r.figure = static_cast<double>(f.maxrss_kib) / 1024.0;
      r.note = "shipped config, DDS domain " + std::to_string(domain) + " on " + uri +
               ", idle (disabled, no client), " + fmt(seconds) + " s; smaps " + fmt(seconds - 0.5) +
               " s in: " + std::to_string(out.split.thread_stacks) + " thread stacks";
    }
  }
  out.rss_mib = r.figure;
  run.add(r);
  return out;
}

/// Rows rss_arm_2j and rss_arm_11j: the arm processes' peak RSS.
void arm_rss_rows(Run& run, const WakeUp& wake, const ArmResult& a11, long rss11_kib) {
  const ArmResult& a1 = wake.one.front();
  Row r;
  r.id = "rss_arm_2j";
  r.group = kMemoryGroup;
  r.metric = "peak RSS of an arm process, 2 joints tracking (sim backend)";
  r.unit = "MiB";
  if (!a1.error.empty())
    r.not_measured = a1.error;
  else
    r.figure = static_cast<double>(wake.rss_one.front()) / 1024.0;
  r.note =
      "trocar-perf arm: the daemon's ControlLoop and HAL without the DDS bridge; same RT "
      "settings and thread stack size as trocard (mlockall, rt.heap_prefault_bytes)";
  run.add(r);
  Row q;
  q.id = "rss_arm_11j";
  q.group = kMemoryGroup;
  q.metric = "peak RSS of an arm process, 11 joints tracking (fake HAL)";
  q.unit = "MiB";
  q.target = "< 32 MiB";
  if (!a11.error.empty())
    q.not_measured = a11.error;
  else
    q.figure = static_cast<double>(rss11_kib) / 1024.0;
  q.note = "the sim plant tracks at most 8 joints (4–6 are passive): 11 joints run on a fake HAL";
  run.add(q);
}

/// Rows allocs_tick_* and allocs_controller_44j: heap allocations of the stepped ticks and of the
/// 44-joint controller step (every one must be 0).
void stepped_allocation_rows(Run& run, const Compute& c) {
  auto alloc_row = [&](const std::string& id, const std::string& what, std::optional<double> v,
                       const std::string& err, const std::string& note) {
    Row r;
    r.id = id;
    r.group = kMemoryGroup;
    r.metric = what;
    r.unit = "per tick";
    r.target = "0 (must)";
    if (!err.empty())
      r.not_measured = err;
    else
      r.figure = v;
    r.note = note;
    run.add(r);
  };
  auto per_tick = [](const SteppedResult& s) {
    return s.ticks == 0 ? 0.0 : static_cast<double>(s.allocations) / static_cast<double>(s.ticks);
  };
  alloc_row("allocs_tick_2j", "allocations per ControlLoop::tick, stepped, 2 joints, sim",
            per_tick(c.st2), c.st2.error,
            std::to_string(c.st2.ticks) + " ticks tracking, ScopedAllocationCounter");
  alloc_row("allocs_tick_11j", "allocations per ControlLoop::tick, stepped, 11 joints, fake HAL",
            per_tick(c.st11), c.st11.error, std::to_string(c.st11.ticks) + " ticks tracking");
  alloc_row(
      "allocs_tick_arm", "allocations per ControlLoop::tick, stepped, whole-arm config, fake HAL",
      per_tick(c.arm_fake), c.arm_fake.error,
      std::to_string(c.arm_fake.ticks) + " ticks tracking, deflection shaping's models included");
  alloc_row("allocs_controller_44j", "allocations per Controller::step, 44 joints",
            static_cast<double>(c.timings[2].allocations) / static_cast<double>(c.timings[2].steps),
            "", std::to_string(c.timings[2].steps) + " steps");
  alloc_row("allocs_networks_11j", "allocations per forward + learn of 11 networks",
            static_cast<double>(c.networks11.allocations) /
                static_cast<double>(std::max<std::uint64_t>(1, c.networks11.steps)),
            "", std::to_string(c.networks11.steps) + " steps (row network_tick_11j)");
}

/// Rows allocs_*: heap allocations per tick of the arm processes, the stepped ticks and the
/// 44-joint controller step (every one must be 0).
void allocation_rows(Run& run, const ArmResult& a1, const ArmResult& a11, const Compute& c) {
  auto alloc_row = [&](const std::string& id, const std::string& what, std::optional<double> v,
                       const std::string& err, const std::string& note) {
    Row r;
    r.id = id;
    r.group = kMemoryGroup;
    r.metric = what;
    r.unit = "per tick";
    r.target = "0 (must)";
    if (!err.empty())
      r.not_measured = err;
    else
      r.figure = v;
    r.note = note;
    run.add(r);
  };
  alloc_row("allocs_rt_2j", "allocations per tick, RT thread running (2 joints, sim)",
            a1.allocations_per_tick, a1.error,
            "every heap allocation of the arm process (trocar::test_alloc) over the window; the "
            "service side only drains preallocated rings there");
  alloc_row("allocs_rt_11j", "allocations per tick, RT thread running (11 joints, fake HAL)",
            a11.allocations_per_tick, a11.error, "as above");
  stepped_allocation_rows(run, c);
}

/// KiB to MiB.
double mib(double kib) { return kib / 1024.0; }

/// Table "Memory split: the 11-joint arm process": where its RSS is (smaps while tracking), each
/// part beside what the config asks for, and the RSS at each stage of the start.
void arm_memory_split_table(Run& run, const ArmResult& m, long rss11_kib) {
  const MemorySplit& x = m.split;
  const std::string g =
      "Memory split: the 11-joint arm process (smaps while tracking, mlockall "
      "in effect) beside what the config sizes";
  const std::string why = !m.error.empty() ? "the arm process failed: " + m.error
                          : !x.ok          ? "no smaps from the arm process"
                                           : "";
  auto part = [&](const std::string& id, const std::string& what, double kib,
                  std::optional<double> limit_bytes, const std::string& limit_text,
                  const std::string& note) {
    Row r;
    r.id = id;
    r.group = g;
    r.metric = what;
    r.unit = "MiB";
    if (!why.empty())
      r.not_measured = why;
    else
      r.figure = mib(kib);
    if (limit_bytes) r.limit = *limit_bytes / (1024.0 * 1024.0);
    r.limit_text = limit_text;
    r.ratio = ratio(r.figure, r.limit);
    r.note = note;
    run.add(r);
  };
  const double stacks_cfg = m.thread_stack_bytes * static_cast<double>(x.thread_stacks);
  part("mem11_total", "RSS while tracking (sum of the parts below)", x.rss_kib, std::nullopt, "",
       "RSS at process start " + fmt(mib(m.rss_start_kib)) +
           " MiB, after ControlLoop "
           "construction (every preallocation) " +
           fmt(mib(m.rss_constructed_kib)) +
           " MiB, after the RT thread's setup (mlockall, prefaults) " +
           fmt(mib(m.rss_started_kib)) + " MiB; peak " +
           fmt(static_cast<double>(rss11_kib) / 1024.0) + " MiB");
  part("mem11_preallocated", "large allocations (anonymous mappings)", x.anonymous_kib,
       m.trajectory_bytes + m.telemetry_bytes, "trajectory storage + telemetry ring (config)",
       "trajectory.submission_slots × max_points × 11 joints: " +
           fmt(m.trajectory_bytes / 1048576.0) + " MiB; telemetry_ring × " +
           "sizeof(TelemetryRecord): " + fmt(m.telemetry_bytes / 1048576.0) +
           " MiB; malloc mmaps blocks ≥ 128 KiB made before the RT setup turns that off");
  part("mem11_heap_prefault", "other threads' malloc arenas (the RT thread's heap prefault)",
       x.arenas_kib, m.heap_prefault_bytes, "rt.heap_prefault_bytes",
       "the RT thread's first malloc (the prefault) opens its own arena; it allocates nothing "
       "after start");
  part("mem11_thread_stacks", "thread stacks", x.thread_stacks_kib, stacks_cfg,
       std::to_string(x.thread_stacks) + " × " + fmt(m.thread_stack_bytes / 1024.0) +
           " KiB (rt::thread_stack_bytes)",
       "mlockall makes a whole stack resident; runtime::Service sets the size before any thread "
       "starts (glibc's default is 8 MiB each)");
  part("mem11_code", "code and data of the executable and its libraries (file mappings)",
       x.binary_kib + x.libraries_kib, std::nullopt, "",
       "executable " + fmt(mib(x.binary_kib)) + " MiB, libraries " + fmt(mib(x.libraries_kib)) +
           " MiB: mlockall faults in every page of every mapped library");
  part("mem11_small_heap", "main heap and stack, vdso ([heap], [stack], other)",
       x.main_heap_kib + x.main_stack_kib + x.other_kib, std::nullopt, "",
       "[heap] " + fmt(mib(x.main_heap_kib)) +
           " MiB (controller, config, small buffers), "
           "[stack] " +
           fmt(mib(x.main_stack_kib)) + " MiB");
}

/// Table "Memory split: trocard with DDS": what DDS adds, from the same kind of split, and the
/// 11-joint estimate (the DDS trocard at 2 joints plus the growth the arm processes measured from
/// 2 to 11 joints).
void dds_memory_split_table(Run& run, const DdsTrocard& dds, const ArmResult& m11,
                            const ArmResult& m2) {
  const MemorySplit& dds_split = dds.split;
  const std::string dg = "Memory split: trocard with DDS (2 joints, idle), smaps";
  auto dpart = [&](const std::string& id, const std::string& what, double kib,
                   const std::string& note) {
    Row r;
    r.id = id;
    r.group = dg;
    r.metric = what;
    r.unit = "MiB";
    if (!dds_split.ok)
      r.not_measured = "no smaps of a DDS trocard (see rss_trocard_2j_dds)";
    else
      r.figure = mib(kib);
    r.note = note;
    run.add(r);
  };
  dpart("memdds_total", "RSS (sum of the parts)", dds_split.rss_kib, "");
  dpart("memdds_code", "code and data of trocard and its libraries (incl. libddsc)",
        dds_split.binary_kib + dds_split.libraries_kib, "");
  dpart("memdds_thread_stacks", "thread stacks", dds_split.thread_stacks_kib,
        std::to_string(dds_split.thread_stacks) +
            " threads (RT + Cyclone's gc, dq.builtins, "
            "dq.user, tev, recv, recvUC …)");
  dpart("memdds_anonymous", "large allocations and arenas (preallocations, Cyclone buffers)",
        dds_split.anonymous_kib + dds_split.arenas_kib,
        "arenas " + fmt(mib(dds_split.arenas_kib)) + " MiB");
  dpart("memdds_small_heap", "main heap and stack, vdso",
        dds_split.main_heap_kib + dds_split.main_stack_kib + dds_split.other_kib, "");
  Row e;
  e.id = "rss_trocard_11j_dds_estimate";
  e.group = dg;
  e.metric = "trocard with DDS at 11 joints (estimate, not a measurement)";
  e.unit = "MiB";
  e.target = "< 32 MiB";
  if (!dds.rss_mib || !m11.error.empty() || !m2.error.empty()) {
    e.not_measured = "needs rss_trocard_2j_dds and both arm runs";
  } else {
    e.figure = *dds.rss_mib + (m11.trajectory_bytes - m2.trajectory_bytes +
                               m11.split.main_heap_kib * 1024.0 - m2.split.main_heap_kib * 1024.0) /
                                  1048576.0;
    e.note =
        "trocard + DDS at 2 joints, plus the trajectory storage and main-heap growth from "
        "2 to 11 joints measured in the arm processes (no 11-joint plant runs in trocard)";
  }
  run.add(e);
}

/// Table "Memory and allocations" and the two memory-split tables after it: trocard's RSS without
/// and with DDS, the arm processes' RSS (an 11-joint one is run here), allocations per tick.
void memory_tables(Run& run, const WakeUp& wake, const Compute& compute) {
  run.progress("memory: trocard, an 11-joint arm process");
  trocard_rss_row(run);
  const DdsTrocard dds = trocard_dds_rss_row(run);
  std::vector<long> rss11;
  const std::vector<ArmResult> a11 = run_arms(
      run.self, run.tmp, 1, "fake", 11, std::max(0.5, run.plan.rss_s), run.plan, wake.fifo, rss11);
  arm_rss_rows(run, wake, a11.front(), rss11.front());
  allocation_rows(run, wake.one.front(), a11.front(), compute);
  arm_memory_split_table(run, a11.front(), rss11.front());
  dds_memory_split_table(run, dds, a11.front(), wake.one.front());
}

/// Table "Offline paper benchmark": trocar-bench paper's simulated seconds per wall second.
void paper_table(Run& run) {
  run.progress("trocar-bench paper");
  Row r;
  r.id = "paper_realtime_factor";
  r.group = "Offline paper benchmark";
  r.metric = "trocar-bench paper: simulated seconds per wall second";
  r.unit = "× real time";
  r.target = "≥ 100×";
  const double duration = run.plan.short_mode ? 4.0 : 12.0;
  std::vector<std::string> cmd = {run.bench_path, "paper", "--json", "--duration", fmt(duration)};
  if (run.plan.short_mode) {
    for (const char* a : {"--reference", "square", "--strategy", "adaptive"}) cmd.emplace_back(a);
  }
  if (!run.have_bench) {
    r.not_measured = "no trocar-bench at " + run.bench_path;
  } else {
    const Finished f = run_process(cmd, 600.0, run.tmp + "/paper.log");
    std::set<std::string> scenarios;
    const std::regex re(
        R"re("reference": "([a-z]+)", "variant": "([a-z]+)", "strategy": "([a-z_]+)")re");
    for (std::sregex_iterator it(f.out.begin(), f.out.end(), re), end; it != end; ++it) {
      scenarios.insert((*it)[1].str() + "/" + (*it)[2].str() + "/" + (*it)[3].str());
    }
    if (f.exit_code != 0 || scenarios.empty()) {
      r.not_measured = "trocar-bench paper exited " + std::to_string(f.exit_code) + " with " +
                       std::to_string(scenarios.size()) + " scenarios (log " + run.tmp +
                       "/paper.log)";
      run.keep_logs = true;
    } else {
      const double sim_s = duration * static_cast<double>(scenarios.size());
      r.figure = sim_s / f.wall_s;
      r.limit_text = "—";
      std::string c = "trocar-bench";
      for (std::size_t i = 1; i < cmd.size(); ++i) c += " " + cmd[i];
      r.note = "`" + c + "`: " + std::to_string(scenarios.size()) + " scenarios × " +
               fmt(duration) + " s = " + fmt(sim_s) + " simulated s in " + fmt(f.wall_s) +
               " s wall (" + fmt(sim_s / std::max(f.cpu_s, 1e-9)) +
               " simulated s per CPU s; its own --jobs default)";
    }
  }
  run.add(r);
}

/// trocar-dds-bench (tools/trocarctl) with its own trocard on the sim config, every participant
/// on the loopback config `uri`. `db_cmd` gets its command line (empty when it did not run).
DdsBench run_dds_bench(Run& run, const std::string& uri, std::string& db_cmd) {
  DdsBench db;
  if (!run.have_dds_bench) {
    db.error = "no trocar-dds-bench at " + run.dds_bench_path;
  } else if (!run.have_trocard || trocard_dds_support(run.trocard_path) != "yes") {
    db.error = "no trocard with a DDS interface at " + run.trocard_path;
  } else if (uri.empty()) {
    db.error = "no loopback Cyclone config (tools/config/cyclonedds-loopback.xml) found";
  } else {
    const Plan& plan = run.plan;
    const std::vector<std::string> cmd = {run.dds_bench_path,
                                          "--trocard",
                                          run.trocard_path,
                                          "--domain",
                                          std::to_string(run.dds_bench_domain),
                                          "--dds-config",
                                          uri.substr(7),
                                          "--trajectories",
                                          std::to_string(plan.dds_trajectories),
                                          "--telemetry-s",
                                          fmt(plan.dds_telemetry_s),
                                          "--ddsperf-s",
                                          fmt(plan.dds_ddsperf_s),
                                          "--work-dir",
                                          run.tmp + "/dds-bench"};
    db_cmd = "trocar-dds-bench";
    for (std::size_t i = 1; i < cmd.size(); ++i) db_cmd += " " + cmd[i];
    // Worst case: 20 s discovery, 5 s per write, the windows, 15 s stop.
    const double timeout =
        60.0 + plan.dds_trajectories * 1.0 + plan.dds_telemetry_s + plan.dds_ddsperf_s;
    const Finished f =
        run_process(cmd, timeout, run.tmp + "/dds-bench.log", {"CYCLONEDDS_URI=" + uri});
    db = parse_dds_bench(f.out);
    if (f.exit_code != 0) {
      db.ok = false;
      db.error = "trocar-dds-bench exited " + std::to_string(f.exit_code) +
                 (f.timed_out ? " (killed after its deadline)" : "") + " (logs " + run.tmp +
                 "/dds-bench.log, " + run.tmp + "/dds-bench/)";
      run.keep_logs = true;
    }
  }
  return db;
}

/// Table "DDS (loopback)": the ddsperf ping-pong (the limit), then trocar-dds-bench right after
/// it: trajectory write → tick, telemetry throughput and loss. `period_s`: the daemon's period.
void dds_table(Run& run, double period_s) {
  const std::string uri = loopback_cyclone_uri();
  run.progress("ddsperf ping-pong");
  const DdsPerf dp = run_ddsperf(uri, run.dds_domain, run.plan.ddsperf_s);
  run.progress("trocar-dds-bench (trajectory write → tick, telemetry at 1 kHz)");
  std::string db_cmd;
  const DdsBench db = run_dds_bench(run, uri, db_cmd);
  const std::string g = "DDS (loopback)";
  const double period_us = period_s * 1e6;
  Row p;
  p.id = "ddsperf_rtt";
  p.group = g;
  p.metric = "ddsperf ping-pong round trip, median (the DDS limit)";
  p.unit = "µs";
  if (!dp.ok)
    p.not_measured = dp.error;
  else
    p.figure = dp.median_rtt_us;
  p.note = "p99 " + fmt(dp.p99_rtt_us) + " µs, mean " + fmt(dp.mean_rtt_us) + " µs, " +
           std::to_string(dp.samples) + " round trips, domain " + std::to_string(run.dds_domain) +
           ", " + (uri.empty() ? std::string("default Cyclone config") : uri) +
           (db.ok ? "; trocar-dds-bench's own ddsperf beside its daemon: " +
                        fmt(db.ddsperf_rtt_median_us) + " µs"
                  : "");
  run.add(p);
  // One period (the tick that can use it) plus one DDS round trip = 2 × ddsperf's one-way
  // median: the issue's goal (1.01 ms at 1 kHz).
  auto dds_row = [&](const std::string& id, const std::string& what, const std::string& unit) {
    Row r;
    r.id = id;
    r.group = g;
    r.metric = what;
    r.unit = unit;
    if (!db.ok) r.not_measured = db.error;
    return r;
  };
  Row t =
      dds_row("dds_trajectory_to_tick", "trajectory write → first tick that uses it, median", "µs");
  if (db.ok) t.figure = db.write_to_tick_median_us;
  if (dp.ok) {
    t.limit = period_us + dp.median_rtt_us;
    t.limit_text = "one period + 2× ddsperf one-way median (= one round trip)";
  }
  t.ratio = ratio(t.figure, t.limit);
  t.target = "≤ one period + 2× ddsperf one-way median";
  t.note = std::to_string(db.writes) + " writes of a 1-point JointTrajectory (client " +
           "CLOCK_REALTIME at dds_write → the stamp of the tick reported 'running since'); `" +
           db_cmd + "`";
  run.add(t);
  Row t99 = dds_row("dds_trajectory_to_tick_p99", "trajectory write → first tick that uses it, p99",
                    "µs");
  if (db.ok) t99.figure = db.write_to_tick_p99_us;
  if (dp.ok) {
    t99.limit = period_us + dp.p99_rtt_us;
    t99.limit_text = "one period + ddsperf round trip p99";
  }
  t99.ratio = ratio(t99.figure, t99.limit);
  t99.note = "the tail is the service thread's and the RT loop's wake-up latency on this host";
  run.add(t99);
  Row th = dds_row("dds_telemetry_throughput", "telemetry throughput per arm (best-effort reader)",
                   "records/s");
  if (db.ok) th.figure = db.best_received / db.telemetry_s;
  th.limit = 1.0 / period_s;
  th.limit_text = "one record per tick (1 kHz, telemetry_decimation 1)";
  th.ratio = ratio(th.figure, th.limit);
  th.note = db.ok ? fmt(db.best_received, 6) + " JointTelemetry samples in " + fmt(db.telemetry_s) +
                        " s; daemon ring dropped " + fmt(db.ring_dropped) + ", overruns " +
                        fmt(db.overruns)
                  : "";
  run.add(th);
  Row l = dds_row("dds_telemetry_loss", "telemetry loss at 1 kHz, best-effort reader", "%");
  if (db.ok && db.best_expected > 0) l.figure = 100.0 * db.best_lost / db.best_expected;
  l.target = "0";
  l.note = db.ok ? fmt(db.best_lost) + " of " + fmt(db.best_expected, 6) +
                       " expected (gaps in the tick numbers)"
                 : "";
  run.add(l);
  Row lr = dds_row("dds_telemetry_loss_reliable",
                   "telemetry loss at 1 kHz, reliable recorder (--dds-reliable-telemetry)", "%");
  if (db.ok && db.reliable_expected > 0) {
    lr.figure = 100.0 * db.reliable_lost / db.reliable_expected;
  }
  lr.target = "0";
  lr.note =
      db.ok ? fmt(db.reliable_lost) + " of " + fmt(db.reliable_expected, 6) + " expected" : "";
  run.add(lr);
}

/// Table "CAN (CiA 402 over SocketCAN)": the real daemon on the canopen backend against
/// trocar-sim-drive on a kernel vcan, with candump beside it (hil_daemon_test's tracking case,
/// which prints the wire figures as "HIL ..." lines). Natively where vcan0 exists, else through
/// the qemu HIL runner (tests/hil/run-in-qemu.sh); not in short mode.
void can_table(Run& run) {
  run.progress("CAN: the daemon over vcan (tracking case of hil_daemon_test)");
  const CanRun can = run.plan.short_mode ? CanRun{false,
                                                  "short mode: the vcan run takes ~20 s "
                                                  "(qemu boot and 8 s of tracking); a full "
                                                  "run measures it",
                                                  "",
                                                  {}}
                                         : run_can_probe(run.bin_dir, run.tmp);
  if (!can.ok && !can.log.empty()) run.keep_logs = true;
  const std::string g = "CAN (CiA 402 over SocketCAN)";
  const std::string why = can.ok ? "" : can.error;
  const double period_us = can.period_ms * 1e3;
  const auto row = [&](const char* id, const char* metric, const char* unit) {
    Row r;
    r.id = id;
    r.group = g;
    r.metric = metric;
    r.unit = unit;
    r.not_measured = why;
    return r;
  };
  Row s = row("can_sync_tpdo_rpdo", "SYNC → both drives' TPDO1 on the wire, median", "µs");
  Row t = row("can_tpdo_rpdo", "last TPDO1 → the master's next RPDO, median", "µs");
  if (can.ok) {
    s.figure = can.sync_to_tpdo_median_us;
    s.limit = period_us;
    s.limit_text = "one control period (" + fmt(can.period_ms) + " ms, " + can.where + ")";
    s.ratio = *s.figure / period_us;
    s.note = "p99 " + fmt(can.sync_to_tpdo_p99_us) + " µs; 2 drives, classic CAN";
    t.figure = can.tpdo_to_rpdo_median_us;
    t.limit = period_us;
    t.limit_text = s.limit_text;
    t.ratio = *t.figure / period_us;
    t.note = "p99 " + fmt(can.tpdo_to_rpdo_p99_us) +
             " µs: the master reads at its next tick, computes, writes RPDO then SYNC";
  }
  run.add(s);
  run.add(t);
  Row f = row("can_frames_per_cycle", "frames per cycle on the wire (2 joints)", "frames");
  Row lc = row("can_bus_load_classic", "bus load on the wire, classic CAN (2 joints)", "%");
  if (can.ok) {
    // Worst-case classic frame with 8 data bytes: 111 bits + ⌊(34 + 64 − 1)/4⌋ = 24 stuff bits.
    const double bits_per_cycle = can.bit_rate * can.period_ms * 1e-3;
    f.figure = can.frames_per_cycle;
    f.limit = bits_per_cycle / 135.0;
    f.limit_text = "worst-case 8-byte frames (135 bit) that fit one " + fmt(can.period_ms) +
                   " ms period at " + fmt(can.bit_rate * 1e-6) + " Mbit/s";
    f.ratio = *f.figure / *f.limit;
    lc.figure = can.measured_load_pct;
    lc.limit = 100.0;
    lc.limit_text = "the bit rate (" + fmt(can.bit_rate * 1e-6) + " Mbit/s)";
    lc.ratio = *lc.figure / 100.0;
    lc.target = "≤ 80 % (configs above are refused)";
    lc.note = "computed worst case at 1 kHz: 2 joints " + fmt(can.classic_2j_1khz_pct) +
              " %, 11 joints " + fmt(can.classic_11j_1khz_pct) + " %";
  }
  run.add(f);
  run.add(lc);
  Row lf = row("can_bus_load_fd", "bus load, CAN FD (same frames, BRS), computed", "%");
  if (can.ok) {
    lf.figure = can.fd_2j_1khz_5m_pct;
    lf.limit = 100.0;
    lf.limit_text = "nominal 1 Mbit/s, data 5 Mbit/s, 2 joints at 1 kHz";
    lf.ratio = *lf.figure / 100.0;
    lf.note = "11 joints at 1 kHz: " + fmt(can.fd_11j_1khz_5m_pct) +
              " % (arbitration at the nominal rate dominates; needs several joints per frame)";
  }
  run.add(lf);
}

/// Every table, in the order printed.
void all_tables(Run& run) {
  if (run.plan.compute_only) {
    // The FLOP bound and every tick timed against it, in the same run: what a change to the
    // tick's cost is measured with (seconds, no child processes, no DDS).
    const app::DaemonConfig base = make_config(ArmOptions{});
    const FlopBound bound = machine_limits_table(run, base.controller.joints.front());
    const Compute compute = compute_table(run, base.controller.joints.front(), bound);
    stepped_allocation_rows(run, compute);
    return;
  }
  const WakeUp wake = wake_up_table(run);
  scale_table(run, wake);
  const app::DaemonConfig base = make_config(ArmOptions{});
  const control::JointControllerConfig& joint = base.controller.joints.front();
  const FlopBound bound = machine_limits_table(run, joint);
  const Compute compute = compute_table(run, joint, bound);
  memory_tables(run, wake, compute);
  paper_table(run);
  dds_table(run, base.period_s);
  can_table(run);
}

/// What the report prints about the run before any table: the command, date, machine, load.
RunInfo start_info(int argc, char** argv, bool short_mode) {
  RunInfo info;
  info.short_mode = short_mode;
  for (int i = 0; i < argc; ++i) {
    info.command += (i == 0 ? std::string("trocar-perf") : " " + std::string(argv[i]));
  }
  info.date_utc = utc_now();
  info.machine = machine_description();
  info.load_before = load_average();
  return info;
}

/// This executable, and each program the tables run: the path given, else BIN_DIR/<name>, and
/// whether it is there. `trocarctl_path` is located too, though no table runs it yet.
void locate_programs(Run& run, std::string& trocarctl_path) {
  run.self = std::filesystem::read_symlink("/proc/self/exe").string();
  if (run.bin_dir.empty()) run.bin_dir = self_dir();
  auto locate = [&](std::string& path, const char* name) {
    if (path.empty()) path = run.bin_dir + "/" + name;
    return access(path.c_str(), X_OK) == 0;
  };
  run.have_trocard = locate(run.trocard_path, "trocard");
  run.have_bench = locate(run.bench_path, "trocar-bench");
  const bool have_trocarctl = locate(trocarctl_path, "trocarctl");
  run.have_dds_bench = locate(run.dds_bench_path, "trocar-dds-bench");
  (void)have_trocarctl;
}

/// After the tables: the load and wall time, the temporary directory removed (or kept, when a
/// child failed or --keep-logs), the report printed (Markdown or --json; --json-out also).
void finish_report(const Run& run, RunInfo& info, bool json, const std::string& json_out) {
  info.load_after = load_average();
  info.wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - run.t_start).count();
  if (run.keep_logs) {
    std::cerr << "trocar-perf: logs kept in " << run.tmp << "\n";
  } else {
    std::error_code ec;
    std::filesystem::remove_all(run.tmp, ec);  // this run's own temporary directory only
  }
  if (!json_out.empty()) {
    std::ofstream o(json_out);
    print_json(o, info, run.rows);
  }
  if (json)
    print_json(std::cout, info, run.rows);
  else
    print_markdown(std::cout, info, run.rows);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "trocar-perf: trocard's performance beside this machine's limits, measured in the same run"};
  Run run;
  Plan& plan = run.plan;
  bool short_mode = false, json = false;
  std::string trocarctl_path, json_out;
  app.add_flag("--short", short_mode,
               "a few seconds in all (CI keeps the tool working; rough figures)");
  app.add_flag("--compute", plan.compute_only,
               "only the machine limits and the compute per tick (the FLOP bound and every tick "
               "timed against it, stepped allocations): seconds, no child processes");
  app.add_flag("--json", json, "print JSON instead of the Markdown table");
  app.add_option("--json-out", json_out, "also write the JSON to FILE");
  app.add_option("--priority", plan.priority, "SCHED_FIFO priority of the RT loop and cyclictest")
      ->check(CLI::Range(1, 99));
  app.add_option("--max-arms", plan.max_arms, "scale rows: 1 to N arm processes")
      ->check(CLI::Range(1, 8));
  app.add_option("--bin-dir", run.bin_dir,
                 "where trocard, trocar-bench, trocarctl are (default: beside trocar-perf)");
  app.add_option("--trocard", run.trocard_path, "trocard binary (default: BIN_DIR/trocard)");
  app.add_option("--trocar-bench", run.bench_path,
                 "trocar-bench binary (default: BIN_DIR/trocar-bench)");
  app.add_option("--trocarctl", trocarctl_path, "trocarctl binary (default: BIN_DIR/trocarctl)");
  app.add_option("--ddsperf-domain", run.dds_domain, "DDS domain of the ddsperf ping-pong")
      ->check(CLI::Range(0, trocar::dds::kMaxDomainId));
  app.add_option("--trocar-dds-bench", run.dds_bench_path,
                 "trocar-dds-bench binary (default: BIN_DIR/trocar-dds-bench)");
  app.add_option("--dds-bench-domain", run.dds_bench_domain,
                 "DDS domain of trocar-dds-bench's daemon (its ddsperf uses the next one; the "
                 "trocard memory probe the one after)")
      // It and the two domains after it must all be valid ids.
      ->check(CLI::Range(0, trocar::dds::kMaxDomainId - 2));
  app.add_flag("--keep-logs", run.keep_logs, "keep the children's logs (their path is printed)");

  ArmOptions arm;
  bool no_fifo = false, no_lock = false;
  CLI::App* arm_cmd =
      app.add_subcommand("arm", "internal: one arm process (prints key value lines)");
  arm_cmd->add_option("--arm-id", arm.arm_id);
  arm_cmd->add_option("--bus", arm.bus)
      ->check(CLI::IsMember({"sim", "fake", "sim-arm", "fake-arm"}));
  std::uint64_t stepped_ticks = 0;
  arm_cmd->add_option("--stepped", stepped_ticks,
                      "step ControlLoop::tick this many times on this thread (simulated time, no "
                      "RT thread) and print its time per tick: what a profiler runs");
  arm_cmd->add_option("--joints", arm.joints)
      ->check(CLI::Range(1, static_cast<int>(trocar::tick::kMaxJoints)));
  arm_cmd->add_option("--duration", arm.duration_s)->check(CLI::Range(0.1, 3600.0));
  arm_cmd->add_option("--priority", arm.priority)->check(CLI::Range(1, 99));
  arm_cmd->add_flag("--no-fifo", no_fifo);
  arm_cmd->add_flag("--no-lock-memory", no_lock);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return kUsageError;
  }

  if (arm_cmd->parsed() && stepped_ticks > 0) {
    const SteppedResult r = step_arm(arm, stepped_ticks);
    std::printf("ticks %llu\nns_per_tick %.1f\nmedian_ns %.1f\nallocations %llu\nfinal_state %s\n",
                static_cast<unsigned long long>(r.ticks), r.ns_per_tick, r.median_ns,
                static_cast<unsigned long long>(r.allocations), r.final_state.c_str());
    if (!r.error.empty()) std::printf("error %s\n", r.error.c_str());
    return r.error.empty() ? 0 : 1;
  }
  if (arm_cmd->parsed()) {
    arm.fifo = !no_fifo;
    arm.lock_memory = !no_lock;
    const ArmResult r = run_arm(arm);
    print_arm_result(r);
    return r.error.empty() ? 0 : 1;
  }

  if (short_mode) plan = short_plan(plan);
  run.t_start = std::chrono::steady_clock::now();
  RunInfo info = start_info(argc, argv, plan.short_mode);
  locate_programs(run, trocarctl_path);

  char tmpl[] = "/tmp/trocar-perf.XXXXXX";
  const char* tmp_c = mkdtemp(tmpl);
  if (tmp_c == nullptr) {
    std::cerr << "trocar-perf: cannot create a temporary directory\n";
    return 1;
  }
  run.tmp = tmp_c;

  all_tables(run);
  finish_report(run, info, json, json_out);
  return 0;
}
