// trocarctl: the command-line client of trocard over DDS.
//
// Exit codes: 0 success; 2 usage error (options or input files); 3 no daemon answered within the
// timeout; 4 rejected (reason printed); 5 aborted (reason printed); 1 anything else.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <set>
#include <sstream>
#include <thread>

#include "trocar/ctl/client.hpp"
#include "trocar/ctl/hand_file.hpp"
#include "trocar/ctl/identify.hpp"
#include "trocar/ctl/paper.hpp"
#include "trocar/ctl/recorder.hpp"
#include "trocar/ctl/teleop.hpp"
#include "trocar/ctl/trajectory_file.hpp"
#include "trocar/record/recorder.hpp"
#include "trocar/reference/reference.hpp"
#include "trocar/text/printable.hpp"

namespace {

using namespace trocar;
using namespace trocar::ctl;
using text::printable;

volatile std::sig_atomic_t g_interrupted = 0;
void on_sigint(int) { g_interrupted = 1; }

std::string json_escape(const std::string& s) {
  std::string o;
  for (char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (c == '"' || c == '\\') {
      o += '\\';
      o += ch;
    } else if (c < 0x20) {
      char b[8];
      std::snprintf(b, sizeof b, "\\u%04x", c);
      o += b;
    } else {
      o += ch;
    }
  }
  return o;
}

std::string us(std::int64_t ns) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f", static_cast<double>(ns) / 1000.0);
  return b;
}

// "p50 12.0 p99 45.1 max 60.3" [µs], or "-" without samples.
std::string percentiles_us(const dds::LatencyInfo& l) {
  if (l.count == 0) return "-";
  return "p50 " + us(l.p50_ns) + " p99 " + us(l.p99_ns) + " max " + us(l.max_ns);
}

// "p50/p99/max 12.0/45.1/60.3" [µs], or "-" without samples (the watch line).
std::string percentiles_short_us(const dds::LatencyInfo& l) {
  if (l.count == 0) return "-";
  return us(l.p50_ns) + "/" + us(l.p99_ns) + "/" + us(l.max_ns);
}

void print_status(const dds::ArmState& s, const std::string& arm, bool json) {
  const auto& c = s.counters;
  if (json) {
    std::ostringstream o;
    o << "{\"arm\":\"" << json_escape(arm) << "\",\"state\":\"" << dds::to_string(s.state)
      << "\",\"mode\":\"" << mode_name(s.mode) << "\",\"active_trajectory_id\":\""
      << json_escape(s.active_trajectory_id) << "\",\"stamp_ns\":" << s.stamp_realtime_ns
      << ",\"faults\":[";
    for (std::size_t i = 0; i < s.faults.size(); ++i) {
      o << (i ? "," : "") << "{\"code\":" << s.faults[i].code << ",\"joint\":\""
        << json_escape(s.faults[i].joint) << "\",\"text\":\"" << json_escape(s.faults[i].text)
        << "\"}";
    }
    auto lat = [&](const char* name, const dds::LatencyInfo& l) {
      o << "\"" << name << "\":{\"count\":" << l.count << ",\"p50_ns\":" << l.p50_ns
        << ",\"p99_ns\":" << l.p99_ns << ",\"p999_ns\":" << l.p999_ns << ",\"max_ns\":" << l.max_ns
        << "}";
    };
    o << "],\"timing\":{\"period_ns\":" << s.period_ns << ",";
    lat("wakeup_latency", s.wakeup_latency);
    o << ",";
    lat("compute_time", s.compute_time);
    o << ",\"overruns\":" << s.overruns << ",";
    lat("wakeup_latency_lifetime", s.wakeup_latency_lifetime);
    o << ",";
    lat("compute_time_lifetime", s.compute_time_lifetime);
    o << ",\"window_ns\":" << s.window_ns << "},\"counters\":{\"ticks\":" << c.ticks
      << ",\"trajectories_received\":" << c.trajectories_received
      << ",\"trajectories_rejected\":" << c.trajectories_rejected
      << ",\"trajectories_succeeded\":" << c.trajectories_succeeded
      << ",\"trajectories_aborted\":" << c.trajectories_aborted
      << ",\"commands_received\":" << c.commands_received
      << ",\"commands_rejected\":" << c.commands_rejected
      << ",\"telemetry_dropped\":" << c.telemetry_dropped
      << ",\"liveliness_lost\":" << c.liveliness_lost
      << ",\"samples_malformed\":" << c.samples_malformed
      << ",\"replies_unmatched\":" << c.replies_unmatched
      << ",\"replies_unacknowledged\":" << c.replies_unacknowledged
      << ",\"replies_failed\":" << c.replies_failed << "}}";
    std::cout << o.str() << std::endl;
    return;
  }
  // Ids, joint names and fault texts come from the daemon: escaped, so they cannot forge lines or
  // drive the terminal.
  std::printf("arm %s: %s, mode %s\n", printable(arm).c_str(), dds::to_string(s.state),
              mode_name(s.mode));
  std::printf("active trajectory: %s\n",
              s.active_trajectory_id.empty() ? "-" : printable(s.active_trajectory_id).c_str());
  if (s.faults.empty()) std::printf("faults: none\n");
  for (const auto& f : s.faults) {
    std::printf("fault %u%s%s: %s\n", f.code, f.joint.empty() ? "" : " joint ",
                printable(f.joint).c_str(), printable(f.text).c_str());
  }
  std::printf("loop: period %s us; %llu overruns\n", us(s.period_ns).c_str(),
              static_cast<unsigned long long>(s.overruns));
  if (s.window_ns > 0) {
    std::printf("  last %.1f ms window (%llu ticks): wake-up latency %s us; compute %s us\n",
                static_cast<double>(s.window_ns) / 1e6,
                static_cast<unsigned long long>(s.wakeup_latency.count),
                percentiles_us(s.wakeup_latency).c_str(), percentiles_us(s.compute_time).c_str());
  } else {
    std::printf("  last window: none completed yet\n");
  }
  std::printf("  lifetime (%llu ticks): wake-up latency %s us; compute %s us\n",
              static_cast<unsigned long long>(s.wakeup_latency_lifetime.count),
              percentiles_us(s.wakeup_latency_lifetime).c_str(),
              percentiles_us(s.compute_time_lifetime).c_str());
  std::printf(
      "counters: ticks %llu; trajectories %llu received, %llu rejected, %llu succeeded, "
      "%llu aborted; commands %llu received, %llu rejected; telemetry dropped %llu; "
      "publishers lost %llu; malformed samples dropped %llu; replies %llu unmatched, "
      "%llu unacknowledged, %llu failed\n",
      static_cast<unsigned long long>(c.ticks),
      static_cast<unsigned long long>(c.trajectories_received),
      static_cast<unsigned long long>(c.trajectories_rejected),
      static_cast<unsigned long long>(c.trajectories_succeeded),
      static_cast<unsigned long long>(c.trajectories_aborted),
      static_cast<unsigned long long>(c.commands_received),
      static_cast<unsigned long long>(c.commands_rejected),
      static_cast<unsigned long long>(c.telemetry_dropped),
      static_cast<unsigned long long>(c.liveliness_lost),
      static_cast<unsigned long long>(c.samples_malformed),
      static_cast<unsigned long long>(c.replies_unmatched),
      static_cast<unsigned long long>(c.replies_unacknowledged),
      static_cast<unsigned long long>(c.replies_failed));
}

