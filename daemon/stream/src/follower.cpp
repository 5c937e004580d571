#include "trocar/stream/follower.hpp"

#include <algorithm>
#include <cmath>

namespace trocar::stream {
namespace {

// The filter integrates in steps of at most kFilterStep/ω (ω·h ≤ 0.25: explicit integration of
// the triple pole at −ω is then stable with a wide margin) and at most this many per tick; a
// tick later than that (a stall of ~0.4 s at the default bandwidth) integrates what it can.
constexpr int kMaxFilterSubsteps = 512;
constexpr double kFilterStep = 0.25;

// Events the RT side can hold for the service thread (a refusal per sample at worst: four rings'
// worth of samples between two drains).
std::size_t event_capacity(std::size_t ring) { return 4 * ring; }

}  // namespace

StreamFollower::StreamFollower(const StreamConfig& config,
                               const trajectory::TrajectoryLimits& limits, double period_s)
    : config_((validate(config, period_s, limits), config)),
      n_(limits.joints.size()),
      deadline_ns_(std::llround(config.deadline_s * 1e9)),
      delay_ns_(std::llround(config.interpolate_delay_s * 1e9)),
      omega_(2.0 * M_PI * config.interpolate_bandwidth_hz),
      samples_(config.ring),
      events_(event_capacity(config.ring)) {
  filter_step_ns_ = std::min<std::int64_t>(std::llround(period_s * 1e9),
                                           std::llround(kFilterStep / omega_ * 1e9));
  period_s_ = period_s;
  for (std::size_t j = 0; j < n_; ++j) {
    capture_[j] = std::min(config.capture_tolerance, limits.joints[j].max_velocity * period_s);
    velocity_capture_[j] = limits.joints[j].max_acceleration * period_s;
    max_velocity_[j] = limits.joints[j].max_velocity;
    max_acceleration_[j] = limits.joints[j].max_acceleration;
    min_position_[j] = limits.joints[j].min_position;
    max_position_[j] = limits.joints[j].max_position;
  }
}

void StreamFollower::emit(StreamEvent::Kind kind, const StreamSample* s, StreamReason reason,
                          int joint, double value, double limit, std::int64_t now_ns) noexcept {
  StreamEvent e;
  e.kind = kind;
  e.stream_kind = s != nullptr ? s->kind : kind_;
  e.stream = s != nullptr ? s->stream : stream_;
  e.sequence = s != nullptr ? s->sequence : applied_sequence_;
  e.reason = reason;
  e.joint = joint;
  e.value = value;
  e.limit = limit;
  e.time_ns = now_ns;
  e.last_received_ns = last_received_ns_;
  (void)events_.try_push(e);  // full: counted in events_dropped()
}

void StreamFollower::end(StreamReason reason, std::int64_t now_ns) noexcept {
  if (!active_) return;
  emit(StreamEvent::Kind::kEnded, nullptr, reason, -1, 0.0, 0.0, now_ns);
  ended_stream_ = std::max(ended_stream_, stream_);
  active_ = false;
  knot_count_ = 0;
}

void StreamFollower::start(const StreamSample& s, std::span<const trajectory::JointState> setpoint,
                           std::int64_t now_ns) noexcept {
  active_ = true;
  started_this_tick_ = true;
  kind_ = s.kind;
  stream_ = s.stream;
  knot_head_ = 0;
  knot_count_ = 0;
  // interpolate's filter starts where the arm's set point is (p, v, a): no step in any of them.
  for (std::size_t j = 0; j < n_; ++j) filter_[j] = setpoint[j];
  filter_ns_ = now_ns;
  servo_ns_ = 0;  // servo's first tick writes its sample's extrapolation (capture checked it)
  emit(StreamEvent::Kind::kStarted, &s, StreamReason::kNone, -1, 0.0, 0.0, now_ns);
}

void StreamFollower::accept(const StreamSample& s) noexcept {
  last_received_ns_ = s.received_ns;
  if (s.kind == StreamKind::kServo) {
    latest_ = s;
    applied_sequence_ = s.sequence;
    return;
  }
  if (knot_count_ == kKnots) {  // the oldest knot goes (it lies far behind the playback)
    knot_head_ = (knot_head_ + 1) % kKnots;
    --knot_count_;
  }
  Knot& k = knots_[(knot_head_ + knot_count_) % kKnots];
  k.t_ns = s.stamp_ns + delay_ns_;
  k.sequence = s.sequence;
  k.has_velocity = s.has_velocity;
  k.has_effort = s.has_effort;
  k.p = s.position;
  k.v = s.velocity;
  k.e = s.effort;
  ++knot_count_;
  if (knot_count_ == 1) applied_sequence_ = s.sequence;
}

void StreamFollower::take(const StreamSample& s, std::span<const trajectory::JointState> setpoint,
                          bool torque_on, std::int64_t now_ns) noexcept {
  if (s.stream <= ended_stream_) {
    emit(StreamEvent::Kind::kRefused, &s, StreamReason::kStreamEnded, -1, 0.0, 0.0, now_ns);
    return;
  }
  if (!torque_on) {
    ended_stream_ = std::max(ended_stream_, s.stream);
    emit(StreamEvent::Kind::kRefused, &s, StreamReason::kNotEnabled, -1, 0.0, 0.0, now_ns);
    return;
  }
  if (active_ && s.stream == stream_) {
    accept(s);
    return;
  }
  // A new stream (none is active, or the owner switched servo ↔ interpolate): only from where the
  // arm's set point is.
  for (std::size_t j = 0; j < n_; ++j) {
    // Where the stream puts the arm at this tick: servo's sample extrapolated to it (servo()),
    // which a first sample's velocity and age carry up to max_velocity · deadline_s away from
    // its position; interpolate's filter starts at the set point itself.
    const double p =
        s.kind == StreamKind::kServo ? servo_state(s, now_ns, j).position : s.position[j];
    const double distance = std::abs(p - setpoint[j].position);
    if (!(distance <= capture_[j])) {
      ended_stream_ = std::max(ended_stream_, s.stream);
      emit(StreamEvent::Kind::kRefused, &s, StreamReason::kCapture, static_cast<int>(j), distance,
           capture_[j], now_ns);
      return;
    }
  }
  // servo takes over θ̇d too: its first sample's velocity (given, or 0) within one tick's
  // change at max_acceleration of the set point's (a console streaming on through a hold, or a
  // hand already moving, is refused until they agree). interpolate's filter starts from the set
  // point's state and needs no such check.
  if (s.kind == StreamKind::kServo) {
    for (std::size_t j = 0; j < n_; ++j) {
      const double v = s.has_velocity ? s.velocity[j] : 0.0;
      const double difference = std::abs(v - setpoint[j].velocity);
      if (!(difference <= velocity_capture_[j] * (1.0 + 1e-9))) {
        ended_stream_ = std::max(ended_stream_, s.stream);
        emit(StreamEvent::Kind::kRefused, &s, StreamReason::kVelocityCapture, static_cast<int>(j),
             difference, velocity_capture_[j], now_ns);
        return;
      }
    }
  }
  if (active_) end(StreamReason::kReplaced, now_ns);
  start(s, setpoint, now_ns);
  accept(s);
}

StreamTick StreamFollower::update(std::int64_t now_ns,
                                  std::span<const trajectory::JointState> setpoint, bool torque_on,
                                  std::span<trajectory::JointState> desired,
                                  std::span<double> feedforward) noexcept {
  if (setpoint.size() != n_ || desired.size() != n_ || feedforward.size() != n_) {
    return StreamTick::kIdle;
  }
  started_this_tick_ = false;
  const bool was_active = active_;
  if (active_ && !torque_on) end(StreamReason::kHeld, now_ns);
  StreamSample s;
  for (std::size_t i = 0; i < samples_.capacity() && samples_.try_pop(s); ++i) {
    take(s, setpoint, torque_on, now_ns);
  }
  if (!active_) return was_active ? StreamTick::kEnded : StreamTick::kIdle;
  // Quiet for longer than the deadline (on the daemon's clock, from the last sample taken): the
  // arm holds from this tick on, at most deadline + one period after that sample.
  if (now_ns - last_received_ns_ > deadline_ns_) {
    end(StreamReason::kDeadline, now_ns);
    return was_active ? StreamTick::kEnded : StreamTick::kIdle;
  }
  if (kind_ == StreamKind::kServo) {
    servo(now_ns, desired, feedforward);
  } else {
    interpolate(now_ns, desired, feedforward);
  }
  return started_this_tick_ ? StreamTick::kStarted : StreamTick::kFollowing;
}

trajectory::JointState StreamFollower::servo_state(const StreamSample& s, std::int64_t now_ns,
                                                   std::size_t j) const noexcept {
  // To the tick's instant from the console's sampling instant: the transport and the wait for
  // the tick are taken out of a smooth motion. Bounded by the deadline (a stream older than it
  // has ended) and never backwards (a stamp ahead of the daemon's clock, within max_lead_s).
  const double dt =
      std::clamp(static_cast<double>(now_ns - s.stamp_ns) * 1e-9, 0.0, config_.deadline_s);
  // The acceleration carries over kAccelerationPeriods at most (the reach of a sample of a
  // stream down to 200 Hz at 1 kHz: θ̈d stays the stream's between its samples, which deflection
  // shaping needs), and never past max_velocity; then a stream gone quiet coasts at constant
  // velocity until its deadline, never faster than the gate checked it could stop from
  // (StreamGate::check_stoppable).
  const double v = s.has_velocity ? s.velocity[j] : 0.0;
  const double a = s.acceleration[j];
  double h = std::min(dt, kAccelerationPeriods * period_s_);
  const double vmax = max_velocity_[j];
  if (a != 0.0 && std::abs(v + a * h) > vmax) {
    // Up to where the acceleration reaches max_velocity (0 if the sample is already there).
    h = std::max(0.0, std::min(h, ((a > 0.0 ? vmax : -vmax) - v) / a));
  }
  trajectory::JointState out;
  out.position = s.position[j] + v * dt + a * h * (dt - 0.5 * h);
  out.velocity = v + a * h;
  out.acceleration = dt < h || (dt == h && h > 0.0) ? a : 0.0;
  return out;
}

double StreamFollower::velocity_up(std::size_t j, double position) const noexcept {
  const double room = std::max(0.0, max_position_[j] - position);
  return std::min(max_velocity_[j], std::sqrt(2.0 * max_acceleration_[j] * room));
}

double StreamFollower::velocity_down(std::size_t j, double position) const noexcept {
  const double room = std::max(0.0, position - min_position_[j]);
  return -std::min(max_velocity_[j], std::sqrt(2.0 * max_acceleration_[j] * room));
}

void StreamFollower::servo(std::int64_t now_ns, std::span<trajectory::JointState> desired,
                           std::span<double> feedforward) noexcept {
  // The envelope on servo: each sample passes the gate's whole-step check, yet a sample's drift
  // from its predecessor's lead (up to ½·a_max·T²) adds to a step at max_velocity; the step from
  // the last tick's θd is held to max_velocity over the time since, and θd to the soft limits.
  const double elapsed = servo_ns_ > 0 ? static_cast<double>(now_ns - servo_ns_) * 1e-9 : -1.0;
  for (std::size_t j = 0; j < n_; ++j) {
    trajectory::JointState d = servo_state(latest_, now_ns, j);
    if (elapsed >= 0.0) {
      const double reach = max_velocity_[j] * elapsed;
      d.position = std::clamp(d.position, servo_position_[j] - reach, servo_position_[j] + reach);
    }
    d.position = std::clamp(d.position, min_position_[j], max_position_[j]);
    servo_position_[j] = d.position;
    desired[j] = d;
    feedforward[j] = latest_.has_effort ? latest_.effort[j] : 0.0;
  }
  servo_ns_ = now_ns;
}

double StreamFollower::knot_velocity(std::size_t i, std::size_t j) const noexcept {
  // A knot's velocity: given, else estimated from it and the knots before it only, so it never
  // changes once the knot is in (a later sample does not bend a segment already being played,
  // and the delay needs to cover one sample spacing, not two). From three knots the estimate is
  // second order: the mean slope of the last step, carried from the step's middle to its end
  // with the change of slope — exact for a constant acceleration.
  // An estimate is held to ±max_velocity as a given velocity is by the gate (the slope change
  // after a rest would otherwise carry it past).
  const Knot& k = knot(i);
  if (k.has_velocity) return k.v[j];
  if (i == 0) return 0.0;
  const Knot& b = knot(i - 1);
  const double h = static_cast<double>(k.t_ns - b.t_ns) * 1e-9;
  const double m = (k.p[j] - b.p[j]) / h;
  const double vmax = max_velocity_[j];
  if (i == 1) return std::clamp(m, -vmax, vmax);
  const Knot& c = knot(i - 2);
  const double h_before = static_cast<double>(b.t_ns - c.t_ns) * 1e-9;
  const double m_before = (b.p[j] - c.p[j]) / h_before;
  return std::clamp(m + (m - m_before) / (0.5 * (h + h_before)) * 0.5 * h, -vmax, vmax);
}

StreamFollower::Reference StreamFollower::reference(std::int64_t t_ns,
                                                    std::size_t j) const noexcept {
  // The C¹ cubic Hermite through the knots at playback instant t_ns: position, slope, curvature.
  std::size_t k = 0;
  while (k + 1 < knot_count_ && knot(k + 1).t_ns <= t_ns) ++k;
  const Knot& a = knot(k);
  Reference ref;
  ref.position = a.p[j];
  ref.effort = a.has_effort ? a.e[j] : 0.0;
  if (t_ns < a.t_ns) return ref;  // a stream's first sample, not yet due: wait at it
  const double u = static_cast<double>(t_ns - a.t_ns) * 1e-9;
  if (k + 1 < knot_count_) {
    const Knot& b = knot(k + 1);
    const double span = static_cast<double>(b.t_ns - a.t_ns) * 1e-9;
    const trajectory::JointState h =
        trajectory::cubic(a.p[j], knot_velocity(k, j), b.p[j], knot_velocity(k + 1, j), span).at(u);
    ref.position = h.position;
    ref.slope = h.velocity;
    ref.curvature = h.acceleration;
    if (a.has_effort && b.has_effort) ref.effort = a.e[j] + (b.e[j] - a.e[j]) * (u / span);
  } else {
    // Past the last sample (a late or dropped one): on at its velocity, until the deadline.
    ref.slope = knot_velocity(k, j);
    ref.position = a.p[j] + ref.slope * u;
  }
  return ref;
}

void StreamFollower::interpolate(std::int64_t now_ns, std::span<trajectory::JointState> desired,
                                 std::span<double> feedforward) noexcept {
  // The knots are played interpolate_delay_s after their stamps (Knot::t_ns). The filter below
  // evaluates the reference from its own time (the last tick) on: drop the knots before the one
  // in effect then, keeping two for its velocity estimate.
  std::size_t k = 0;
  while (k + 1 < knot_count_ && knot(k + 1).t_ns <= filter_ns_) ++k;
  if (k >= 3) {
    const std::size_t drop = k - 2;
    knot_head_ = (knot_head_ + drop) % kKnots;
    knot_count_ -= drop;
  }
  std::size_t now_k = 0;
  while (now_k + 1 < knot_count_ && knot(now_k + 1).t_ns <= now_ns) ++now_k;
  if (now_ns >= knot(now_k).t_ns) applied_sequence_ = knot(now_k).sequence;

  // The critically damped third-order filter, poles at −ω, with the reference's slope and
  // curvature as feed-forward: θd, θ̇d, θ̈d continuous, and no lag on a ramp or a parabola.
  // Semi-implicit Euler in steps of at most filter_step_ns_, each driven by the reference at its
  // start (driven by the reference at its end, the filter would lead the stream by one step).
  const double w = omega_;
  std::int64_t t = filter_ns_;
  for (int step = 0; step < kMaxFilterSubsteps && t < now_ns; ++step) {
    const std::int64_t h_ns = std::min(now_ns - t, filter_step_ns_);
    const double h = static_cast<double>(h_ns) * 1e-9;
    for (std::size_t j = 0; j < n_; ++j) {
      const Reference ref = reference(t, j);
      trajectory::JointState& x = filter_[j];
      const double jerk = w * w * w * (ref.position - x.position) +
                          3.0 * w * w * (ref.slope - x.velocity) +
                          3.0 * w * (ref.curvature - x.acceleration);
      x.acceleration += jerk * h;
      x.velocity += x.acceleration * h;
      // The envelope: the Hermite between knots overshoots them (its slope reaches 1.5 × the
      // mean plus the end velocities) and past the last knot the reference runs on at its
      // velocity, out of the soft limits if it points there. The filter's velocity is held to
      // max_velocity and to braking distance from a limit, its acceleration zeroed when it pushes
      // against the bound (no wind-up), its position inside the limits.
      const double up = velocity_up(j, x.position);
      const double down = velocity_down(j, x.position);
      if (x.velocity > up) {
        x.velocity = up;
        x.acceleration = std::min(x.acceleration, 0.0);
      } else if (x.velocity < down) {
        x.velocity = down;
        x.acceleration = std::max(x.acceleration, 0.0);
      }
      x.position = std::clamp(x.position + x.velocity * h, min_position_[j], max_position_[j]);
    }
    t += h_ns;
  }
  filter_ns_ = now_ns;
  for (std::size_t j = 0; j < n_; ++j) {
    desired[j] = filter_[j];
    feedforward[j] = reference(now_ns, j).effort;
  }
}

}  // namespace trocar::stream
