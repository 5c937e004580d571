#include "trocar/runtime/control_loop.hpp"

#include <time.h>

#include <Eigen/Core>
#include <cerrno>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "trocar/base/clock.hpp"
#include "trocar/control/weights_digest.hpp"
#include "trocar/control/weights_io.hpp"

namespace trocar::runtime {
namespace {

using base::monotonic_ns;
using base::to_timespec;

bool torque_on(safety::State s) noexcept {
  return s == safety::State::kEnabled || s == safety::State::kTracking;
}

// Status is published every this many ticks (and on every state change).
constexpr std::uint64_t kStatusEvery = 10;

// A snapshot buffer sized for every weight of the controller, nothing copied yet.
WeightsSnapshot empty_weights(const control::Controller& controller) {
  WeightsSnapshot w;
  w.weights.assign(control::weight_count(controller), 0.0);
  return w;
}

// An acceleration change of the trajectory above this fraction of max_acceleration in one tick is
// a step, not a jerk (see sample_reference()).
constexpr double kAccelerationStep = 0.02;

}  // namespace

ControlLoop::ControlLoop(const LoopConfig& config, hal::JointBus& bus,
                         control::DynamicsModel* model, control::DynamicsModel* link_model)
    : config_(config),
      bus_(bus),
      names_(config.joint_names()),
      passive_names_(bus.passive_joint_names()),
      n_(names_.size()),
      period_ns_(std::llround(config.period_s * 1e9)),
      controller_(config.controller),
      trajectories_(config.trajectory),
      stream_(config.stream, config.trajectory, config.period_s),
      supervisor_(config.safety),
      estops_(kEstopRingDepth),
      commands_(kCommandRingDepth),
      replies_(2 * kCommandRingDepth),
      telemetry_(config.telemetry_ring),
      bus_events_(kBusEventRingDepth),
      weights_(empty_weights(controller_)),
      window_length_ns_(std::llround(config.stats_window_s * 1e9)) {
  validate(config_);
  if (n_ > tick::kMaxJoints) {
    throw std::runtime_error("joints: " + std::to_string(n_) + " joints, at most " +
                             std::to_string(tick::kMaxJoints) + " per loop");
  }
  if (passive_names_.size() > tick::kMaxPassiveJoints) {
    throw std::runtime_error("passive joints: the HAL measures " +
                             std::to_string(passive_names_.size()) + ", at most " +
                             std::to_string(tick::kMaxPassiveJoints) + " per loop");
  }
  if (bus_.joint_names() != names_) {
    std::string have;
    for (const auto& s : bus_.joint_names()) have += (have.empty() ? "" : ", ") + s;
    std::string want;
    for (const auto& s : names_) want += (want.empty() ? "" : ", ") + s;
    throw std::runtime_error("joints: configured [" + want + "] but the HAL has [" + have + "]");
  }
  if (model != nullptr) controller_.set_model(model);
  if (link_model != nullptr) controller_.set_link_model(link_model);
  controller_.set_mode(supervisor_.mode());
  feedback_.resize(n_);
  passive_.resize(passive_names_.size());
  hal_command_.resize(n_);
  measured_position_.assign(n_, 0.0);
  desired_.resize(n_);
  reference_.resize(n_);
  measurement_.resize(n_);
  control_.resize(n_);
  desired_position_.assign(n_, 0.0);
  previous_desired_.resize(n_);
  previous_jerk_.assign(n_, 0.0);
  torque_.assign(n_, 0.0);
  feedforward_.assign(n_, 0.0);
  setpoint_.resize(n_);
  nn_fallback_.assign(n_, 0);
  output_weight_.assign(n_, 0.0);
  link_torque_.assign(n_, 0.0);
}

ControlLoop::~ControlLoop() { stop(); }

void ControlLoop::start() {
  if (running_.load()) return;
  bus_.configure();
  bus_.activate();
  stop_requested_.store(false);
  rt_setup_done_.store(false);
  running_.store(true);
  thread_ = std::thread([this] { run(); });
  // Wait (bounded) until the RT thread applied its settings, so rt_report() is meaningful.
  for (int i = 0; i < 2000 && !rt_setup_done_.load(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

void ControlLoop::stop() {
  if (!thread_.joinable()) return;
  stop_requested_.store(true);
  thread_.join();
  running_.store(false);
  bus_.deactivate();
}

std::string ControlLoop::rt_report() const {
  // rt_setup_ is written by the RT thread before it sets rt_setup_done_: read it only after.
  if (!rt_setup_done_.load()) return rt::describe(rt::RtSetupReport{}, config_.rt);
  return rt::describe(rt_setup_, config_.rt);
}

trajectory::SubmitResult ControlLoop::submit(const trajectory::JointTrajectory& trajectory) {
  const StatusSnapshot& s = status();
  if (!torque_on(s.state)) {
    trajectory::SubmitResult r;
    r.accepted = false;
    r.violation.reason = trajectory::Reason::kStopped;
    r.text = std::string("the arm is ") + safety::to_string(s.state) +
             ": enable it before sending trajectories";
    return r;
  }
  return trajectories_.submit(trajectory);
}

std::uint64_t ControlLoop::send_command(safety::Command command, control::ControlMode mode) {
  safety::CommandRecord rec;
  rec.sequence = next_sequence_;
  rec.command = command;
  rec.mode = mode;
  auto& ring = command == safety::Command::kEstop ? estops_ : commands_;
  if (!ring.try_push(rec)) return 0;
  return next_sequence_++;
}

const StatusSnapshot& ControlLoop::status() {
  status_.refresh();
  return status_.front();
}

const WeightsSnapshot& ControlLoop::weights_snapshot() {
  weights_.refresh();
  return weights_.front();
}

void ControlLoop::save_weights(const std::string& path) const {
  control::save_arm_file(controller_, path);
}

void ControlLoop::load_weights(const std::string& path) {
  control::load_arm_file(controller_, path);
}

void ControlLoop::publish_status() noexcept {
  StatusSnapshot& s = status_.back();
  s.tick = tick_count_;
  s.state = supervisor_.state();
  s.mode = supervisor_.mode();
  s.fault = supervisor_.fault();
  s.tracking = trajectories_.tracking();
  s.at_rest = trajectories_.at_rest();
  s.blending = supervisor_.blending();
  s.trajectory_id = trajectories_.active_id();
  s.wake_latency = wake_stats_.last_window();
  s.compute = compute_stats_.last_window();
  s.wake_latency_lifetime = wake_stats_.lifetime();
  s.compute_lifetime = compute_stats_.lifetime();
  s.window_ns = last_window_ns_;
  s.overruns = supervisor_.overrun_count();
  s.saturations = supervisor_.saturation_total();
  s.warnings = supervisor_.warning_count();
  s.hal_errors = hal_errors_;
  s.telemetry_dropped = telemetry_.dropped();
  std::uint32_t mask = 0;
  for (std::size_t j = 0; j < n_; ++j) mask |= nn_fallback_[j] != 0 ? (1u << j) : 0u;
  s.nn_fallback_mask = mask;
  s.output_weight_bound_mask = supervisor_.output_weight_bound_mask();
  s.streaming = stream_.active();
  s.stream_kind = stream_.kind();
  s.stream = stream_.stream();
  s.stream_sequence = stream_.applied_sequence();
  s.stream_events_dropped = stream_.events_dropped();
  status_.publish();
}

void ControlLoop::publish_weights(std::int64_t now_ns) noexcept {
  // A copy, not a digest: a memcpy of the weights (a few KB) once per window costs the tick
  // little, hashing them is the service thread's work.
  WeightsSnapshot& w = weights_.back();
  w.tick = tick_count_;
  w.time_ns = now_ns;
  w.count = control::copy_weights(controller_, w.weights);
  weights_.publish();
}

bool ControlLoop::roll_window_if_due(std::int64_t now_ns) noexcept {
  if (!window_started_) {
    window_started_ = true;
    window_start_ns_ = now_ns;
    return false;
  }
  if (now_ns - window_start_ns_ < window_length_ns_) return false;
  // Rolled on the loop's own clock, not on a request of the publisher: the RT side needs no
  // handshake, and every tick lands in exactly one window.
  roll_window(now_ns);
  return true;
}

void ControlLoop::roll_window(std::int64_t now_ns) noexcept {
  wake_stats_.roll();
  compute_stats_.roll();
  last_window_ns_ = now_ns - window_start_ns_;
  window_start_ns_ = now_ns;
}

void ControlLoop::tick(std::int64_t now_ns, std::int64_t wake_latency_ns, bool overrun) noexcept {
  const safety::State state_before = supervisor_.state();
  // The window this tick belongs to first, so its wake-up latency and its compute time (recorded
  // by run() after it) land in the same window.
  const bool window_rolled = roll_window_if_due(now_ns);
  wake_stats_.record(wake_latency_ns);

  // The bus first: the simulated plant steps over the periods an overrun missed before it is read.
  bus_.begin_cycle(now_ns);
  execute_commands();
  const hal::HalStatus hs = bus_.read(feedback_);
  if (hs == hal::HalStatus::kBusError || hs == hal::HalStatus::kSizeMismatch) ++hal_errors_;
  for (std::size_t j = 0; j < n_; ++j) measured_position_[j] = feedback_[j].position;
  read_passive();
  take_bus_events();

  safety::CycleInput in;
  in.feedback = feedback_;
  in.hal_status = hs;
  in.overrun = overrun;
  apply(supervisor_.begin_cycle(in).actions);

  trajectories_.update(now_ns, measured_position_, desired_);
  follow_stream(now_ns, torque_on(supervisor_.state()));
  sample_reference(now_ns);
  if (injector_ != nullptr) injector_->on_tick(controller_);
  compute_torque(torque_on(supervisor_.state()));

  safety::ControlInput ci;
  ci.desired_position = desired_position_;
  ci.torque = torque_;
  ci.nn_fallback = nn_fallback_;
  ci.trajectory_active = trajectories_.tracking() || stream_.active();
  ci.output_weight = output_weight_;
  ci.link_torque = link_torque_;
  apply(supervisor_.end_cycle(ci, hal_command_).actions);
  // CSP drives follow the desired position; CST drives (the default) ignore it.
  for (std::size_t j = 0; j < n_; ++j) hal_command_[j].position = desired_[j].position;
  if (bus_.write(hal_command_) == hal::HalStatus::kBusError) ++hal_errors_;

  ++tick_count_;
  if (config_.telemetry_decimation <= 1 || tick_count_ % config_.telemetry_decimation == 0) {
    record_telemetry(now_ns, wake_latency_ns);
  }
  if (tick_count_ % kStatusEvery == 0 || window_rolled || supervisor_.state() != state_before) {
    publish_status();
  }
  // After this tick's learning, so the copy holds the weights the next tick starts from.
  if (window_rolled) publish_weights(now_ns);
  ticks_.store(tick_count_, std::memory_order_relaxed);
}

void ControlLoop::execute_commands() noexcept {
  // Operator commands (queued by the service thread) first: the actions they cause (reset the
  // reference on enable, switch the law and arm the blend on set_mode, ...) come with this tick's
  // begin_cycle(), so no tick ever runs a new state with an old reference or law. They are judged
  // on the feedback of the previous tick.
  // E-stops first, then the rest in order. A command is taken only while its reply has room, so
  // no reply is ever dropped: what stays in the ring waits for the next tick (the reply ring is
  // as deep as both command rings, so this holds back only when the service thread is late).
  safety::CommandRecord rec;
  auto execute = [this](const safety::CommandRecord& r) noexcept {
    safety::CommandReply reply;
    reply.sequence = r.sequence;
    reply.result = supervisor_.command(r.command, r.mode);
    reply.state = supervisor_.state();
    (void)replies_.try_push(reply);  // room checked by the caller; RT thread is the only producer
  };
  while (replies_.size() < replies_.capacity() && estops_.try_pop(rec)) execute(rec);
  while (replies_.size() < replies_.capacity() && commands_.try_pop(rec)) execute(rec);
}

void ControlLoop::read_passive() noexcept {
  // Right after read(): the same cycle's encoders (a CAN backend consumes their TPDOs in read()).
  // The control law does not use them; the telemetry carries them to the kinematics of the whole
  // chain (the tool pose), which judges their age.
  if (passive_.empty()) return;
  const hal::HalStatus hs = bus_.read_passive(passive_);
  if (hs == hal::HalStatus::kOk || hs == hal::HalStatus::kStale) return;
  if (hs == hal::HalStatus::kBusError || hs == hal::HalStatus::kSizeMismatch) ++hal_errors_;
  // Nothing read this tick: the buffer holds an older tick's readings with that tick's ages, so
  // mark every one as of unknown age rather than pass them on as fresh.
  for (hal::PassiveFeedback& p : passive_) p.age_cycles = std::numeric_limits<std::uint32_t>::max();
}

void ControlLoop::take_bus_events() noexcept {
  hal::BusEvent e;
  while (bus_.poll_event(e)) {
    e.dropped_before += bus_events_dropped_;
    if (bus_events_.try_push(e)) {
      bus_events_dropped_ = 0;
    } else {
      bus_events_dropped_ = e.dropped_before + 1;
    }
  }
}

std::string ControlLoop::describe(const hal::BusEvent& e) const {
  const std::vector<std::string>& names = e.passive ? passive_names_ : names_;
  const bool known = e.joint >= 0 && static_cast<std::size_t>(e.joint) < names.size();
  return "hal: " + hal::describe(e, known ? names[static_cast<std::size_t>(e.joint)] : "?");
}

void ControlLoop::follow_stream(std::int64_t now_ns, bool on) noexcept {
  // A trajectory (or a move) activated this tick takes over from the stream: the newest
  // command wins, and it was stitched from the stream's last desired state (follow()).
  if (trajectories_.activations() != activations_seen_) {
    activations_seen_ = trajectories_.activations();
    stream_.end(stream::StreamReason::kPreempted, now_ns);
  }
  for (std::size_t j = 0; j < n_; ++j) setpoint_[j] = desired_[j];
  switch (stream_.update(now_ns, setpoint_, on, desired_, feedforward_)) {
    case stream::StreamTick::kStarted:
    case stream::StreamTick::kFollowing:
      trajectories_.follow(desired_);
      break;
    case stream::StreamTick::kEnded:
      // Quiet past its deadline, or the torque went off: hold from where the stream left the
      // set point (this tick's desired state is the last one the stream gave, so no step).
      trajectories_.release(now_ns);
      std::fill(feedforward_.begin(), feedforward_.end(), 0.0);
      break;
    case stream::StreamTick::kIdle:
      break;
  }
}

void ControlLoop::apply(std::uint32_t actions) noexcept {
  // Whatever stops a trajectory stops a console's stream too (the trajectory follower then holds
  // the joints the stream drove).
  constexpr std::uint32_t kStopsMotion =
      safety::kActionResetReference | safety::kActionHoldTrajectory |
      safety::kActionCancelTrajectory | safety::kActionStopTrajectory;
  if ((actions & kStopsMotion) != 0 && stream_.active()) {
    stream_.end(stream::StreamReason::kHeld, previous_tick_ns_);
    std::fill(feedforward_.begin(), feedforward_.end(), 0.0);
  }
  if ((actions & safety::kActionResetReference) != 0) {
    trajectories_.reset(measured_position_);
    have_previous_desired_ = false;
    controller_.reset_history();
    for (std::size_t j = 0; j < n_; ++j) controller_.clear_fallback(static_cast<int>(j));
  }
  if ((actions & safety::kActionHoldTrajectory) != 0) {
    trajectories_.abort_all(trajectory::Reason::kHeld);
  }
  if ((actions & safety::kActionCancelTrajectory) != 0) trajectories_.cancel_all();
  if ((actions & safety::kActionStopTrajectory) != 0) {
    trajectories_.abort_all(trajectory::Reason::kStopped);
  }
  if ((actions & safety::kActionModeChanged) != 0) {
    controller_.set_mode(supervisor_.mode());
  }
}

void ControlLoop::sample_reference(std::int64_t now_ns) noexcept {
  // The mean over the tick that really elapsed (a missed period makes it 2T, not T).
  const std::int64_t elapsed_ns = now_ns - previous_tick_ns_;
  const bool sampled = config_.reference_timing == ReferenceTiming::kSampled &&
                       have_previous_desired_ && elapsed_ns > 0;
  const bool differenced = have_previous_desired_ && elapsed_ns > 0;
  // 1/T and T of the tick that elapsed, computed once here rather than divided per joint.
  const double inv_period = differenced ? 1e9 / static_cast<double>(elapsed_ns) : 0.0;
  const double period = differenced ? static_cast<double>(elapsed_ns) * 1e-9 : 0.0;
  for (std::size_t j = 0; j < n_; ++j) {
    const trajectory::JointState& d = desired_[j];
    reference_[j] = {d.position, d.velocity, d.acceleration};
    if (sampled) {
      // Mean velocity over the last tick; acceleration half a tick ahead (the spline's a is
      // smooth, so the linear extrapolation is its mean over the coming tick to O(T²)).
      const trajectory::JointState& p = previous_desired_[j];
      reference_[j].velocity = (d.position - p.position) * inv_period;
      reference_[j].acceleration = d.acceleration + 0.5 * (d.acceleration - p.acceleration);
    }
    // Jerk and snap of the trajectory, for deflection shaping's δ̇ = τ̇l/K and δ̈ = τ̈l/K (the
    // spline gives p, v, a only): backward differences of its acceleration over the tick that
    // elapsed, half a tick and a tick late, which is O(T) in a correction that is itself small.
    // Without them the shaped target lags the link's inertia torque on every transition: the
    // daemon's link error on the smoothed square was 2.3e-3 rad on joint 10, 6.0e-5 with them.
    // A step of the acceleration (a hold ramp starting or ending, a cubic spline's knot) is not a
    // jerk the link follows: differenced it would be a spike of Δa/T (5e5 rad/s³ for the shipped
    // 500 rad/s² ramp) and the shaped target would jump with it. A step above kAccelerationStep of
    // max_acceleration in one tick (10 rad/s² per ms shipped, 4× the smoothed square's peak jerk
    // of 2.6e3 rad/s³) gives 0 for this tick, and snap is bounded by the same rule.
    if (differenced) {
      const double step = kAccelerationStep * config_.trajectory.joints[j].max_acceleration;
      const double da = d.acceleration - previous_desired_[j].acceleration;
      const double jerk = std::abs(da) <= step ? da * inv_period : 0.0;
      const double djerk = (jerk - previous_jerk_[j]) * period;  // Δjerk·T, in acceleration units
      reference_[j].jerk = jerk;
      reference_[j].snap = std::abs(djerk) <= step ? djerk * inv_period * inv_period : 0.0;
      previous_jerk_[j] = jerk;
    } else {
      previous_jerk_[j] = 0.0;
    }
    previous_desired_[j] = d;
    measurement_[j] = {feedback_[j].position, feedback_[j].velocity, feedback_[j].has_link_position,
                       feedback_[j].link_position};
    desired_position_[j] = d.position;
  }
  have_previous_desired_ = true;
  previous_tick_ns_ = now_ns;
}

void ControlLoop::compute_torque(bool on) noexcept {
  if (on) {
    // eq 14 per joint (or PD / computed torque); learning happens inside.
    controller_.step(reference_, measurement_, control_);
    for (std::size_t j = 0; j < n_; ++j) {
      // The stream's effort is a feed-forward added to U (eq 14); the supervisor's torque limits
      // apply to the sum.
      torque_[j] = control_[j].torque + feedforward_[j];
      nn_fallback_[j] = (control_[j].flags & control::kFlagNnFallback) != 0 ? 1 : 0;
      // With deflection shaping the controller predicts the link torque behind the deflection. A
      // flexible joint without that prediction is not checked (NaN): the commanded torque also
      // drives the rotor (0.03 kg·m² reflected: 0.08 rad of "deflection" on joint 10 at the
      // smoothed square's 80 rad/s²), which would trip the check on normal motion.
      link_torque_[j] = control_[j].stiffness > 0.0 ? control_[j].link_torque
                        : config_.controller.joints[j].transmission.flexible
                            ? std::numeric_limits<double>::quiet_NaN()
                            : 0.0;
    }
  } else {
    for (std::size_t j = 0; j < n_; ++j) {
      control_[j] = control::JointControl{};
      torque_[j] = 0.0;
      link_torque_[j] = 0.0;
    }
  }
  for (std::size_t j = 0; j < n_; ++j) {
    output_weight_[j] = controller_.network(static_cast<int>(j)).max_abs_output_weight();
  }
}

void ControlLoop::record_telemetry(std::int64_t now_ns, std::int64_t wake_latency_ns) noexcept {
  // Built in its ring slot: the record is written once per tick, never copied on this thread. The
  // slot holds an older record of this loop (same joint count) or a default one, so every field
  // this tick does not write is already what a fresh record would hold. Full: counted in
  // dropped(), the loop goes on.
  (void)telemetry_.try_push_with([&](TelemetryRecord& t) noexcept {
    t.tick = tick_count_;
    t.time_ns = now_ns;
    t.wake_latency_ns = wake_latency_ns;
    t.compute_ns = last_compute_ns_;
    t.state = supervisor_.state();
    t.mode = supervisor_.mode();
    t.trajectory_id = trajectories_.active_id();
    t.stream_sequence = stream_.applied_sequence();
    t.joint_count = static_cast<std::uint32_t>(n_);
    for (std::size_t j = 0; j < n_; ++j) {
      tick::JointTick& jt = t.joints[j];
      jt.desired_position = desired_[j].position;
      jt.desired_velocity = desired_[j].velocity;
      jt.desired_acceleration = desired_[j].acceleration;
      jt.position = feedback_[j].position;
      jt.velocity = feedback_[j].velocity;
      jt.effort = feedback_[j].effort;
      jt.error = desired_[j].position - feedback_[j].position;
      jt.velocity_error = desired_[j].velocity - feedback_[j].velocity;
      jt.pd_torque = control_[j].pd_torque;
      jt.nn_torque = control_[j].nn_torque;
      jt.torque = hal_command_[j].torque;
      jt.delta1 = control_[j].rates.delta1;
      jt.delta2 = control_[j].rates.delta2;
      jt.delta3 = control_[j].rates.delta3;
      jt.flags = control_[j].flags;
      jt.drive_state = feedback_[j].state;
      // The instrument side: a link encoder's reading, else the motor position less the
      // deflection the shaping predicted (a stiffness is set only on the steps it shaped).
      if (feedback_[j].has_link_position) {
        jt.link_source = tick::LinkSource::kMeasured;
        jt.link_position = feedback_[j].link_position;
      } else if (control_[j].stiffness > 0.0) {
        jt.link_source = tick::LinkSource::kEstimated;
        jt.link_position =
            feedback_[j].position - (control_[j].target_position - reference_[j].position);
      } else {
        jt.link_source = tick::LinkSource::kNone;
        jt.link_position = 0.0;
      }
      // max |ω(3)| after this tick's learning, as compute_torque() found it for the supervisor.
      jt.max_abs_output_weight = output_weight_[j];
    }
    t.passive_count = static_cast<std::uint32_t>(passive_.size());
    for (std::size_t k = 0; k < passive_.size(); ++k) {
      t.passive[k] = {passive_[k].position, passive_[k].age_cycles};
    }
  });
}

void ControlLoop::run() noexcept {
  rt_setup_ = rt::apply(config_.rt);
  rt_setup_done_.store(true);
  window_started_ = false;  // a restarted loop does not count the time it was stopped
  publish_status();
  publish_weights(monotonic_ns());  // what the loop starts from (tick 0 on a first start)
  std::int64_t next = monotonic_ns() + period_ns_;
  bool overrun = false;
  while (!stop_requested_.load(std::memory_order_relaxed)) {
    const timespec deadline = to_timespec(next);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &deadline, nullptr) == EINTR) {
    }
    const std::int64_t woke = monotonic_ns();
    const std::int64_t latency = woke - next;
    // The tick runs at its deadline's time, not its wake-up's: every trajectory sample, reference
    // derivative and telemetry stamp lies on the period's grid (a missed period is a whole
    // period), the grid the drives' SYNC-stepped physics and the simulated plant run on. Sampling
    // at the wake-up instead put each late tick's set point up to a wake-up latency off that grid;
    // on a host with a wake-up p99 of 2.6 ms the daemon's sawtooth RMSE was 2.5e-3 rad that way,
    // 9e-4 on the grid (same host, same load).
    tick(next, latency, overrun);  // records the wake-up latency
    const std::int64_t done = monotonic_ns();
    last_compute_ns_ = done - woke;
    compute_stats_.record(last_compute_ns_);

    next += period_ns_;
    // An overrun: this tick ended after the next deadline. Skip the missed periods (never burst
    // to catch up) and tell the supervisor, which faults after N in a row.
    const std::int64_t now = monotonic_ns();
    overrun = now > next;
    if (overrun) next += ((now - next) / period_ns_ + 1) * period_ns_;
  }
  // The last, partial window ends with the loop, so the final status covers every tick.
  if (window_started_ && wake_stats_.current_window().count() != 0) roll_window(monotonic_ns());
  publish_status();
}

}  // namespace trocar::runtime
