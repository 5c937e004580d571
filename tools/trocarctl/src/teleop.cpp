#include "trocar/ctl/teleop.hpp"

#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>
#include <thread>

#include "trocar/ctl/arm_session.hpp"
#include "trocar/text/printable.hpp"

namespace trocar::ctl {
namespace {

using text::printable;

StreamStatusInfo from_sample(const dds::StreamStatusSample& s) {
  StreamStatusInfo i;
  i.stamp_ns = dds::to_ns(s.stamp);
  i.state = static_cast<int>(s.state);
  i.owner = s.owner;
  i.interpolate_delay_ns = s.interpolate_delay_ns;
  i.counts.received = s.samples_received;
  i.counts.accepted = s.samples_accepted;
  i.counts.refused = s.samples_refused;
  i.counts.skipped = s.samples_skipped;
  i.counts.streams_started = s.streams_started;
  i.counts.streams_ended = s.streams_ended;
  i.counts.deadline_holds = s.deadline_holds;
  i.last_console = s.last_console;
  i.last_sequence_number = s.last_sequence_number;
  i.reason_code = s.reason_code;
  i.reason_text = s.reason_text;
  return i;
}

// Takes every StreamStatus; keeps the newest (its counters only grow, so the largest received
// count, then the latest stamp). @return statuses taken.
int poll_status(dds::Reader<dds::StreamStatusSample>& reader,
                std::optional<StreamStatusInfo>& latest) {
  int taken = 0;
  (void)reader.take(
      [&](const dds::StreamStatusSample& s, const dds_sample_info_t&) {
        ++taken;
        StreamStatusInfo i = from_sample(s);
        if (!latest || i.counts.received > latest->counts.received ||
            (i.counts.received == latest->counts.received && i.stamp_ns >= latest->stamp_ns)) {
          latest = std::move(i);
        }
      },
      256);
  return taken;
}

StreamCounts minus(const StreamCounts& a, const StreamCounts& b) {
  auto d = [](std::uint64_t x, std::uint64_t y) { return x >= y ? x - y : 0; };
  return {d(a.received, b.received),
          d(a.accepted, b.accepted),
          d(a.refused, b.refused),
          d(a.skipped, b.skipped),
          d(a.streams_started, b.streams_started),
          d(a.streams_ended, b.streams_ended),
          d(a.deadline_holds, b.deadline_holds)};
}

std::string default_console_id() {
  char host[64] = {0};
  (void)gethostname(host, sizeof host - 1);
  return "console-" + std::string(host).substr(0, 24) + "-" + std::to_string(getpid());
}

void sleep_until_monotonic(std::int64_t t_ns) {
  timespec ts{static_cast<time_t>(t_ns / 1'000'000'000), static_cast<long>(t_ns % 1'000'000'000)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

std::string g3(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3g", v);
  return b;
}
std::string f1(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f", v);
  return b;
}

}  // namespace

const char* to_string(StreamKind kind) noexcept {
  return kind == StreamKind::kServo ? "servo_jp" : "interpolate_jp";
}

double quantile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const auto k = static_cast<std::size_t>(p * static_cast<double>(v.size() - 1) + 0.5);
  return v[std::min(k, v.size() - 1)];
}

StreamAnalysis analyze_stream(const std::vector<TelemetryRow>& rows,
                              const std::vector<std::string>& joints,
                              const std::vector<std::string>& source_joints,
                              const MotionSource& source, const std::vector<SentSample>& sent,
                              std::int64_t clutch_ns, double stated_delay_s, double settle_s,
                              double max_delay_s, double max_lead_s) {
  StreamAnalysis a;
  a.ticks = rows.size();
  a.stated_delay_s = stated_delay_s;
  if (rows.empty()) return a;

  // Write → first tick that followed the sample.
  std::map<std::uint64_t, std::int64_t> first_tick;
  for (const auto& r : rows) {
    if (r.stream_sequence_number != 0) first_tick.emplace(r.stream_sequence_number, r.stamp_ns);
  }
  std::map<std::uint64_t, std::int64_t> written;
  for (const auto& s : sent) {
    written[s.sequence] = s.written_ns;
    const auto it = first_tick.find(s.sequence);
    if (it == first_tick.end()) {
      ++a.unused;
    } else {
      a.latency_us.push_back(static_cast<double>(it->second - s.written_ns) / 1e3);
    }
  }

  // The largest θd step between consecutive ticks.
  for (std::size_t k = 1; k < rows.size(); ++k) {
    if (rows[k].tick != rows[k - 1].tick + 1) continue;
    for (std::size_t j = 0; j < joints.size() && j < rows[k].desired.size(); ++j) {
      const double step = std::fabs(rows[k].desired[j] - rows[k - 1].desired[j]);
      if (step > a.max_step) {
        a.max_step = step;
        a.max_step_joint = joints[j];
        a.max_step_tick = rows[k].tick;
      }
    }
  }

  // The hold: the first tick after the last one that followed a sample.
  std::size_t last = rows.size();
  for (std::size_t k = rows.size(); k-- > 0;) {
    if (rows[k].stream_sequence_number != 0) {
      last = k;
      break;
    }
  }
  std::int64_t last_written = 0;
  for (const auto& s : sent) last_written = std::max(last_written, s.written_ns);
  if (last + 1 < rows.size() && rows[last + 1].tick == rows[last].tick + 1 && !sent.empty()) {
    a.hold_s = static_cast<double>(rows[last + 1].stamp_ns - last_written) * 1e-9;
    a.hold_tick = rows[last + 1].tick;
    for (const auto& r : rows) {
      if (r.stream_sequence_number == rows[last].stream_sequence_number) {
        a.hold_ticks_after_use = a.hold_tick - r.tick;
        break;
      }
    }
  }

  // The steps around the clutch (the first tick that followed a sample) and around the hold.
  std::optional<std::uint64_t> start_tick;
  for (const auto& r : rows) {
    if (r.stream_sequence_number != 0) {
      start_tick = r.tick;
      break;
    }
  }
  auto near = [](std::uint64_t tick, std::optional<std::uint64_t> at) {
    return at && tick + kTransitionTicks >= *at && tick <= *at + kTransitionTicks;
  };
  const std::optional<std::uint64_t> stop_tick =
      a.hold_s ? std::optional<std::uint64_t>(a.hold_tick) : std::nullopt;
  for (std::size_t k = 1; k < rows.size(); ++k) {
    if (rows[k].tick != rows[k - 1].tick + 1) continue;
    for (std::size_t j = 0; j < rows[k].desired.size() && j < rows[k - 1].desired.size(); ++j) {
      const double step = std::fabs(rows[k].desired[j] - rows[k - 1].desired[j]);
      if (near(rows[k].tick, start_tick)) a.max_step_start = std::max(a.max_step_start, step);
      if (near(rows[k].tick, stop_tick)) a.max_step_stop = std::max(a.max_step_stop, step);
    }
  }

  // Tracking: the ticks of this stream after the settling time, up to the last sample's instant,
  // the joints whose link side is known.
  std::int64_t last_stamp = clutch_ns;
  for (const auto& s : sent) last_stamp = std::max(last_stamp, s.stamp_ns);
  std::vector<std::pair<std::size_t, std::size_t>> judged;  // (telemetry joint, source joint)
  struct Tick {
    double t;
    std::vector<double> link;
  };
  std::vector<Tick> ticks;
  for (const auto& r : rows) {
    if (r.stream_sequence_number == 0 || !written.contains(r.stream_sequence_number)) continue;
    ++a.stream_ticks;
    const double t = static_cast<double>(r.stamp_ns - clutch_ns) * 1e-9;
    if (t < settle_s || r.stamp_ns > last_stamp) continue;
    if (judged.empty() && ticks.empty()) {
      for (std::size_t j = 0; j < joints.size() && j < r.link_source.size(); ++j) {
        if (r.link_source[j] == 0) continue;
        const auto it = std::find(source_joints.begin(), source_joints.end(), joints[j]);
        if (it == source_joints.end()) continue;
        judged.emplace_back(j, static_cast<std::size_t>(it - source_joints.begin()));
        a.link_joints.push_back(joints[j]);
      }
    }
    Tick tk{t, {}};
    bool known = true;
    for (const auto& [j, s] : judged) {
      (void)s;
      known = known && r.link_source[j] != 0 && std::isfinite(r.link_position[j]);
      tk.link.push_back(r.link_position[j]);
    }
    if (known && !judged.empty()) ticks.push_back(std::move(tk));
  }
  a.rms_ticks = ticks.size();
  if (ticks.empty()) return a;

  std::vector<double> p(source.joints()), v(source.joints());
  auto sum_sq = [&](double delay, std::vector<double>* per_joint) {
    double total = 0;
    if (per_joint) per_joint->assign(judged.size(), 0.0);
    for (const Tick& tk : ticks) {
      source.sample(tk.t - delay, p, v);  // a source holds its start before 0
      for (std::size_t i = 0; i < judged.size(); ++i) {
        const double e = tk.link[i] - p[judged[i].second];
        total += e * e;
        if (per_joint) (*per_joint)[i] += e * e;
      }
    }
    return total;
  };
  const auto n = static_cast<double>(ticks.size() * judged.size());
  a.rms_at_stated = std::sqrt(sum_sq(stated_delay_s, nullptr) / n);
  // A grid at 0.1 ms, then golden-section search in the best cell's neighbours.
  const double step = 1e-4;
  double best = 0, best_e = sum_sq(0.0, nullptr);
  for (double d = -max_lead_s; d <= max_delay_s + 1e-12; d += step) {
    const double e = sum_sq(d, nullptr);
    if (e < best_e) {
      best_e = e;
      best = d;
    }
  }
  double lo = best - step, hi = best + step;
  const double g = (std::sqrt(5.0) - 1) / 2;
  double x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo);
  double e1 = sum_sq(x1, nullptr), e2 = sum_sq(x2, nullptr);
  for (int i = 0; i < 30; ++i) {
    if (e1 < e2) {
      hi = x2;
      x2 = x1;
      e2 = e1;
      x1 = hi - g * (hi - lo);
      e1 = sum_sq(x1, nullptr);
    } else {
      lo = x1;
      x1 = x2;
      e1 = e2;
      x2 = lo + g * (hi - lo);
      e2 = sum_sq(x2, nullptr);
    }
  }
  const double refined = (lo + hi) / 2;
  a.fitted_delay_s = sum_sq(refined, nullptr) < best_e ? refined : best;
  std::vector<double> per_joint;
  a.rms_at_fitted = std::sqrt(sum_sq(a.fitted_delay_s, &per_joint) / n);
  for (double s : per_joint) {
    a.link_rms_joint.push_back(std::sqrt(s / static_cast<double>(ticks.size())));
  }
  return a;
}

ServoResult run_servo(Client& c, const ServoOptions& o, const SourceFactory& make_source) {
  ServoResult res;
  res.kind = o.kind;
  res.options = o;
  res.console_id = o.console_id.empty() ? default_console_id() : o.console_id;
  if (res.console_id.size() > dds::kMaxIdLength) {
    throw CtlError(kExitUsage, "--console-id: " + text::quoted(res.console_id) +
                                   " is longer than " + std::to_string(dds::kMaxIdLength) +
                                   " characters");
  }
  const std::vector<PlannedSample> plan = plan_stream(o.schedule);
  res.planned = plan.size();
  res.first_sequence =
      o.first_sequence != 0 ? o.first_sequence : static_cast<std::uint64_t>(realtime_ns() / 1000);
  if (o.enable) ensure_enabled(c);
  const dds::ArmState arm = c.wait_status(c.options().timeout_s);
  if (arm.state == dds::SupervisorState::kDisabled || arm.state == dds::SupervisorState::kFault ||
      arm.state == dds::SupervisorState::kEstop) {
    throw CtlError(kExitAborted, std::string("the arm is ") + dds::to_string(arm.state) +
                                     ": a stream needs it enabled (trocarctl enable, or --enable)");
  }
  res.period_s = arm.period_ns > 0 ? static_cast<double>(arm.period_ns) * 1e-9 : 0.001;

  auto& status_reader = c.stream_status();
  dds::Writer<dds::JointServoSample>& writer = c.servo_writer(o.kind == StreamKind::kInterpolate);

  // Telemetry: the reliable stream when the daemon offers it, else the best-effort one.
  auto first_row = [](Recorder& r, double timeout_s) {
    const std::int64_t end = monotonic_ns() + static_cast<std::int64_t>(timeout_s * 1e9);
    while (r.poll() == 0) {
      if (monotonic_ns() > end) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return true;
  };
  auto rec = std::make_unique<Recorder>(c, o.reliable_telemetry);
  res.reliable_telemetry = o.reliable_telemetry;
  if (!first_row(*rec, o.reliable_telemetry ? 2.0 : c.options().timeout_s)) {
    if (!o.reliable_telemetry)
      throw CtlError(kExitNoDaemon, "no JointTelemetry within the timeout");
    std::fprintf(stderr,
                 "trocarctl: no reliable telemetry (trocard --dds-reliable-telemetry); recording "
                 "the best-effort stream, which may lose ticks\n");
    rec.reset();
    rec = std::make_unique<Recorder>(c, false);
    res.reliable_telemetry = false;
    if (!first_row(*rec, c.options().timeout_s)) {
      throw CtlError(kExitNoDaemon, "no JointTelemetry within the timeout");
    }
  }

  // The counters before the run (a status comes on every change and every status period).
  std::optional<StreamStatusInfo> baseline;
  {
    const std::int64_t end = monotonic_ns() + 1'000'000'000;
    while (!baseline && monotonic_ns() < end) {
      poll_status(status_reader, baseline);
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }

  // The clutch: the setpoint once the arm is at rest (a hold decelerating after an earlier
  // stream still moves it, and a stream must start within the capture tolerance of it).
  std::optional<SetpointInfo> sp;
  {
    const std::int64_t end =
        monotonic_ns() + static_cast<std::int64_t>(c.options().timeout_s * 1e9);
    for (;;) {
      sp = c.latest_setpoint(c.options().timeout_s);
      if (!sp) throw CtlError(kExitNoDaemon, "no JointSetpoint within the timeout");
      bool rest = true;
      for (double v : sp->velocity) rest = rest && std::fabs(v) < 1e-9;
      if (rest) break;
      if (monotonic_ns() > end) {
        throw CtlError(kExitAborted,
                       "the arm's setpoint did not come to rest (it is moving: a "
                       "trajectory or another stream?)");
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  if (sp->names.empty() || sp->names.size() > dds::kMaxJoints) {
    throw CtlError(kExitError,
                   "JointSetpoint with " + std::to_string(sp->names.size()) + " joints");
  }
  const std::unique_ptr<MotionSource> source = make_source(sp->names, sp->position);
  if (!source || source->joints() != sp->names.size()) {
    throw CtlError(kExitError, "the hand does not have the arm's joints");
  }

  dds::Sample<dds::JointServoSample> sample;
  const auto nj = static_cast<std::uint32_t>(sp->names.size());
  if (!dds::set_string(sample->arm_id, c.options().arm) ||
      !dds::set_string(sample->console_id, res.console_id)) {
    throw CtlError(kExitUsage, "--console-id or --arm does not fit the IDL bound");
  }
  dds::resize_sequence(sample->name, nj);
  for (std::uint32_t j = 0; j < nj; ++j) {
    if (!dds::set_string(sample->name._buffer[j], sp->names[j])) {
      throw CtlError(kExitError, "joint name " + text::quoted(sp->names[j]) + " too long");
    }
  }
  dds::resize_sequence(sample->position, nj);
  dds::resize_sequence(sample->velocity, o.send_velocity ? nj : 0);
  std::vector<double> pos(nj), vel(nj);

  std::optional<StreamStatusInfo> latest = baseline;
  std::vector<SentSample> sent;
  sent.reserve(plan.size());
  // The clutch 20 ms ahead: room to take the clocks and start on time.
  const std::int64_t lead = 20'000'000;
  const std::int64_t mono0 = monotonic_ns() + lead;
  const std::int64_t rt0 = realtime_ns() + lead;
  std::int64_t last_poll = monotonic_ns();
  for (const PlannedSample& p : plan) {
    if (p.dropped) {
      ++res.dropped;
      continue;
    }
    const std::int64_t target = mono0 + std::llround(p.send_s * 1e9);
    // Telemetry is taken every 10 ms while there is half a millisecond before the next write (a
    // take of 10 ticks costs tens of µs; the reader keeps 8 s of them, so a tight stream that
    // leaves no time only delays it).
    for (;;) {
      const std::int64_t now = monotonic_ns();
      if (target - now < 500'000 || now - last_poll < 10'000'000) break;
      rec->poll();
      poll_status(status_reader, latest);
      last_poll = monotonic_ns();
    }
    sleep_until_monotonic(target);
    source->sample(p.sample_s, pos, vel);
    for (std::uint32_t j = 0; j < nj; ++j) {
      sample->position._buffer[j] = pos[j];
      if (o.send_velocity) sample->velocity._buffer[j] = vel[j];
    }
    const std::uint64_t sequence = res.first_sequence + p.sequence - 1;
    sample->sequence_number = sequence;
    const std::int64_t stamp = rt0 + std::llround(p.sample_s * 1e9);
    sample->stamp = dds::to_time(stamp);
    const dds_return_t rc = writer.write(*sample);
    const std::int64_t written = realtime_ns();
    if (rc < 0) {
      ++res.write_failures;
      continue;
    }
    sent.push_back({sequence, stamp, written});
    res.write_late_us.push_back(
        static_cast<double>(written - (rt0 + std::llround(p.send_s * 1e9))) / 1e3);
  }
  res.written = sent.size();

  // After the last sample: the hold, and the status that counts the whole stream.
  const std::int64_t end = monotonic_ns() + std::llround(o.after_s * 1e9);
  while (monotonic_ns() < end) {
    rec->poll();
    poll_status(status_reader, latest);
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  const std::uint64_t base_received = baseline ? baseline->counts.received : 0;
  const std::int64_t give_up = monotonic_ns() + 1'000'000'000;
  while (monotonic_ns() < give_up &&
         (!latest || latest->counts.received < base_received + res.written)) {
    poll_status(status_reader, latest);
    rec->poll();
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  rec->poll();
  res.status = latest;
  if (latest) res.counts = minus(latest->counts, baseline ? baseline->counts : StreamCounts{});
  res.telemetry_loss = rec->loss();
  if (!o.csv.empty()) rec->write_csv(o.csv);

  std::vector<TelemetryRow> rows = rec->rows();
  std::sort(rows.begin(), rows.end(),
            [](const TelemetryRow& a, const TelemetryRow& b) { return a.tick < b.tick; });
  double stated = 0.0;
  if (o.kind == StreamKind::kInterpolate) {
    stated = latest && latest->interpolate_delay_ns > 0
                 ? static_cast<double>(latest->interpolate_delay_ns) * 1e-9
                 : 0.006;
  }
  res.analysis = analyze_stream(rows, rec->joints(), sp->names, *source, sent, rt0, stated,
                                o.settle_s, o.max_delay_s);
  return res;
}

std::string format_servo_result(const ServoResult& r) {
  std::ostringstream o;
  const auto& s = r.options.schedule;
  const auto& a = r.analysis;
  o << to_string(r.kind) << " stream of console " << printable(r.console_id) << ": " << r.planned
    << " samples planned at " << g3(s.rate_hz) << " Hz for " << g3(s.duration_s) << " s (jitter "
    << (s.jitter == JitterKind::kUniform ? "±" : "σ ") << g3(s.jitter_s * 1e3) << " ms, drops "
    << g3(100 * s.drop) << " %, bursts ";
  if (s.burst_count > 0) {
    o << s.burst_count << "@" << g3(s.burst_every_s * 1e3) << " ms";
  } else {
    o << "none";
  }
  o << ", seed " << s.seed << ")\n";
  o << "samples: sent " << r.written << ", dropped " << r.dropped << ", write failures "
    << r.write_failures << "\n";
  if (!r.write_late_us.empty()) {
    o << "console: writes returned late against the plan by median "
      << f1(quantile(r.write_late_us, 0.5)) << " us, p99 " << f1(quantile(r.write_late_us, 0.99))
      << " us, max " << f1(*std::max_element(r.write_late_us.begin(), r.write_late_us.end()))
      << " us\n";
  }
  if (r.status) {
    const auto& c = r.counts;
    o << "daemon (StreamStatus): received " << c.received << ", accepted " << c.accepted
      << ", refused " << c.refused << ", skipped " << c.skipped << "; streams started "
      << c.streams_started << ", ended " << c.streams_ended << ", deadline holds "
      << c.deadline_holds << "\n";
    if (c.refused > 0 || r.status->reason_code != 0) {
      o << "last refusal or end: console " << printable(r.status->last_console) << " sample "
        << r.status->last_sequence_number << ": reason " << r.status->reason_code << " "
        << printable(r.status->reason_text) << "\n";
    }
  } else {
    o << "daemon (StreamStatus): none received\n";
  }
  o << "telemetry: " << a.ticks << " ticks (" << (r.reliable_telemetry ? "reliable" : "best-effort")
    << " stream), " << r.telemetry_loss.lost << " lost; " << a.stream_ticks
    << " followed this stream\n";
  if (!a.latency_us.empty()) {
    o << "write -> first tick using it: median " << f1(quantile(a.latency_us, 0.5)) << " us, p99 "
      << f1(quantile(a.latency_us, 0.99)) << " us, max "
      << f1(*std::max_element(a.latency_us.begin(), a.latency_us.end())) << " us (n "
      << a.latency_us.size() << "; " << a.unused << " never used; one period "
      << f1(r.period_s * 1e6) << " us)\n";
  } else {
    o << "write -> first tick using it: no tick followed a sample (" << a.unused
      << " never used)\n";
  }
  if (a.rms_ticks > 0) {
    char d[32];
    std::snprintf(d, sizeof d, "%.2f", a.fitted_delay_s * 1e3 + 0.0);  // no "-0.00"
    o << "link RMS: " << g3(a.rms_at_fitted) << " rad at the fitted delay " << d << " ms ("
      << g3(a.fitted_delay_s / r.period_s) << " periods); at the stated delay "
      << f1(a.stated_delay_s * 1e3) << " ms: " << g3(a.rms_at_stated) << " rad; over "
      << a.rms_ticks << " ticks of";
    for (std::size_t i = 0; i < a.link_joints.size(); ++i) {
      o << " " << printable(a.link_joints[i]) << " " << g3(a.link_rms_joint[i]);
    }
    o << "\n";
  } else {
    o << "link RMS: no tick with a known link side followed the stream\n";
  }
  o << "largest per-tick step of θd: " << g3(a.max_step) << " rad";
  if (!a.max_step_joint.empty()) {
    o << " (" << printable(a.max_step_joint) << ", tick " << a.max_step_tick << "; "
      << g3(a.max_step / r.period_s) << " rad/s over one period)";
  }
  o << "; within " << kTransitionTicks << " ticks of the start " << g3(a.max_step_start)
    << " rad, of the hold " << g3(a.max_step_stop) << " rad\n";
  if (a.hold_s) {
    char b[48];
    std::snprintf(b, sizeof b, "%.2f ms (%.2f periods)", *a.hold_s * 1e3, *a.hold_s / r.period_s);
    o << "hold: " << b << " from the last sample's write to the first tick without a stream (tick "
      << a.hold_tick << "), " << a.hold_ticks_after_use
      << " ticks after the first tick that followed the last sample\n";
  } else {
    o << "hold: not seen (no recorded tick without a stream right after the last one with it)\n";
  }
  return o.str();
}

}  // namespace trocar::ctl
