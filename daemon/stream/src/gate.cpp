#include "trocar/stream/gate.hpp"

#include <cmath>
#include <utility>

#include "trocar/base/joint_checks.hpp"
#include "trocar/trajectory/trajectory.hpp"

namespace trocar::stream {
namespace {

using base::format_value;

// Consoles whose last sequence number is remembered (a console that comes back after this many
// others starts its numbering check afresh).
constexpr std::size_t kRememberedConsoles = 64;

// Rounding slack of the step checks (a console sampling exactly at a limit passes).
constexpr double kSlack = 1e-9;

std::string quoted(const std::string& s) { return "'" + s + "'"; }

// Milliseconds to the microsecond, for the texts.
std::string ms(double seconds) { return format_value(std::round(seconds * 1e6) / 1e3); }

std::uint16_t code(trajectory::Reason r) { return static_cast<std::uint16_t>(r); }

}  // namespace

StreamGate::StreamGate(const StreamConfig& config, const trajectory::TrajectoryLimits& limits,
                       double period_s)
    : config_(config),
      limits_(limits),
      n_(limits.joints.size()),
      period_s_(period_s),
      column_(limits.joints.size(), -1) {
  if (n_ > kMaxJoints) {
    base::fail_config("trajectory.joints", std::to_string(n_),
                      "joints: a stream carries at most " + std::to_string(kMaxJoints));
  }
  for (std::size_t j = 0; j < n_; ++j) index_[limits.joints[j].name] = j;
}

Verdict StreamGate::refuse(std::uint16_t c, std::string text) {
  ++counters_.refused;
  return Verdict{c, std::move(text)};
}

Verdict StreamGate::check_joints(const StreamInput& in) {
  const std::size_t m = in.names.size();
  if (m != n_) {
    return refuse(reason_code(StreamReason::kWrongJoints),
                  std::string("wrong_joints: name: ") + std::to_string(m) +
                      " names for the arm's " + std::to_string(n_) +
                      " joints (a stream names every joint)");
  }
  std::fill(column_.begin(), column_.end(), -1);
  for (std::size_t c = 0; c < m; ++c) {
    const auto it = index_.find(in.names[c]);
    if (it == index_.end()) {
      return refuse(code(trajectory::Reason::kUnknownJoint),
                    "unknown_joint: name[" + std::to_string(c) + "]: " + quoted(in.names[c]) +
                        " is not a joint of this arm");
    }
    if (column_[it->second] >= 0) {
      return refuse(code(trajectory::Reason::kDuplicateJoint),
                    "duplicate_joint: name[" + std::to_string(c) + "]: " + quoted(in.names[c]) +
                        " is also name[" + std::to_string(column_[it->second]) + "]");
    }
    column_[it->second] = static_cast<int>(c);
  }
  // position: one per name; velocity and effort: empty or one per name.
  const std::vector<double>* fields[] = {&in.position, &in.velocity, &in.effort};
  const char* names[] = {"position", "velocity", "effort"};
  for (int f = 0; f < 3; ++f) {
    const std::size_t got = fields[f]->size();
    if (got == m || (f > 0 && got == 0)) continue;
    return refuse(code(trajectory::Reason::kSizeMismatch),
                  std::string("size_mismatch: ") + names[f] + ": " + std::to_string(got) +
                      " values for " + std::to_string(m) + " names" +
                      (f == 0 ? "" : " (empty or one per name)"));
  }
  return {};
}

Verdict StreamGate::check_values(const StreamInput& in, StreamSample& out) {
  out.has_velocity = !in.velocity.empty();
  out.has_effort = !in.effort.empty();
  for (std::size_t j = 0; j < n_; ++j) {
    const auto c = static_cast<std::size_t>(column_[j]);
    const trajectory::JointLimits& l = limits_.joints[j];
    const double p = in.position[c];
    const double v = out.has_velocity ? in.velocity[c] : 0.0;
    const double e = out.has_effort ? in.effort[c] : 0.0;
    if (!std::isfinite(p) || !std::isfinite(v) || !std::isfinite(e)) {
      const char* field = !std::isfinite(p)   ? "position"
                          : !std::isfinite(v) ? "velocity"
                                              : "effort";
      const double bad = !std::isfinite(p) ? p : !std::isfinite(v) ? v : e;
      return refuse(code(trajectory::Reason::kNonFinite),
                    std::string("non_finite: ") + field + "[" + std::to_string(c) + "] (" +
                        quoted(l.name) + "): " + format_value(bad));
    }
    if (p < l.min_position || p > l.max_position) {
      return refuse(code(trajectory::Reason::kPositionLimit),
                    "position_limit: position[" + std::to_string(c) + "] (" + quoted(l.name) +
                        "): " + format_value(p) + " is outside the soft limits [" +
                        format_value(l.min_position) + ", " + format_value(l.max_position) + "]");
    }
    if (std::abs(v) > l.max_velocity) {
      return refuse(reason_code(StreamReason::kVelocityStep),
                    "velocity_step: velocity[" + std::to_string(c) + "] (" + quoted(l.name) +
                        "): |" + format_value(v) + "| is above max_velocity " +
                        format_value(l.max_velocity));
    }
    out.position[j] = p;
    out.velocity[j] = v;
    out.effort[j] = e;
  }
  return {};
}

Verdict StreamGate::check_step(const StreamSample& s) {
  // Against the owner's last accepted sample of the same stream: the step must be one the joint
  // can make in the time between their stamps.
  const double dt = static_cast<double>(s.stamp_ns - last_.stamp_ns) * 1e-9;
  if (!(dt > 0.0)) {
    return refuse(reason_code(StreamReason::kOutOfSequence),
                  "out_of_sequence: stamp: " + ms(dt) +
                      " ms after the previous sample's (sequence_number " +
                      std::to_string(last_.sequence) + "); stamps must increase");
  }
  for (std::size_t j = 0; j < n_; ++j) {
    const trajectory::JointLimits& l = limits_.joints[j];
    const auto c = static_cast<std::size_t>(column_[j]);
    const double step_velocity = (s.position[j] - last_.position[j]) / dt;
    if (std::abs(step_velocity) > l.max_velocity * (1.0 + kSlack)) {
      return refuse(reason_code(StreamReason::kVelocityStep),
                    "velocity_step: position[" + std::to_string(c) + "] (" + quoted(l.name) +
                        "): a step of " + format_value(s.position[j] - last_.position[j]) + " in " +
                        ms(dt) + " ms needs " + format_value(std::abs(step_velocity)) +
                        ", above max_velocity " + format_value(l.max_velocity));
    }
    // The step as a whole: from the previous sample's position and velocity, where the sample
    // may lie. interpolate: within what max_acceleration reaches in the time between them,
    // |p − (p₀ + v₀·dt)| ≤ ½·a_max·dt², dt at most the stream's own spacing (its last step, or
    // before it has one the spacing of its first two samples received), so a sample after
    // refused ones cannot use the gap. servo applies each sample at one tick, and θd then steps
    // by this drift: at most half of what max_velocity leaves of a tick's step at the sample's
    // speed (or ½·a_max·T², whichever is more), so θd never steps by more than max_velocity·T.
    double judged = std::min(dt, last_step_s_ > 0.0 ? last_step_s_
                                 : spacing_s_ > 0.0 ? spacing_s_
                                                    : dt);
    if (s.kind == StreamKind::kServo) judged = std::min(judged, period_s_);
    const double drift = s.position[j] - (last_.position[j] + last_.velocity[j] * dt);
    double reach = 0.5 * l.max_acceleration * judged * judged;
    if (s.kind == StreamKind::kServo) {
      const double spare = l.max_velocity - std::min(std::abs(s.velocity[j]), l.max_velocity);
      reach = std::max(reach, 0.5 * spare * period_s_);
    }
    reach = reach * (1.0 + 1e-6) + 1e-12;
    if (std::abs(drift) > reach) {
      return refuse(reason_code(StreamReason::kAccelerationStep),
                    "acceleration_step: position[" + std::to_string(c) + "] (" + quoted(l.name) +
                        "): " + format_value(s.position[j]) + " is " +
                        format_value(std::abs(drift)) + " from where the previous sample's " +
                        "velocity " + format_value(last_.velocity[j]) + " leads in " + ms(dt) +
                        " ms, more than the step allows (" + format_value(reach) +
                        ", max_acceleration " + format_value(l.max_acceleration) + ")");
    }
    // The velocity change: of the given velocities, else of the estimated ones (check() made
    // them, the second sample's from the first's velocity), over at most the stream's spacing.
    {
      const double v_now = s.velocity[j];
      const double v_before = last_.velocity[j];
      const double accel = (v_now - v_before) / judged;
      if (std::abs(accel) > l.max_acceleration * (1.0 + kSlack)) {
        return refuse(reason_code(StreamReason::kAccelerationStep),
                      "acceleration_step: position[" + std::to_string(c) + "] (" + quoted(l.name) +
                          "): the velocity changes from " + format_value(v_before) + " to " +
                          format_value(v_now) + " in " + ms(dt) +
                          " ms: " + format_value(std::abs(accel)) + ", above max_acceleration " +
                          format_value(l.max_acceleration));
      }
    }
  }
  return {};
}

Verdict StreamGate::check_stoppable(const StreamSample& s) {
  // If the stream went quiet right after this sample, the follower would carry it on for up to
  // the deadline (at its velocity, which its acceleration may raise for kAccelerationPeriods by
  // up to max_acceleration·5T, never past max_velocity) and the arm would then brake within
  // max_acceleration (the follower's hold ramp covers 0.75·v²/a_max). Both must stay inside the
  // soft limits: a sample whose coasting and braking would leave them is refused, so no stream can
  // carry the set point out.
  const double coast_s = config_.deadline_s + 2.0 * period_s_;
  for (std::size_t j = 0; j < n_; ++j) {
    const trajectory::JointLimits& l = limits_.joints[j];
    const auto c = static_cast<std::size_t>(column_[j]);
    const double v = s.has_velocity ? s.velocity[j] : 0.0;
    const double speed = std::min(
        std::abs(v) + l.max_acceleration * kAccelerationPeriods * period_s_, l.max_velocity);
    const double reach = speed * coast_s + 0.75 * speed * speed / l.max_acceleration;
    const double p = s.position[j] + (v >= 0.0 ? reach : -reach);
    if (v != 0.0 && (p > l.max_position || p < l.min_position)) {
      return refuse(
          code(trajectory::Reason::kPositionLimit),
          "position_limit: position[" + std::to_string(c) + "] (" + quoted(l.name) + "): at " +
              format_value(v) + " the set point could not stop inside the soft " + "limits [" +
              format_value(l.min_position) + ", " + format_value(l.max_position) +
              "] if the stream went quiet now (it would " + "reach " + format_value(p) + ")");
    }
  }
  return {};
}

Verdict StreamGate::check(const StreamInput& in, bool torque_on, StreamSample& out) {
  ++counters_.received;
  if (!owner_.empty() && in.console_id != owner_) {
    return refuse(reason_code(StreamReason::kNotOwner),
                  "not_owner: console_id: " + quoted(in.console_id) + " — console " +
                      quoted(owner_) + " owns this arm's stream; wait until it ends");
  }
  if (!torque_on) {
    return refuse(reason_code(StreamReason::kNotEnabled),
                  "not_enabled: the arm's torque is off; enable it before streaming");
  }
  if (in.sequence == 0) {
    return refuse(reason_code(StreamReason::kOutOfSequence),
                  "out_of_sequence: sequence_number: 0 (numbers start at 1)");
  }
  auto last_seq = last_sequence_.find(in.console_id);
  if (last_seq != last_sequence_.end() && in.sequence <= last_seq->second.accepted) {
    return refuse(reason_code(StreamReason::kOutOfSequence),
                  "out_of_sequence: sequence_number: " + std::to_string(in.sequence) +
                      " is not above the console's last accepted " +
                      std::to_string(last_seq->second.accepted));
  }
  if (last_seq == last_sequence_.end()) {
    if (last_sequence_.size() >= kRememberedConsoles) {
      // Never the owner's entry: its stream's order must hold.
      auto victim = last_sequence_.begin();
      if (victim->first == owner_) ++victim;
      last_sequence_.erase(victim);
    }
    last_seq = last_sequence_.emplace(in.console_id, ConsoleSequence{}).first;
  }
  // Received in order: numbers between the owner's last received and this one never came.
  ConsoleSequence& sequence = last_seq->second;
  if (have_last_ && in.console_id == owner_ && sequence.received != 0 &&
      in.sequence > sequence.received + 1) {
    counters_.skipped += in.sequence - sequence.received - 1;
  }
  sequence.received = std::max(sequence.received, in.sequence);
  if (Verdict v = check_joints(in); !v.ok()) return v;
  StreamSample s;
  s.kind = in.kind;
  s.sequence = in.sequence;
  s.stamp_ns = in.stamp_ns;
  s.received_ns = in.received_ns;
  if (Verdict v = check_values(in, s); !v.ok()) return v;
  // After the sample's shape and values: a malformed sample is refused for what is wrong with it
  // however late it came (the console learns that first). The difference in double: of two
  // arbitrary int64 times it can overflow int64 (undefined, and wrapped it makes a stamp 2^64 ns
  // old look a few ms ahead).
  const double age_s =
      (static_cast<double>(in.received_ns) - static_cast<double>(in.stamp_ns)) * 1e-9;
  // Never older than the deadline either: servo extrapolates a sample from its stamp for at
  // most the deadline, and one older than that would be carried less far than its age, so the
  // next, fresher sample would make θd jump.
  const double max_age_s = std::min(config_.max_age_s, config_.deadline_s);
  if (age_s > max_age_s || -age_s > config_.max_lead_s) {
    return refuse(reason_code(StreamReason::kStale),
                  "stale: stamp: the sample is " + ms(age_s) +
                      " ms old when taken (allowed: " + ms(-config_.max_lead_s) + " to " +
                      ms(max_age_s) + " ms; the console and the daemon need one clock)");
  }

  const bool new_stream = owner_.empty() || in.kind != kind_;
  const bool given_velocity = s.has_velocity;
  if (!new_stream && have_last_) {
    const double dt = static_cast<double>(s.stamp_ns - last_.stamp_ns) * 1e-9;
    if (spacing_s_ == 0.0 && !have_before_last_ && dt > 0.0) spacing_s_ = dt;
    if (dt > 0.0) {
      // servo extrapolates with a velocity and an acceleration, and the step check bounds the
      // acceleration of either kind. Without velocities given, the
      // step's mean velocity belongs to its middle: with the change since the previous step's
      // middle it gives the acceleration, and carried half a step on, the velocity at the stamp.
      for (std::size_t j = 0; j < n_; ++j) {
        if (given_velocity) {
          s.acceleration[j] = (s.velocity[j] - last_.velocity[j]) / dt;
          continue;
        }
        const double mean = (s.position[j] - last_.position[j]) / dt;
        double accel = 0.0;
        if (have_before_last_) {
          const double dt_before =
              static_cast<double>(last_.stamp_ns - before_last_.stamp_ns) * 1e-9;
          const double mean_before = (last_.position[j] - before_last_.position[j]) / dt_before;
          accel = (mean - mean_before) / (0.5 * (dt + dt_before));
        } else {
          // The stream's second sample: from the first's velocity (0, or the one it gave) to
          // this mean over the step is a constant acceleration of 2·(mean − v₀)/dt.
          accel = 2.0 * (mean - last_.velocity[j]) / dt;
        }
        s.acceleration[j] = accel;
        s.velocity[j] = mean + 0.5 * accel * dt;
      }
    }
    if (Verdict v = check_step(s); !v.ok()) return v;
  }
  if (!given_velocity && in.kind == StreamKind::kServo) {
    // The estimate counts as a velocity for the RT side (a first sample's is 0).
    s.has_velocity = true;
  }
  if (in.kind == StreamKind::kServo) {
    if (Verdict v = check_stoppable(s); !v.ok()) return v;
  }

  // Accepted.
  before_.began_stream = new_stream;
  before_.last_step_s = last_step_s_;
  if (new_stream) {
    before_.owner = owner_;
    before_.stream = stream_;
    before_.kind = kind_;
    before_.have_last = have_last_;
    before_.last = last_;
    before_.before_last = before_last_;
    before_.have_before_last = have_before_last_;
    before_.spacing_s = spacing_s_;
    // A first sample, or the owner switching servo ↔ interpolate: a new stream, which the RT
    // side starts only within the capture tolerance.
    owner_ = in.console_id;
    kind_ = in.kind;
    stream_ = next_stream_++;
    have_last_ = false;
    have_before_last_ = false;
    spacing_s_ = 0.0;
  }
  s.stream = stream_;
  last_step_s_ =
      have_last_ && !new_stream ? static_cast<double>(s.stamp_ns - last_.stamp_ns) * 1e-9 : 0.0;
  before_last_ = last_;
  have_before_last_ = have_last_;
  last_ = s;
  have_last_ = true;
  before_.console = in.console_id;
  before_.accepted_sequence = sequence.accepted;
  sequence.accepted = in.sequence;
  ++counters_.accepted;
  out = s;
  return {};
}

void StreamGate::unaccept() {
  if (!have_last_) return;
  if (before_.began_stream) {
    owner_ = before_.owner;
    stream_ = before_.stream;
    kind_ = before_.kind;
    have_last_ = before_.have_last;
    last_ = before_.last;
    before_last_ = before_.before_last;
    have_before_last_ = before_.have_before_last;
    spacing_s_ = before_.spacing_s;
    before_.began_stream = false;
  } else {
    last_ = before_last_;
    have_last_ = have_before_last_;
    have_before_last_ = false;
  }
  last_step_s_ = before_.last_step_s;
  // The console may send the same number again (it was refused); it stays received, so a gap
  // before it is not counted twice.
  if (const auto it = last_sequence_.find(before_.console); it != last_sequence_.end()) {
    it->second.accepted = before_.accepted_sequence;
  }
  --counters_.accepted;
  ++counters_.refused;
}

void StreamGate::ended(std::uint32_t stream) {
  if (stream != stream_ || stream == 0) return;
  owner_.clear();
  stream_ = 0;
  have_last_ = false;
  have_before_last_ = false;
}

}  // namespace trocar::stream