int exit_for(const dds::Reply& r, const char* what) {
  const std::string reason = printable(r.reason_text);
  switch (r.outcome) {
    case dds::Outcome::kAccepted:
    case dds::Outcome::kSucceeded:
      std::printf("%s: %s%s%s\n", what, dds::to_string(r.outcome), reason.empty() ? "" : ": ",
                  reason.c_str());
      return kExitOk;
    case dds::Outcome::kRejected:
      std::fprintf(stderr, "trocarctl: %s rejected (reason %u): %s\n", what, r.reason_code,
                   reason.c_str());
      return kExitRejected;
    default:
      std::fprintf(stderr, "trocarctl: %s %s (reason %u): %s\n", what, dds::to_string(r.outcome),
                   r.reason_code, reason.c_str());
      return kExitAborted;
  }
}

int run_command(Client& c, dds::CommandKind kind,
                control::ControlMode mode = control::ControlMode::kPd) {
  const dds::Reply r = c.command(kind, mode);
  const int code = exit_for(r, dds::to_string(kind));
  if (code != kExitOk) return code;
  // enable takes effect when the drives report enabled; disable when they are off.
  if (kind == dds::CommandKind::kEnable || kind == dds::CommandKind::kDisable) {
    const bool enable = kind == dds::CommandKind::kEnable;
    auto s = c.wait_status_until(
        [&](const dds::ArmState& a) {
          return enable ? a.state == dds::SupervisorState::kEnabled ||
                              a.state == dds::SupervisorState::kTracking ||
                              a.state == dds::SupervisorState::kFault
                        : a.state == dds::SupervisorState::kDisabled;
        },
        c.options().timeout_s + 5.0);
    if (!s) {
      std::fprintf(stderr, "trocarctl: the arm did not become %s\n",
                   enable ? "enabled" : "disabled");
      return kExitAborted;
    }
    if (s->state == dds::SupervisorState::kFault) {
      std::fprintf(stderr, "trocarctl: enable ended in a fault: %s\n",
                   s->faults.empty() ? "?" : printable(s->faults.front().text).c_str());
      return kExitAborted;
    }
  }
  return kExitOk;
}

std::vector<std::string> parse_joints(const std::string& list) {
  std::vector<std::string> out;
  std::set<std::string> seen;
  std::istringstream in(list);
  std::string j;
  while (std::getline(in, j, ',')) {
    if (j.empty()) {
      throw CtlError(kExitUsage, "--joints: empty joint name in " + text::quoted(list));
    }
    // "j10" is short for "joint_10".
    if (j.size() > 1 && j[0] == 'j' && j.find_first_not_of("0123456789", 1) == std::string::npos) {
      j = "joint_" + j.substr(1);
    }
    if (!seen.insert(j).second) {
      throw CtlError(kExitUsage, "--joints: " + text::quoted(j) + " given twice");
    }
    out.push_back(j);
  }
  if (out.empty()) throw CtlError(kExitUsage, "--joints: no joints");
  return out;
}

