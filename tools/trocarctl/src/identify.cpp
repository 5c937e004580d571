#include "trocar/ctl/identify.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <thread>

#include "trocar/ctl/arm_session.hpp"
#include "trocar/ctl/recorder.hpp"
#include "trocar/tick/tick_record.hpp"

namespace trocar::ctl {
namespace {

// The joint's column in the recorder's rows, once telemetry has arrived (bounded wait).
std::size_t joint_column(Client& c, Recorder& rec, const std::string& joint) {
  const std::int64_t end = monotonic_ns() + static_cast<std::int64_t>(c.options().timeout_s * 1e9);
  while (rec.rows().empty() && monotonic_ns() < end) {
    rec.poll();
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (rec.rows().empty()) throw CtlError(kExitNoDaemon, "no telemetry from the arm");
  const auto it = std::find(rec.joints().begin(), rec.joints().end(), joint);
  if (it == rec.joints().end()) {
    std::string have;
    for (const auto& j : rec.joints()) have += (have.empty() ? "" : ", ") + j;
    throw CtlError(kExitUsage, "joint '" + joint + "' is not one of the arm's (" + have + ")");
  }
  return static_cast<std::size_t>(it - rec.joints().begin());
}

}  // namespace

IdentifyResult run_identify(Client& c, const IdentifyOptions& o) {
  ensure_enabled(c);
  const dds::ArmState before = c.wait_status(c.options().timeout_s);
  const std::int64_t period_ns = before.period_ns > 0 ? before.period_ns : 1'000'000;
  Recorder rec(c, o.reliable);
  const std::size_t col = joint_column(c, rec, o.joint);
  const double start = rec.rows().back().position[col];

  // The network would learn the excitation and answer it: the fit wants the drive's response
  // to a fixed law, so the procedure runs under PD and gives the arm its law back after.
  ensure_mode(c, control::ControlMode::kPd);
  IdentifyResult result;
  try {
    const std::vector<identify::RestPoint> train = identify::step_excitation(start, o.excitation);
    trajectory::JointTrajectory t;
    t.joint_names = {o.joint};
    for (const identify::RestPoint& p : train) {
      if (p.time_s <= 0.0) continue;  // the train's start is where the joint already is
      trajectory::TrajectoryPoint q;
      q.positions = {p.position};
      q.velocities = {0.0};
      q.accelerations = {0.0};
      q.time_from_start = p.time_s;
      t.points.push_back(q);
    }
    const std::int64_t start_mono = monotonic_ns() + 300'000'000;  // 0.3 s ahead: on time
    t.start_time_ns = start_mono;
    const dds::Reply outcome = follow_recording(c, rec, t, "identify " + o.joint);
    if (outcome.outcome != dds::Outcome::kSucceeded) {
      throw CtlError(kExitAborted, "the excitation did not succeed: " + outcome.reason_text);
    }
    if (!o.csv.empty()) rec.write_csv(o.csv);

    // The excitation's samples in stretches of one sample per period: a missed tick is physics
    // under a held torque that the recording did not see, so the fit starts anew after it.
    const double duration = t.points.back().time_from_start;
    const auto& rows = rec.rows();
    std::vector<std::size_t> picked;  // row indices inside the excitation
    for (std::size_t k = 0; k < rows.size(); ++k) {
      const double tt = static_cast<double>(rows[k].monotonic_ns - start_mono) * 1e-9;
      if (tt >= 0.0 && tt <= duration) picked.push_back(k);
    }
    // A link encoder's reading is used where every sample has one (an estimate, made from the
    // stiffness being identified, is not data).
    bool measured = !picked.empty();
    for (std::size_t k : picked) {
      measured = measured && rows[k].link_source.size() > col &&
                 rows[k].link_source[col] == static_cast<std::uint8_t>(tick::LinkSource::kMeasured);
    }
    identify::JointRecording r;
    r.period_s = static_cast<double>(period_ns) * 1e-9;
    // Consecutive ticks k, k+1 whose stamps are m periods apart (2 ≤ m ≤ kMaxFill): missed
    // periods over which the drive held the torque it reports at k+1, while its position moved
    // on. They are filled (position interpolated, torque held) and the fit leaves them out; a tick
    // gap (a record lost) or a longer stall starts a new stretch.
    constexpr std::int64_t kMaxFill = 20;
    auto periods_between = [&](std::size_t a, std::size_t b) -> std::int64_t {
      if (rows[b].tick != rows[a].tick + 1) return 0;
      const std::int64_t d = rows[b].monotonic_ns - rows[a].monotonic_ns;
      if (d % period_ns != 0) return 0;
      const std::int64_t m = d / period_ns;
      return m >= 1 && m <= kMaxFill ? m : 0;
    };
    std::size_t run = 0;
    for (std::size_t i = 0; i + 1 < picked.size(); ++i) {
      const std::size_t k = picked[i], next = picked[i + 1];
      const std::int64_t m = periods_between(k, next);
      // The drive reports at k+1 the torque it applied over [k, k+1): a sample whose next one
      // is missing has no torque and ends its stretch.
      if (m == 0) {
        if (run > 0) ++result.gaps;
        run = 0;
        continue;
      }
      if (run == 0 && !r.motor_position.empty()) r.breaks.push_back(r.motor_position.size());
      const double q0 = rows[k].position[col], q1 = rows[next].position[col];
      const double l0 = measured ? rows[k].link_position[col] : 0.0;
      const double l1 = measured ? rows[next].link_position[col] : 0.0;
      for (std::int64_t f = 0; f < m; ++f) {
        const double a = static_cast<double>(f) / static_cast<double>(m);
        if (f > 0) r.filled.push_back(r.motor_position.size());
        r.motor_position.push_back(q0 + a * (q1 - q0));
        r.torque.push_back(rows[next].effort[col]);
        if (measured) r.link_position.push_back(l0 + a * (l1 - l0));
      }
      if (m > 1) ++result.filled_periods;
      ++run;
      result.gap_free_samples = std::max(result.gap_free_samples, run);
    }
    result.stretches = r.breaks.size() + 1;
    try {
      result.estimate = identify::estimate_stiffness(r, o.fit);
    } catch (const std::invalid_argument& e) {
      // Too few samples left once the missed ticks are taken out: the machine's, not the arm's.
      char buf[200];
      std::snprintf(buf, sizeof buf,
                    " (%zu late ticks filled, %zu lost records or long stalls in %.1f s; record "
                    "from the reliable stream, --reliable, on a machine that keeps the period)",
                    result.filled_periods, result.gaps, duration);
      throw CtlError(kExitAborted, e.what() + std::string(buf));
    } catch (const std::exception& e) {
      throw CtlError(kExitError, e.what());
    }
  } catch (...) {
    ensure_mode(c, before.mode);
    throw;
  }
  ensure_mode(c, before.mode);
  return result;
}

}  // namespace trocar::ctl
