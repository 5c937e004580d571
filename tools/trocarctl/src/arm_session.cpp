#include "trocar/ctl/arm_session.hpp"

#include <chrono>
#include <cstdio>
#include <thread>

namespace trocar::ctl {

void ensure_enabled(Client& c) {
  dds::ArmState s = c.wait_status(c.options().timeout_s);
  if (s.state == dds::SupervisorState::kFault || s.state == dds::SupervisorState::kEstop) {
    throw CtlError(kExitAborted, std::string("the arm is ") + dds::to_string(s.state) +
                                     (s.faults.empty() ? "" : ": " + s.faults.front().text) +
                                     " (trocarctl reset, then run again)");
  }
  if (s.state == dds::SupervisorState::kDisabled) {
    const dds::Reply r = c.command(dds::CommandKind::kEnable);
    if (r.outcome == dds::Outcome::kRejected) {
      throw CtlError(kExitRejected, "enable rejected: " + r.reason_text);
    }
  }
  if (!c.wait_status_until(
          [](const dds::ArmState& a) { return a.state == dds::SupervisorState::kEnabled; },
          c.options().timeout_s + 5.0)) {
    throw CtlError(kExitAborted, "the arm did not become enabled");
  }
}

void ensure_mode(Client& c, control::ControlMode mode) {
  const dds::ArmState s = c.wait_status(c.options().timeout_s);
  if (s.mode == mode) return;
  const dds::Reply r = c.command(dds::CommandKind::kSetMode, mode);
  if (r.outcome == dds::Outcome::kRejected) {
    throw CtlError(kExitRejected,
                   std::string("mode ") + mode_name(mode) + " rejected: " + r.reason_text);
  }
  if (!c.wait_status_until([&](const dds::ArmState& a) { return a.mode == mode; }, 5.0)) {
    throw CtlError(kExitAborted, std::string("the arm did not switch to ") + mode_name(mode));
  }
  // The bumpless transfer fades over mode_blend_cycles (0.2 s in the sim config).
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
}

dds::Reply follow_recording(Client& c, Recorder& rec, const trajectory::JointTrajectory& t,
                            const std::string& what) {
  rec.poll();
  rec.clear();
  const std::string id = c.send(t);
  const double duration = t.points.empty() ? 0.0 : t.points.back().time_from_start;
  std::fprintf(stderr, "trocarctl: %s: trajectory %s sent, %zu points, %.1f s\n", what.c_str(),
               id.c_str(), t.points.size(), duration);
  std::optional<dds::Reply> first = c.next_status(id, c.options().timeout_s);
  if (!first) throw CtlError(kExitNoDaemon, "no TrajectoryStatus for " + id);
  if (first->outcome == dds::Outcome::kRejected) {
    throw CtlError(kExitRejected, "trajectory rejected: " + first->reason_text);
  }
  // Its start may lie ahead (start_time_ns); the outcome comes at the end, 30 s of slack.
  const std::int64_t now = monotonic_ns();
  const std::int64_t lead_ns =
      t.start_time_ns && *t.start_time_ns > now ? *t.start_time_ns - now : 0;
  const std::int64_t give_up =
      monotonic_ns() + lead_ns + static_cast<std::int64_t>((duration + 30.0) * 1e9);
  dds::Reply final_status = *first;
  while (final_status.outcome == dds::Outcome::kAccepted) {
    rec.poll();
    if (auto r = c.next_status(id, 0.02); r && !is_duplicate_refusal(*r)) final_status = *r;
    if (monotonic_ns() > give_up) {
      throw CtlError(kExitAborted, "trajectory " + id + " had no outcome in time");
    }
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  rec.poll();
  return final_status;
}

}  // namespace trocar::ctl