// The reference of trocar::reference as a trajectory (like scenario::make_trajectory, with a
// duration instead of whole periods): a 1 s approach, then a point every 5 ms (more for long
// ones, see point_spacing) with the
// reference's position, velocity and acceleration; joint i lags by i/4 of a period.
trajectory::JointTrajectory reference_trajectory(const reference::ReferenceConfig& base,
                                                 double duration,
                                                 const std::vector<std::string>& joints,
                                                 double dt) {
  trajectory::JointTrajectory t;
  t.joint_names = joints;
  const double approach = 1.0, spacing = point_spacing(duration, dt);
  std::vector<reference::Reference> refs;
  for (std::size_t i = 0; i < joints.size(); ++i) {
    reference::ReferenceConfig rc = base;
    rc.duration = duration;
    rc.phase += 0.25 * static_cast<double>(i);
    refs.emplace_back(rc, dt);
  }
  const long steps = std::lround(duration / dt);
  const long every = std::max(1L, std::lround(spacing / dt));
  for (long k = 0; k <= steps; ++k) {
    trajectory::TrajectoryPoint p;
    for (auto& r : refs) {
      const reference::ReferenceSample s = r.next();
      p.positions.push_back(s.position);
      p.velocities.push_back(s.velocity);
      p.accelerations.push_back(s.acceleration);
    }
    if (k % every != 0 && k != steps) continue;
    p.time_from_start = approach + static_cast<double>(k) * dt;
    t.points.push_back(std::move(p));
  }
  return t;
}

int follow(Client& c, const std::string& id, bool wait, double duration_s,
           const char* what = "trajectory") {
  const std::string shown = std::string(what) + " " + printable(id);
  std::optional<dds::Reply> r = c.next_status(id, c.options().timeout_s);
  if (!r) throw CtlError(kExitNoDaemon, "no TrajectoryStatus for " + shown + " within the timeout");
  if (r->outcome != dds::Outcome::kAccepted || !wait) return exit_for(*r, shown.c_str());
  std::printf("%s: accepted\n", shown.c_str());
  std::fflush(stdout);
  const std::int64_t end =
      monotonic_ns() + static_cast<std::int64_t>((duration_s + c.options().timeout_s + 10.0) * 1e9);
  double last_progress = -1;
  for (;;) {
    r = c.next_status(id, 0.5);
    if (r && is_duplicate_refusal(*r)) continue;  // about another sample reusing our id
    if (r && r->outcome != dds::Outcome::kAccepted) return exit_for(*r, shown.c_str());
    if (r && (r->progress - last_progress >= 0.1 || r->reason_code != 0)) {
      std::printf("%s: progress %.0f%%%s%s\n", shown.c_str(), 100.0 * r->progress,
                  r->reason_text.empty() ? "" : ": ", printable(r->reason_text).c_str());
      std::fflush(stdout);
      last_progress = r->progress;
    }
    if (monotonic_ns() > end) {
      throw CtlError(kExitNoDaemon, "no final TrajectoryStatus for " + shown + " in time");
    }
  }
}

