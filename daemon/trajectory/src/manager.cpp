#include "trocar/trajectory/manager.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <utility>

namespace trocar::trajectory {
namespace {

std::size_t ring_capacity(std::size_t at_least) {
  return std::bit_ceil(std::max<std::size_t>(at_least, 2));
}

DesiredSnapshot empty_snapshot(std::size_t joints) {
  DesiredSnapshot s;
  s.joints.assign(joints, JointState{});
  s.holding.assign(joints, 1);
  s.rest.assign(joints, JointState{});
  return s;
}

std::int64_t to_ns(double seconds) noexcept { return std::llround(seconds * 1e9); }

}  // namespace

const char* to_string(OutcomeKind kind) noexcept {
  switch (kind) {
    case OutcomeKind::kRejected:
      return "rejected";
    case OutcomeKind::kSucceeded:
      return "succeeded";
    case OutcomeKind::kAborted:
      return "aborted";
    case OutcomeKind::kReplaced:
      return "replaced";
    case OutcomeKind::kCancelled:
      return "cancelled";
  }
  return "invalid";
}

std::span<const JointState> stitch_origin(const DesiredSnapshot& snapshot) noexcept {
  if (snapshot.tick == 0) return {};
  return snapshot.rest;
}

TrajectoryManager::TrajectoryManager(const TrajectoryLimits& limits)
    : limits_((validate(limits), limits)),
      joints_(limits.joints.size()),
      // Commands: one submit per slot plus room for cancels.
      commands_(ring_capacity(2 * limits.submission_slots + 8)),
      // Outcomes: at most one per slot is ever queued (slots are reused only after draining).
      outcomes_(ring_capacity(limits.submission_slots)),
      snapshot_(empty_snapshot(limits.joints.size())),
      slot_busy_(limits.submission_slots, 0),
      current_(joints_),
      stitch_(joints_),
      stitch_try_(joints_),
      stitch_from_(joints_),
      stitch_delay_(joints_, 0.0),
      stitch_delay_try_(joints_, 0.0),
      releasing_(joints_, 0),
      releasing_try_(joints_, 0),
      hold_(joints_),
      hold_start_ns_(joints_, 0),
      holding_(joints_, 1) {
  slots_.reserve(limits.submission_slots);
  for (std::size_t i = 0; i < limits.submission_slots; ++i) {
    slots_.emplace_back(limits.max_points, joints_);
  }
}

// ---------------------------------------------------------------- non-RT side

void TrajectoryManager::drain() {
  Outcome o;
  while (outcomes_.try_pop(o)) {
    slot_busy_[o.slot] = 0;
    outbox_.push_back(o);
  }
}

SubmitResult TrajectoryManager::submit(const JointTrajectory& trajectory) {
  drain();
  SubmitResult result;
  result.id = next_id_++;
  const auto free_slot = std::find(slot_busy_.begin(), slot_busy_.end(), std::uint8_t{0});
  if (free_slot == slot_busy_.end()) {
    result.violation.reason = Reason::kBusy;
    result.text = trocar::trajectory::describe(result.violation, limits_, trajectory.joint_names);
    return result;
  }
  const auto slot = static_cast<std::size_t>(free_slot - slot_busy_.begin());
  // Check the stitch against the last published state only for an immediate start: for a future
  // start the state at that instant is not known yet (the RT side checks it then).
  std::span<const JointState> start;
  if (!trajectory.start_time_ns.has_value()) {
    start = stitch_origin(desired_snapshot());
  }
  Plan& plan = slots_[slot];
  result.violation = prepare(trajectory, limits_, start, plan);
  if (!result.violation.ok()) {
    result.text = trocar::trajectory::describe(result.violation, limits_, trajectory.joint_names);
    return result;
  }
  plan.set_id(result.id);
  if (!commands_.try_push(Command{CommandKind::kSubmit, static_cast<std::uint32_t>(slot)})) {
    result.violation = Violation{};
    result.violation.reason = Reason::kBusy;
    result.text = trocar::trajectory::describe(result.violation, limits_, trajectory.joint_names);
    return result;
  }
  slot_busy_[slot] = 1;
  result.accepted = true;
  return result;
}

bool TrajectoryManager::cancel() { return commands_.try_push(Command{CommandKind::kCancel, 0}); }

bool TrajectoryManager::poll(Outcome& out) {
  drain();
  if (outbox_.empty()) return false;
  out = outbox_.front();
  outbox_.pop_front();
  return true;
}

std::string TrajectoryManager::describe(const Outcome& outcome) const {
  std::string text = "trajectory " + std::to_string(outcome.id) + " " + to_string(outcome.kind);
  if (!outcome.violation.ok()) {
    text += ": " + trocar::trajectory::describe(outcome.violation, limits_);
  }
  return text;
}

const DesiredSnapshot& TrajectoryManager::desired_snapshot() {
  snapshot_.refresh();
  return snapshot_.front();
}

// ---------------------------------------------------------------- RT side

double TrajectoryManager::since_start(std::int64_t now_ns) const noexcept {
  return static_cast<double>(now_ns - active_start_ns_) * 1e-9;
}

std::uint64_t TrajectoryManager::active_id() const noexcept {
  return active_ >= 0 ? slots_[static_cast<std::size_t>(active_)].id() : 0;
}

bool TrajectoryManager::at_rest() const noexcept {
  if (active_ >= 0) return false;
  for (std::size_t j = 0; j < joints_; ++j) {
    // Not holding without an active trajectory: another source drives it (follow()).
    if (!holding_[j]) return false;
    if (last_now_ns_ - hold_start_ns_[j] < to_ns(hold_[j].duration)) return false;
  }
  return true;
}

void TrajectoryManager::finish(int& slot, OutcomeKind kind, const Violation& violation) noexcept {
  if (slot < 0) return;
  Outcome o;
  o.id = slots_[static_cast<std::size_t>(slot)].id();
  o.kind = kind;
  o.violation = violation;
  o.slot = static_cast<std::uint32_t>(slot);
  // Cannot fail: at most one outcome per slot is queued and the ring holds one per slot.
  outcomes_.try_push(o);
  slot = -1;
}

void TrajectoryManager::hold_from_current(std::int64_t now_ns, bool only_followed) noexcept {
  for (std::size_t j = 0; j < joints_; ++j) {
    if (holding_[j] && only_followed) continue;
    hold_[j] = stop(current_[j], limits_.joints[j].max_acceleration);
    hold_start_ns_[j] = now_ns;
    holding_[j] = 1;
  }
}

void TrajectoryManager::stop_all(OutcomeKind kind, Reason reason, std::int64_t now_ns) noexcept {
  Violation v;
  v.reason = reason;
  finish(pending_, kind, v);
  if (active_ >= 0) finish(active_, kind, v);
  // Every joint not yet holding (driven by the trajectory, or by another source) brakes now.
  hold_from_current(now_ns, true);
  phase_ = Phase::kIdle;
}

void TrajectoryManager::activate(int slot, std::int64_t now_ns) noexcept {
  const Plan& plan = slots_[static_cast<std::size_t>(slot)];
  // A joint on its hold ramp starts from where the ramp comes to rest, once it has: a stitch from
  // mid-ramp would start braking at max_acceleration, and the quintic to point 0 can overshoot
  // the soft limits with that. When every joint it names holds, the whole trajectory waits for
  // the last ramp (its stitches are then the ones submit() checked); else the joints it takes
  // over from the replaced trajectory start now, and each ramping one when its ramp ends.
  bool from_rest = true;
  for (std::size_t j = 0; j < joints_; ++j) {
    if (plan.follows(j) && !holding_[j]) from_rest = false;
  }
  std::int64_t delay_ns = 0;
  for (std::size_t j = 0; j < joints_; ++j) {
    stitch_from_[j] = current_[j];
    stitch_delay_try_[j] = 0.0;
    releasing_try_[j] = 0;
    if (!plan.follows(j) || !holding_[j]) continue;
    const std::int64_t remaining_ns =
        std::max<std::int64_t>(0, hold_start_ns_[j] + to_ns(hold_[j].duration) - now_ns);
    if (from_rest) {
      stitch_from_[j] = hold_[j].end();
      releasing_try_[j] = 1;
      delay_ns = std::max(delay_ns, remaining_ns);
    } else if (static_cast<double>(remaining_ns) * 1e-9 < plan.time(0)) {
      stitch_from_[j] = hold_[j].end();
      releasing_try_[j] = 1;
      stitch_delay_try_[j] = static_cast<double>(remaining_ns) * 1e-9;
    }  // else: the ramp outlasts point 0's time; from the desired state now
  }
  Violation v = stitch(plan, stitch_from_, limits_, stitch_try_, stitch_delay_try_);
  if (!v.ok()) {
    finish(slot, OutcomeKind::kRejected, v);  // the active one (if any) goes on
    return;
  }
  finish(active_, OutcomeKind::kReplaced, Violation{});
  ++activations_;
  std::swap(stitch_, stitch_try_);  // pointer swaps, no allocation
  std::swap(stitch_delay_, stitch_delay_try_);
  std::swap(releasing_, releasing_try_);
  active_ = slot;
  active_start_ns_ = now_ns + delay_ns;
  cursor_ = 0;
  phase_ = Phase::kMoving;
  release_pending_ = false;
  for (std::size_t j = 0; j < joints_; ++j) {
    if (plan.follows(j)) {
      // A joint stitched from its ramp's rest keeps sampling the ramp until its stitch starts.
      if (releasing_[j]) {
        release_pending_ = true;
      } else {
        holding_[j] = 0;
      }
    } else if (!holding_[j]) {
      // Followed by the replaced trajectory, not by this one: bring it to rest.
      hold_[j] = stop(current_[j], limits_.joints[j].max_acceleration);
      hold_start_ns_[j] = now_ns;
      holding_[j] = 1;
    }
  }
}

void TrajectoryManager::sample(std::int64_t now_ns) noexcept {
  if (active_ >= 0 && phase_ == Phase::kMoving) {
    const Plan& plan = slots_[static_cast<std::size_t>(active_)];
    const double tau = since_start(now_ns);
    if (release_pending_) {
      // Joints stitched from their hold ramp's rest: the ramp has ended where the stitch begins.
      release_pending_ = false;
      for (std::size_t j = 0; j < joints_; ++j) {
        if (!releasing_[j]) continue;
        if (tau >= stitch_delay_[j]) {
          releasing_[j] = 0;
          holding_[j] = 0;
        } else {
          release_pending_ = true;
        }
      }
    }
    if (tau >= plan.end_time()) {
      // End reached: every followed joint continues from the spline's end state into a hold ramp
      // that starts exactly at the end instant (so p, v, a stay continuous).
      const std::int64_t end_ns = active_start_ns_ + to_ns(plan.end_time());
      for (std::size_t j = 0; j < joints_; ++j) {
        if (holding_[j]) continue;
        hold_[j] = stop(plan.end_state(j), limits_.joints[j].max_acceleration);
        hold_start_ns_[j] = end_ns;
        holding_[j] = 1;
      }
      phase_ = Phase::kSettling;
    } else {
      if (cursor_ >= plan.point_count() || (cursor_ > 0 && tau < plan.time(cursor_ - 1))) {
        cursor_ = 0;  // time went backwards: search again from the start
      }
      // cursor_ = index of the first point whose time is > tau (0: still on the stitch).
      while (cursor_ < plan.point_count() && tau >= plan.time(cursor_)) ++cursor_;
      for (std::size_t j = 0; j < joints_; ++j) {
        if (holding_[j]) continue;
        if (cursor_ == 0) {
          current_[j] = stitch_[j].at(tau - stitch_delay_[j]);
        } else {
          const std::size_t k = cursor_ - 1;
          current_[j] = plan.segment(k, j).at(tau - plan.time(k));
        }
      }
    }
  }
  for (std::size_t j = 0; j < joints_; ++j) {
    if (!holding_[j]) continue;
    current_[j] = hold_[j].at(static_cast<double>(now_ns - hold_start_ns_[j]) * 1e-9);
  }
}

UpdateStatus TrajectoryManager::update(std::int64_t now_ns,
                                       std::span<const double> measured_positions,
                                       std::span<JointState> desired) noexcept {
  if (measured_positions.size() != joints_ || desired.size() != joints_) {
    return UpdateStatus::kSizeMismatch;
  }
  if (!started_) {
    started_ = true;
    for (std::size_t j = 0; j < joints_; ++j) hold_start_ns_[j] = now_ns;
  }
  // 1. Where the present plan puts every joint now; everything that starts at this tick starts
  //    from this state, so the output is continuous whatever happens below.
  sample(now_ns);

  // 2. Commands from the non-RT side (bounded by the ring's capacity).
  Command command;
  while (commands_.try_pop(command)) {
    if (command.kind == CommandKind::kCancel) {
      stop_all(OutcomeKind::kCancelled, Reason::kNone, now_ns);
      continue;
    }
    const int slot = static_cast<int>(command.slot);
    const Plan& plan = slots_[command.slot];
    finish(pending_, OutcomeKind::kReplaced, Violation{});  // newest wins
    if (plan.start_ns() == Plan::kStartNow || plan.start_ns() <= now_ns) {
      activate(slot, now_ns);
    } else {
      pending_ = slot;
    }
  }

  // 3. A pending trajectory whose start has come.
  if (pending_ >= 0 && slots_[static_cast<std::size_t>(pending_)].start_ns() <= now_ns) {
    const int slot = pending_;
    pending_ = -1;
    activate(slot, now_ns);
  }

  // 4. Tolerances.
  if (active_ >= 0) {
    const Plan& plan = slots_[static_cast<std::size_t>(active_)];
    const double tau = since_start(now_ns);
    if (phase_ == Phase::kMoving) {
      for (std::size_t j = 0; j < joints_; ++j) {
        const double tol = plan.path_tolerance(j);
        if (!plan.follows(j) || tol <= 0.0) continue;
        const double error = std::abs(current_[j].position - measured_positions[j]);
        if (error > tol) {
          Violation v;
          v.reason = Reason::kPathTolerance;
          v.joint = static_cast<int>(j);
          v.value = error;
          v.limit = tol;
          v.time = tau;
          finish(active_, OutcomeKind::kAborted, v);
          hold_from_current(now_ns, true);
          phase_ = Phase::kIdle;
          break;
        }
      }
    } else if (phase_ == Phase::kSettling) {
      Violation worst;
      double worst_excess = 0.0;
      for (std::size_t j = 0; j < joints_; ++j) {
        const double tol = plan.goal_tolerance(j);
        if (!plan.follows(j) || tol <= 0.0) continue;
        const double goal = plan.knot(plan.point_count() - 1, j).position;
        const double error = std::abs(goal - measured_positions[j]);
        if (!(error <= tol) && error - tol >= worst_excess) {
          worst_excess = error - tol;
          worst.reason = Reason::kGoalTolerance;
          worst.joint = static_cast<int>(j);
          worst.value = error;
          worst.limit = tol;
          worst.time = tau;
        }
      }
      if (worst.ok()) {
        finish(active_, OutcomeKind::kSucceeded, Violation{});
        phase_ = Phase::kIdle;
      } else if (tau > plan.end_time() + plan.goal_time_tolerance()) {
        finish(active_, OutcomeKind::kAborted, worst);
        phase_ = Phase::kIdle;
      }
    }
  }

  // 5. Output.
  for (std::size_t j = 0; j < joints_; ++j) desired[j] = current_[j];
  last_now_ns_ = now_ns;
  ++ticks_;
  publish();
  return UpdateStatus::kOk;
}

void TrajectoryManager::publish() noexcept {
  DesiredSnapshot& back = snapshot_.back();
  for (std::size_t j = 0; j < joints_; ++j) {
    back.joints[j] = current_[j];
    back.holding[j] = holding_[j];
    back.rest[j] = holding_[j] ? hold_[j].end() : current_[j];
  }
  back.tick = ticks_;
  snapshot_.publish();
}

void TrajectoryManager::reset(std::span<const double> positions) noexcept {
  if (positions.size() != joints_) return;
  Violation v;
  v.reason = Reason::kStopped;
  finish(pending_, OutcomeKind::kAborted, v);
  finish(active_, OutcomeKind::kAborted, v);
  phase_ = Phase::kIdle;
  for (std::size_t j = 0; j < joints_; ++j) {
    current_[j] = JointState{positions[j], 0.0, 0.0};
    hold_[j] = constant(positions[j]);
    hold_start_ns_[j] = last_now_ns_;
    holding_[j] = 1;
  }
  publish();
}

// Both publish, as reset() does: a submit() before the next update() then checks its stitch
// against the hold, not against the motion it stopped.
void TrajectoryManager::abort_all(Reason reason) noexcept {
  stop_all(OutcomeKind::kAborted, reason, last_now_ns_);
  publish();
}

void TrajectoryManager::cancel_all() noexcept {
  stop_all(OutcomeKind::kCancelled, Reason::kNone, last_now_ns_);
  publish();
}

void TrajectoryManager::follow(std::span<const JointState> external) noexcept {
  if (external.size() != joints_) return;
  finish(pending_, OutcomeKind::kReplaced, Violation{});
  finish(active_, OutcomeKind::kReplaced, Violation{});
  phase_ = Phase::kIdle;
  release_pending_ = false;
  // Not holding and no active trajectory: sample() leaves these joints where the source put them,
  // a trajectory's activation stitches from there and a stop holds from there.
  for (std::size_t j = 0; j < joints_; ++j) {
    current_[j] = external[j];
    holding_[j] = 0;
  }
  publish();
}

void TrajectoryManager::release(std::int64_t now_ns) noexcept {
  if (active_ >= 0) return;  // a trajectory took over from the source: it drives them
  hold_from_current(now_ns, true);
  publish();
}

}  // namespace trocar::trajectory