int watch(Client& c, double duration_s) {
  std::signal(SIGINT, on_sigint);
  const bool tty = isatty(STDOUT_FILENO) != 0;
  Recorder rec(c);
  (void)c.wait_status(c.options().timeout_s);
  const std::int64_t start = monotonic_ns();
  std::int64_t last_print = 0, last_sample = monotonic_ns();
  std::uint64_t misses_reported = 0;
  bool silent = false;
  while (!g_interrupted) {
    const std::int64_t now = monotonic_ns();
    if (duration_s > 0 && now - start > static_cast<std::int64_t>(duration_s * 1e9)) break;
    if (rec.poll() > 0) {
      last_sample = now;
      if (silent) {
        std::printf("telemetry back\n");
        silent = false;
      }
    }
    const std::uint64_t misses = rec.deadline_missed();
    if (misses > misses_reported) {
      std::printf(
          "telemetry deadline missed: no JointTelemetry from arm '%s' for more than %.3g s "
          "(%llu misses) - is trocard running?\n",
          printable(c.options().arm).c_str(), c.options().telemetry_deadline_s,
          static_cast<unsigned long long>(misses));
      std::fflush(stdout);
      misses_reported = misses;
      silent = true;
    }
    if (silent && now - last_sample > static_cast<std::int64_t>(c.options().timeout_s * 1e9)) {
      std::fprintf(stderr, "trocarctl: daemon lost: no telemetry for %.3g s\n",
                   c.options().timeout_s);
      return kExitNoDaemon;
    }
    if (now - last_print > (tty ? 200'000'000 : 1'000'000'000)) {
      last_print = now;
      const auto& s = c.poll_status();
      std::ostringstream o;
      if (tty) o << "\033[H\033[2J";
      if (s) {
        o << "arm " << printable(c.options().arm) << ": " << dds::to_string(s->state) << ", mode "
          << mode_name(s->mode) << ", trajectory "
          << (s->active_trajectory_id.empty() ? "-" : printable(s->active_trajectory_id))
          << "; p50/p99/max wake-up " << percentiles_short_us(s->wakeup_latency) << " us (lifetime "
          << percentiles_short_us(s->wakeup_latency_lifetime) << "), compute "
          << percentiles_short_us(s->compute_time) << " us (lifetime "
          << percentiles_short_us(s->compute_time_lifetime) << "), overruns " << s->overruns
          << "\n";
        for (const auto& f : s->faults) {
          o << "  fault " << f.code << ": " << printable(f.text) << "\n";
        }
      }
      if (!rec.rows().empty()) {
        const auto& r = rec.rows().back();
        char b[160];
        for (std::size_t j = 0; j < rec.joints().size(); ++j) {
          std::snprintf(b, sizeof b,
                        "  %-10s desired %+8.4f  measured %+8.4f  error %+9.5f rad  "
                        "effort %+7.3f\n",
                        printable(rec.joints()[j]).c_str(), r.desired[j], r.position[j], r.error[j],
                        r.effort[j]);
          o << b;
        }
      }
      std::cout << o.str() << std::flush;
      if (rec.rows().size() > 4096) rec.clear();
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return kExitOk;
}

/// What `trocarctl record` records from and what it tolerates.
struct RecordOptions {
  double duration_s = 0.0;
  std::string out;
  /// The best-effort stream instead of the reliable one (which needs trocard
  /// --dds-reliable-telemetry): samples the reader does not take in time are lost.
  bool best_effort = false;
  /// Exit 0 even when ticks are missing between the first and the last recorded one.
  bool allow_gaps = false;
  /// Record every topic losslessly to this MCAP file instead (trocar-record's recorder).
  std::string mcap;
  /// With mcap: the daemon's ROS 2 namespace (empty: trocard's default, /<arm>).
  std::string ros2_namespace;
  /// With mcap: leave the ROS 2 / CRTK profile's topics out.
  bool no_ros2 = false;
  /// With mcap: also the profile's per-tick mirrors of the telemetry.
  bool ros2_telemetry = false;
};

/// `trocarctl record --mcap`: trocar-record's recorder for a fixed duration. Exit 1 when a
/// sample was lost recorder-side or a write failed.
int record_mcap(const ClientOptions& c, const RecordOptions& o) {
  trocar::record::RecorderOptions ro;
  ro.arm = c.arm;
  ro.domain = c.domain;
  ro.dds_config = c.config;
  ro.output = o.mcap;
  ro.ros2 = !o.no_ros2;
  ro.ros2_namespace = o.ros2_namespace;
  ro.ros2_telemetry = o.ros2_telemetry;
  std::unique_ptr<trocar::record::Recorder> rec;
  try {
    rec = std::make_unique<trocar::record::Recorder>(ro);
  } catch (const std::runtime_error& e) {
    throw CtlError(kExitUsage, std::string("record --mcap: ") + e.what());
  }
  rec->start();
  std::printf("recording arm '%s' to %s for %.3f s\n", printable(c.arm).c_str(),
              printable(o.mcap).c_str(), o.duration_s);
  std::fflush(stdout);
  std::this_thread::sleep_for(std::chrono::duration<double>(o.duration_s));
  rec->stop();
  const trocar::record::RecorderReport r = rec->report();
  std::uint64_t written = 0;
  for (const auto& ch : r.channels) written += ch.written;
  std::printf("%s: %llu messages, %llu chunks, %llu bytes; lost %llu\n", printable(o.mcap).c_str(),
              static_cast<unsigned long long>(written), static_cast<unsigned long long>(r.chunks),
              static_cast<unsigned long long>(r.bytes), static_cast<unsigned long long>(r.lost));
  if (r.daemon_infos == 0) {
    std::printf("no DaemonInfo came from the daemon: %s has no trocar.daemon metadata\n",
                printable(o.mcap).c_str());
  }
  if (!r.write_error.empty()) {
    std::fprintf(stderr, "trocarctl: %s\n", printable(r.write_error).c_str());
    return kExitError;
  }
  return r.lost > 0 ? kExitError : kExitOk;
}

int record(Client& c, const RecordOptions& o) {
  const bool reliable = !o.best_effort;
  Recorder rec(c, reliable);
  (void)c.wait_status(c.options().timeout_s);
  // The first sample proves the stream is there; then record for the duration.
  const std::int64_t give_up =
      monotonic_ns() + static_cast<std::int64_t>(c.options().timeout_s * 1e9);
  while (rec.poll() == 0) {
    if (monotonic_ns() > give_up) {
      throw CtlError(kExitNoDaemon,
                     reliable ? "no JointTelemetry on the reliable stream within the timeout "
                                "(is trocard running with --dds-reliable-telemetry? "
                                "record --best-effort reads the best-effort stream)"
                              : "no JointTelemetry within the timeout");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  // Said at once, so that a script can start what is to be recorded only then.
  std::printf("recording arm '%s' from tick %llu (%s stream)\n", printable(c.options().arm).c_str(),
              static_cast<unsigned long long>(rec.rows().front().tick),
              reliable ? "reliable" : "best-effort");
  std::fflush(stdout);
  rec.record_for(o.duration_s);
  rec.write_csv(o.out);
  const LossReport l = rec.loss();
  std::printf(
      "%s: %zu rows (%zu joints) from the %s stream; ticks %llu..%llu: %llu expected, %llu "
      "lost\n",
      printable(o.out).c_str(), rec.rows().size(), rec.joints().size(),
      reliable ? "reliable" : "best-effort",
      static_cast<unsigned long long>(rec.rows().empty() ? 0 : rec.rows().front().tick),
      static_cast<unsigned long long>(rec.rows().empty() ? 0 : rec.rows().back().tick),
      static_cast<unsigned long long>(l.expected), static_cast<unsigned long long>(l.lost));
  if (l.lost > 0) {
    std::fprintf(stderr, "trocarctl: the recording misses %llu ticks in %zu gaps: %s\n",
                 static_cast<unsigned long long>(l.lost), l.gaps.size(), format_gaps(l).c_str());
    if (!o.allow_gaps) return kExitError;
  }
  return kExitOk;
}

// "joint_10=0.1" (or "j10=0.1") arguments of `trocarctl move`.
void parse_move_targets(const std::vector<std::string>& args, std::vector<std::string>& names,
                        std::vector<double>& positions) {
  std::set<std::string> seen;
  for (const std::string& a : args) {
    const auto eq = a.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == a.size()) {
      throw CtlError(kExitUsage, "move: " + text::quoted(a) + " is not JOINT=VALUE (e.g. j10=0.1)");
    }
    std::string j = a.substr(0, eq);
    const std::string value = a.substr(eq + 1);
    if (j.size() > 1 && j[0] == 'j' && j.find_first_not_of("0123456789", 1) == std::string::npos) {
      j = "joint_" + j.substr(1);
    }
    char* end = nullptr;
    const double v = std::strtod(value.c_str(), &end);
    if (end != value.c_str() + value.size() || !std::isfinite(v)) {
      throw CtlError(kExitUsage, "move: " + text::quoted(a) + ": " + text::quoted(value) +
                                     " is not a finite number");
    }
    if (!seen.insert(j).second)
      throw CtlError(kExitUsage, "move: " + text::quoted(j) + " given twice");
    names.push_back(j);
    positions.push_back(v);
  }
  if (names.empty()) throw CtlError(kExitUsage, "move: no JOINT=VALUE");
}

void check_positive(double v, const char* name) {
  if (!std::isfinite(v) || v <= 0) {
    throw CtlError(kExitUsage, std::string(name) + ": must be a finite number > 0");
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "trocarctl: command trocard over DDS (exit 0 ok, 2 usage, 3 no daemon, 4 rejected, "
      "5 aborted)"};
  app.require_subcommand(1);
  app.fallthrough();
  ClientOptions opt;
  app.add_option("--arm", opt.arm, "arm id (= DDS partition)")->capture_default_str();
  app.add_option("--timeout", opt.timeout_s, "seconds to wait for the daemon")
      ->capture_default_str()
      ->check(CLI::Range(0.01, 3600.0));
  app.add_option("--domain", opt.domain, "DDS domain id")
      ->capture_default_str()
      ->check(CLI::Range(0, dds::kMaxDomainId));
  app.add_option("--dds-config", opt.config,
                 "Cyclone DDS config file or URI (default: the built-in loopback config)");

  bool json = false;
  auto* status = app.add_subcommand("status", "print the arm's state (transient-local: at once)");
  status->add_flag("--json", json, "one JSON object");
  double watch_duration = 0;
  auto* watch_cmd = app.add_subcommand("watch", "live view: state, mode, per-joint error, timing");
  watch_cmd->add_option("--duration", watch_duration, "stop after this many seconds (0: Ctrl-C)")
      ->check(CLI::Range(0.0, 1e7));
  std::vector<std::pair<CLI::App*, dds::CommandKind>> simple;
  for (auto [name, kind, help] :
       {std::tuple{"enable", dds::CommandKind::kEnable, "enable the drives (hold the position)"},
        std::tuple{"disable", dds::CommandKind::kDisable, "torque off"},
        std::tuple{"estop", dds::CommandKind::kEstop, "emergency stop"},
        std::tuple{"reset", dds::CommandKind::kReset, "clear a fault or an e-stop"},
        std::tuple{"hold", dds::CommandKind::kHold, "stop the trajectory and hold"},
        std::tuple{"cancel", dds::CommandKind::kCancel, "cancel the trajectory and hold"}}) {
    simple.emplace_back(app.add_subcommand(name, help), kind);
  }
  std::string mode_text;
  auto* mode_cmd = app.add_subcommand("mode", "set the control law");
  mode_cmd->add_option("mode", mode_text, "pd | adaptive | computed_torque")
      ->required()
      ->check(CLI::IsMember({"pd", "adaptive", "computed_torque"}));

  std::string ref_text, file, joints_text = "joint_10,joint_11";
  double amplitude = 0.5, period = 2.0, duration = 12.0;
  bool smoothed = false, wait = false;
  auto* send = app.add_subcommand("send", "send a trajectory: a reference or a CSV/YAML file");
  auto* ref_opt = send->add_option("--reference", ref_text, "square | sawtooth | sine")
                      ->check(CLI::IsMember({"square", "sawtooth", "sine"}));
  auto* file_opt = send->add_option("--file", file, "trajectory file (.csv, .yaml)");
  ref_opt->excludes(file_opt);
  auto* amp_opt = send->add_option("--amplitude", amplitude, "[rad]")->capture_default_str();
  auto* per_opt = send->add_option("--period", period, "[s]")->capture_default_str();
  auto* dur_opt = send->add_option("--duration", duration, "[s]")->capture_default_str();
  auto* joints_opt =
      send->add_option("--joints", joints_text, "joints, e.g. j10,j11")->capture_default_str();
  auto* smooth_opt = send->add_flag("--smoothed", smoothed, "prefiltered (C2) reference");
  for (auto* o : {amp_opt, per_opt, dur_opt, joints_opt, smooth_opt}) o->excludes(file_opt);
  send->add_flag("--wait", wait, "follow TrajectoryStatus and print the outcome");

  RecordOptions rec;
  auto* rec_cmd = app.add_subcommand(
      "record",
      "record telemetry to CSV (one row per tick) from the reliable stream (trocard "
      "--dds-reliable-telemetry); exits 1 if ticks are missing between the first and last row");
  rec_cmd->add_option("--duration", rec.duration_s, "[s]")
      ->required()
      ->check(CLI::Range(0.001, 1e6));
  auto* rec_out = rec_cmd->add_option("--out", rec.out, "CSV file");
  auto* rec_mcap = rec_cmd->add_option(
      "--mcap", rec.mcap,
      "record every topic losslessly to this MCAP file instead (as trocar-record does)");
  rec_out->excludes(rec_mcap);
  rec_cmd
      ->add_option("--ros2-namespace", rec.ros2_namespace,
                   "with --mcap: the daemon's ROS 2 namespace (default: trocard's, /<arm>)")
      ->needs(rec_mcap);
  auto* rec_no_ros2 =
      rec_cmd->add_flag("--no-ros2", rec.no_ros2, "with --mcap: leave out the ROS 2 topics")
          ->needs(rec_mcap);
  rec_cmd
      ->add_flag("--ros2-telemetry", rec.ros2_telemetry,
                 "with --mcap: also the ROS 2 per-tick mirrors of the telemetry (measured_js, "
                 "setpoint_js, measured_cp)")
      ->needs(rec_mcap)
      ->excludes(rec_no_ros2);
  bool rec_reliable_flag = false;  // the default; the flag is kept for existing scripts
  auto* rec_reliable =
      rec_cmd->add_flag("--reliable", rec_reliable_flag, "the reliable stream (the default)");
  rec_cmd
      ->add_flag("--best-effort", rec.best_effort,
                 "the best-effort stream (any trocard; samples may be lost)")
      ->excludes(rec_reliable);
  rec_cmd->add_flag("--allow-gaps", rec.allow_gaps,
                    "exit 0 even when ticks are missing (they are still reported)");

  std::string plot_in, plot_out;
  auto* plot =
      app.add_subcommand("plot", "plot a recorded CSV (tracking, error) to PNG via gnuplot");
  plot->add_option("csv", plot_in, "recorded CSV")->required()->check(CLI::ExistingFile);
  plot->add_option("--out", plot_out, "PNG file")->required();

  PaperOptions paper;
  std::string modes_text = "pd,adaptive", refs_text = "sawtooth,square";
  auto* run_paper_cmd =
      app.add_subcommand("run-paper",
                         "the paper's comparison over DDS: PD and adaptive, sawtooth and square on "
                         "joints 10-11; RMSE table beside Table 2; plots");
  run_paper_cmd->add_option("--out-dir", paper.out_dir, "CSV and PNG per run")
      ->capture_default_str();
  run_paper_cmd->add_option("--periods", paper.periods, "reference periods per run")
      ->capture_default_str()
      ->check(CLI::Range(3, 100));
  run_paper_cmd->add_option("--modes", modes_text, "comma-separated")->capture_default_str();
  run_paper_cmd->add_option("--references", refs_text, "comma-separated")->capture_default_str();
  bool no_plots = false;
  run_paper_cmd->add_flag("--no-plots", no_plots, "write CSVs only");
  run_paper_cmd->add_flag("--reliable", paper.reliable, "record from the reliable stream");
  run_paper_cmd->add_option("--plant", paper.plant_file,
                            "plant YAML for the tool-tip kinematics (default: the built-in "
                            "laparoscopic arm, as trocard's sim backend)");

  IdentifyOptions ident;
  auto* identify_cmd = app.add_subcommand(
      "identify",
      "identify a flexible joint's stiffness: a train of small steps under PD (the others held), "
      "every tick recorded, the two-mass model fitted; prints K ± its uncertainty and the "
      "config line");
  identify_cmd->add_option("joint", ident.joint, "the joint's name (e.g. joint_10)")->required();
  identify_cmd->add_option("--amplitude", ident.excitation.amplitude, "largest step [rad]")
      ->capture_default_str()
      ->check(CLI::Range(1e-4, 0.2));
  identify_cmd->add_option("--rise", ident.excitation.rise_s, "duration of each move [s]")
      ->capture_default_str()
      ->check(CLI::Range(0.002, 1.0));
  identify_cmd->add_option("--steps", ident.excitation.steps, "moves in the train")
      ->capture_default_str()
      ->check(CLI::Range(8, 400));
  identify_cmd
      ->add_option("--filter-hz", ident.fit.filter_hz,
                   "zero-phase low-pass before differentiating [Hz]")
      ->capture_default_str()
      ->check(CLI::Range(5.0, 400.0));
  identify_cmd
      ->add_option("--link-inertia", ident.fit.link_inertia,
                   "link inertia about the axis from the instrument's model [kg·m²]: "
                   "with a link encoder, K from the link's own mode")
      ->check(CLI::Range(0.0, 100.0));
  identify_cmd->add_option("--csv", ident.csv, "also write the recording here");
  identify_cmd->add_flag("--reliable", ident.reliable, "record from the reliable stream");

  ServoOptions servo;
  HandConfig hand;
  std::string servo_file, jitter_kind = "uniform", burst_text;
  double jitter_ms = 0.0;
  bool interpolate = false, allow_refusals = false, no_velocity = false, servo_best_effort = false;
  auto* servo_cmd = app.add_subcommand(
      "servo",
      "stream a hand's motion to the arm (servo_jp; --interpolate: interpolate_jp) from the "
      "synthetic hand or a CSV/YAML file, clutched on the current setpoint; prints what the "
      "daemon accepted, write→tick latency, link-side tracking, the largest θd step and the hold; "
      "exits 4 on refusals");
  servo_cmd->add_flag("--interpolate", interpolate, "interpolate_jp (the daemon smooths)");
  servo_cmd->add_flag("--enable", servo.enable, "enable a disabled arm first");
  servo_cmd->add_option("--rate", servo.schedule.rate_hz, "samples per second [Hz]")
      ->capture_default_str();
  auto* servo_duration = servo_cmd
                             ->add_option("--duration", servo.schedule.duration_s,
                                          "[s] (default 3; with --file the file's length)")
                             ->capture_default_str();
  servo_cmd->add_option("--jitter-ms", jitter_ms, "sampling jitter: ± bound, or σ if gaussian [ms]")
      ->capture_default_str();
  servo_cmd->add_option("--jitter", jitter_kind, "uniform | gaussian")
      ->capture_default_str()
      ->check(CLI::IsMember({"uniform", "gaussian"}));
  servo_cmd->add_option("--drop", servo.schedule.drop, "fraction of samples dropped (seeded)")
      ->capture_default_str();
  servo_cmd->add_option("--burst", burst_text, "N@M: N samples back-to-back every M ms");
  servo_cmd->add_option("--seed", servo.schedule.seed, "seed of the hand, jitter and drops")
      ->capture_default_str();
  servo_cmd->add_option("--console-id", servo.console_id,
                        "this console's id (default console-<host>-<pid>)");
  servo_cmd->add_option("--first-sequence", servo.first_sequence,
                        "the first sample's sequence number (default: microseconds since the "
                        "epoch, so a reused --console-id keeps increasing)");
  auto* servo_file_opt = servo_cmd->add_option(
      "--file", servo_file, "hand motion (.csv, .yaml): time, one column per joint");
  servo_cmd->add_option("--amplitude", hand.amplitude, "synthetic hand's motion [rad]")
      ->capture_default_str()
      ->excludes(servo_file_opt);
  servo_cmd->add_option("--tremor", hand.tremor_amplitude, "synthetic hand's 8-12 Hz tremor [rad]")
      ->capture_default_str()
      ->excludes(servo_file_opt);
  servo_cmd->add_flag("--no-velocity", no_velocity, "positions only (the daemon differences them)");
  servo_cmd->add_flag("--best-effort", servo_best_effort,
                      "record the best-effort telemetry (default: the reliable one if offered)");
  servo_cmd
      ->add_option("--settle", servo.settle_s, "left out of the tracking RMS after the clutch [s]")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 60.0));
  servo_cmd->add_flag("--allow-refusals", allow_refusals, "exit 0 even when samples were refused");
  servo_cmd->add_option("--out", servo.csv, "also write the recorded ticks (record's CSV)");

  std::vector<std::string> move_targets;
  bool move_no_wait = false;
  double move_max_s = 60.0;
  auto* move_cmd = app.add_subcommand(
      "move", "move_jp: one goal, the daemon plans the motion; prints the outcome");
  move_cmd->add_option("targets", move_targets, "JOINT=VALUE ... (e.g. j10=0.1 j11=-0.2)")
      ->required();
  move_cmd->add_flag("--no-wait", move_no_wait, "print the acceptance only");
  move_cmd->add_option("--max-duration", move_max_s, "seconds to wait for the outcome")
      ->capture_default_str()
      ->check(CLI::Range(0.1, 3600.0));

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? kExitOk : kExitUsage;
  }

  try {
    if (plot->parsed()) {
      plot_csv(plot_in, plot_out);
      std::printf("%s\n", printable(plot_out).c_str());
      return kExitOk;
    }
    if (send->parsed()) {
      if (ref_text.empty() == file.empty()) {
        throw CtlError(kExitUsage, "send: give exactly one of --reference or --file");
      }
      if (!ref_text.empty()) {
        check_positive(amplitude, "--amplitude");
        check_positive(period, "--period");
        check_positive(duration, "--duration");
      }
    }
    Client client(opt);
    if (status->parsed()) {
      print_status(client.wait_status(opt.timeout_s), opt.arm, json);
      return kExitOk;
    }
    if (watch_cmd->parsed()) return watch(client, watch_duration);
    for (const auto& [cmd, kind] : simple) {
      if (cmd->parsed()) return run_command(client, kind);
    }
    if (mode_cmd->parsed()) {
      control::ControlMode m = control::ControlMode::kPd;
      if (mode_text == "adaptive") m = control::ControlMode::kAdaptive;
      if (mode_text == "computed_torque") m = control::ControlMode::kComputedTorque;
      return run_command(client, dds::CommandKind::kSetMode, m);
    }
    if (send->parsed()) {
      trajectory::JointTrajectory t;
      if (!file.empty()) {
        t = load_trajectory_file(file);
      } else {
        reference::ReferenceConfig rc;
        if (!reference::parse(ref_text, rc.shape)) throw CtlError(kExitUsage, "--reference");
        rc.variant = smoothed ? reference::Variant::kSmoothed : reference::Variant::kRaw;
        rc.amplitude = amplitude;
        rc.period = period;
        const dds::ArmState s = client.wait_status(opt.timeout_s);
        const double dt = s.period_ns > 0 ? static_cast<double>(s.period_ns) * 1e-9 : 0.001;
        t = reference_trajectory(rc, duration, parse_joints(joints_text), dt);
      }
      const std::string id = client.send(t);
      return follow(client, id, wait, t.points.back().time_from_start);
    }
    if (rec_cmd->parsed()) {
      if (!rec.mcap.empty()) return record_mcap(client.options(), rec);
      if (rec.out.empty()) throw CtlError(kExitUsage, "record: --out CSV or --mcap FILE");
      return ::record(client, rec);
    }
    if (move_cmd->parsed()) {
      std::vector<std::string> names;
      std::vector<double> positions;
      parse_move_targets(move_targets, names, positions);
      const std::string id = client.send_move(names, positions);
      return follow(client, id, !move_no_wait, move_max_s, "move");
    }
    if (servo_cmd->parsed()) {
      servo.kind = interpolate ? StreamKind::kInterpolate : StreamKind::kServo;
      servo.schedule.jitter_s = jitter_ms * 1e-3;
      servo.schedule.jitter =
          jitter_kind == "gaussian" ? JitterKind::kGaussian : JitterKind::kUniform;
      if (!burst_text.empty()) parse_burst(burst_text, servo.schedule);
      servo.send_velocity = !no_velocity;
      servo.reliable_telemetry = !servo_best_effort;
      hand.seed = servo.schedule.seed;
      std::optional<HandRecording> recording;
      if (!servo_file.empty()) {
        recording = load_hand_file(servo_file);
        if (servo_duration->count() == 0) {
          servo.schedule.duration_s = recording->time.back() - recording->time.front();
        }
      } else {
        validate(hand);
      }
      const ServoResult r = run_servo(
          client, servo,
          [&](const std::vector<std::string>& joints,
              const std::vector<double>& origin) -> std::unique_ptr<MotionSource> {
            if (recording) {
              return std::make_unique<RecordedHand>(*recording, joints, origin, servo_file);
            }
            return std::make_unique<SyntheticHand>(hand, origin);
          });
      std::cout << format_servo_result(r) << std::flush;
      if (!r.status) {
        std::fprintf(stderr,
                     "trocarctl: no StreamStatus from the daemon: the counts are unknown\n");
        return kExitError;
      }
      if (r.write_failures > 0) {
        std::fprintf(stderr, "trocarctl: %zu samples could not be written\n", r.write_failures);
        return kExitError;
      }
      if (r.counts.refused > 0 && !allow_refusals) {
        std::fprintf(stderr,
                     "trocarctl: the daemon refused %llu samples (--allow-refusals: exit 0)\n",
                     static_cast<unsigned long long>(r.counts.refused));
        return kExitRejected;
      }
      return kExitOk;
    }
    if (identify_cmd->parsed()) {
      const IdentifyResult r = run_identify(client, ident);
      std::printf("%s: %zu stretches, %zu late ticks filled (longest stretch %zu ticks)\n%s",
                  printable(ident.joint).c_str(), r.stretches, r.filled_periods, r.gap_free_samples,
                  identify::transmission_yaml(printable(ident.joint), r.estimate).c_str());
      return kExitOk;
    }
    if (run_paper_cmd->parsed()) {
      auto split = [](const std::string& s) {
        std::vector<std::string> v;
        std::istringstream in(s);
        std::string x;
        while (std::getline(in, x, ',')) {
          if (x.empty()) throw CtlError(kExitUsage, "empty item in " + text::quoted(s));
          v.push_back(x);
        }
        return v;
      };
      paper.modes = split(modes_text);
      paper.references = split(refs_text);
      paper.plots = !no_plots;
      const auto results = run_paper(client, paper);
      std::cout
          << "\nRMSE over DDS (trocard sim, smoothed references, " << paper.periods
          << " periods; steady = last two periods; motor side = the motor encoder, before "
             "the transmission; link side = the instrument where the telemetry carries it, tip = "
             "the Table 1 chain's tool tip at the link-side angles):\n\n"
          << scenario::format_results(results);
      if (!paper.out_dir.empty()) std::cout << "\nplots and CSVs in " << paper.out_dir << "/\n";
      for (const auto& r : results) {
        if (!r.succeeded) return kExitAborted;
      }
      return kExitOk;
    }
  } catch (const CtlError& e) {
    std::fprintf(stderr, "trocarctl: %s\n", e.what());
    return e.code();
  } catch (const std::exception& e) {
    // Cyclone's and the libraries' texts echo names and values unescaped.
    std::fprintf(stderr, "trocarctl: %s\n", printable(e.what()).c_str());
    return kExitError;
  }
  return kExitUsage;
}
