#include "trocar/control/controller.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

namespace trocar::control {
namespace {

inline bool finite2(double a, double b) noexcept { return std::isfinite(a) && std::isfinite(b); }

// A joint's cleared command, copied rather than value-initialised in place: GCC clears a
// JointControl{} with `rep stos`, whose start-up cost was a third of the per-joint work of step()
// outside the network; a copy of this constant is a few vector stores.
constexpr JointControl kClearedControl{};

inline StepStatus worse(StepStatus a, StepStatus b) noexcept {
  return static_cast<std::uint8_t>(b) > static_cast<std::uint8_t>(a) ? b : a;
}

}  // namespace

Controller::Controller(const ControllerConfig& config)
    : config_(config), mode_(config.mode), joints_(config.joints) {
  validate(config_);
  networks_.reserve(joints_.size());
  std::size_t max_inputs = 0;
  for (const auto& j : joints_) {
    networks_.emplace_back(j.drnn);
    networks_.back().set_learning(config_.learning);
    max_inputs = std::max(max_inputs, static_cast<std::size_t>(input_count(j.drnn)));
  }
  history_.assign(joints_.size(), JointState{});
  for (const auto& j : joints_) {
    // Discrete first-order low-pass at acceleration_filter_hz (exact for a step input).
    filter_gain_.push_back(
        1.0 - std::exp(-2.0 * std::numbers::pi * j.drnn.acceleration_filter_hz * config_.period_s));
  }
  for (const auto& j : joints_) {
    input_gain_.push_back({1.0 / j.drnn.position_scale, 1.0 / j.drnn.velocity_scale,
                           1.0 / j.drnn.acceleration_scale});
  }
  inverse_period_ = 1.0 / config_.period_s;
  inputs_.assign(max_inputs, 0.0);
  training_gain_.assign(joints_.size(), 1.0);
  q_.assign(joints_.size(), 0.0);
  qd_.assign(joints_.size(), 0.0);
  qdd_.assign(joints_.size(), 0.0);
  tau_.assign(joints_.size(), 0.0);
  tau_minus_.assign(joints_.size(), 0.0);
  tau_plus_.assign(joints_.size(), 0.0);
  target_.assign(4 * joints_.size(), 0.0);
  compliance_.assign(joints_.size(), 0.0);
  for (std::size_t i = 0; i < joints_.size(); ++i) {
    const TransmissionConfig& t = joints_[i].transmission;
    if (t.flexible) compliance_[i] = 1.0 / t.stiffness;
  }
  shaping_ = false;
  if (config_.deflection_compensation) {
    for (const auto& j : joints_) shaping_ = shaping_ || j.transmission.flexible;
  }
}

void Controller::set_model(DynamicsModel* model) {
  if (model != nullptr && model->dof() != joint_count()) {
    throw base::ConfigError("computed torque model: dof " + std::to_string(model->dof()) +
                            " does not match the controller's " + std::to_string(joint_count()) +
                            " joints");
  }
  model_ = model;
}

void Controller::set_link_model(DynamicsModel* model) {
  if (model != nullptr && model->dof() != joint_count()) {
    throw base::ConfigError("link model: dof " + std::to_string(model->dof()) +
                            " does not match the controller's " + std::to_string(joint_count()) +
                            " joints");
  }
  link_model_ = model;
}

void Controller::deflection(const TransmissionConfig& t, double tau, double tau_rate,
                            double tau_accel, double out[3]) noexcept {
  // K·δ + D·δ̇ = τl. With δ = (τl − c·τ̇l)/K, c = D/K: K·δ + D·δ̇ = τl − c²·K·τ̈l, a residual of
  // second order in the transmission's time constant c (1 ms and 0.3 ms on the arm's joints).
  const double c = t.damping / t.stiffness;
  out[0] = (tau - c * tau_rate) / t.stiffness;
  out[1] = (tau_rate - c * tau_accel) / t.stiffness;
  out[2] = tau_accel / t.stiffness;
}

void Controller::shape(std::span<const JointReference> reference) noexcept {
  const std::size_t n = joints_.size();
  bool finite = true;
  for (std::size_t i = 0; i < n; ++i) {
    const JointReference& r = reference[i];
    target_[4 * i] = r.position;
    target_[4 * i + 1] = r.velocity;
    target_[4 * i + 2] = r.acceleration;
    target_[4 * i + 3] = 0.0;
    finite = finite && std::isfinite(r.position) && std::isfinite(r.velocity) &&
             std::isfinite(r.acceleration) && std::isfinite(r.jerk) && std::isfinite(r.snap);
  }
  shaped_ = shaping_ && link_model_ != nullptr && finite;
  if (!shaped_) return;
  // The link torque along the reference at t and, from its Taylor expansion to the snap, at t ± T:
  // central differences give τ̇l and τ̈l to O(T²) for any model, gravity and friction included.
  const double h = config_.period_s;
  // Sampled timing: v̄ = mean over [k−1, k] ≈ v(k) − (T/2)·a(k) + (T²/6)·j, ā = mean over [k, k+1]
  // ≈ a(k) + (T/2)·j + (T²/6)·s; back to the instant k (to O(T³)).
  const bool sampled = config_.sampled_reference;
  auto along = [&](double s) {
    for (std::size_t i = 0; i < n; ++i) {
      const JointReference& r = reference[i];
      const double a =
          sampled ? r.acceleration - h / 2.0 * r.jerk - h * h / 6.0 * r.snap : r.acceleration;
      const double v = sampled ? r.velocity + h / 2.0 * a - h * h / 6.0 * r.jerk : r.velocity;
      const double dh = s * h;
      q_[i] = r.position + dh * (v + dh / 2.0 * (a + dh / 3.0 * (r.jerk + dh / 4.0 * r.snap)));
      qd_[i] = v + dh * (a + dh / 2.0 * (r.jerk + dh / 3.0 * r.snap));
      qdd_[i] = a + dh * (r.jerk + dh / 2.0 * r.snap);
    }
  };
  along(1.0);
  link_model_->inverse_dynamics(q_, qd_, qdd_, tau_plus_);
  along(-1.0);
  link_model_->inverse_dynamics(q_, qd_, qdd_, tau_minus_);
  along(0.0);
  link_model_->inverse_dynamics(q_, qd_, qdd_, tau_);
  for (std::size_t i = 0; i < n; ++i) {
    const TransmissionConfig& t = joints_[i].transmission;
    if (!t.flexible) continue;
    const double tau_rate = (tau_plus_[i] - tau_minus_[i]) / (2.0 * h);
    const double tau_accel = (tau_plus_[i] - 2.0 * tau_[i] + tau_minus_[i]) / (h * h);
    double d[3];
    TransmissionConfig learned = t;
    learned.stiffness = 1.0 / compliance_[i];
    deflection(learned, tau_[i], tau_rate, tau_accel, d);
    // δ̇ as the reference's velocity: the mean over the last tick (to O(T²)).
    if (sampled) d[1] -= h / 2.0 * d[2];
    if (!std::isfinite(d[0]) || !std::isfinite(d[1]) || !std::isfinite(d[2])) continue;
    target_[4 * i] += d[0];
    target_[4 * i + 1] += d[1];
    target_[4 * i + 2] += d[2];
    target_[4 * i + 3] = tau_[i];
  }
}

void Controller::set_learning(bool on) noexcept {
  for (auto& n : networks_) n.set_learning(on);
}

void Controller::clear_fallback(int joint) noexcept {
  if (joint >= 0 && joint < joint_count()) network(joint).clear_fault();
}

void Controller::reset_networks() noexcept {
  for (auto& n : networks_) n.reset();
  for (std::size_t i = 0; i < joints_.size(); ++i) {
    const TransmissionConfig& t = joints_[i].transmission;
    if (t.flexible) compliance_[i] = 1.0 / t.stiffness;
  }
}

void Controller::reset_history() noexcept {
  for (auto& h : history_) h = JointState{};
}

StepStatus Controller::step(std::span<const JointReference> reference,
                            std::span<const JointMeasurement> measurement,
                            std::span<JointControl> command) noexcept {
  const std::size_t n = joints_.size();
  if (reference.size() != n || measurement.size() != n || command.size() != n) {
    return StepStatus::kSizeMismatch;
  }
  StepStatus status = StepStatus::kOk;
  shape(reference);

  for (std::size_t i = 0; i < n; ++i) {
    const JointControllerConfig& jc = joints_[i];
    const JointReference& r = reference[i];
    const JointMeasurement& y = measurement[i];
    JointControl& c = command[i];
    c = kClearedControl;
    Drnn& net = networks_[i];
    JointState& hist = history_[i];

    if (!finite2(r.position, r.velocity) || !finite2(y.position, y.velocity)) {
      // Nothing sensible can be computed; the supervisor faults on the flag.
      c.flags |= kFlagInvalidMeasurement;
      status = worse(status, StepStatus::kInvalidInput);
      hist.primed = false;
      continue;
    }

    // Measured θ̈ (paper's literal input x3): differentiated θ̇, first-order filtered.
    if (hist.primed) {
      const double raw = (y.velocity - hist.last_velocity) * inverse_period_;
      hist.acceleration += filter_gain_[i] * (raw - hist.acceleration);
    } else {
      hist.acceleration = 0.0;
      hist.primed = true;
    }
    hist.last_velocity = y.velocity;

    // The motor-side target: the reference, or with deflection shaping the reference plus the
    // deflection that carries the predicted link torque.
    c.target_position = target_[4 * i];
    c.target_velocity = target_[4 * i + 1];
    c.target_acceleration = target_[4 * i + 2];
    c.link_torque = target_[4 * i + 3];
    // Only where this tick was shaped: without a link model the target is θd itself, and no
    // deflection was predicted for the telemetry to estimate the link side from.
    if (shaped_ && jc.transmission.flexible) c.stiffness = 1.0 / compliance_[i];

    // eq 14 without N: the PD law, also ε_i = kp·e + kd·ė of eq 19 (the training signal).
    c.error = c.target_position - y.position;
    c.error_rate = c.target_velocity - y.velocity;
    c.pd_torque = jc.kp * c.error + jc.kd * c.error_rate;
    c.torque = c.pd_torque;

    if (mode_ == ControlMode::kAdaptive) {
      const DrnnConfig& dc = jc.drnn;
      double* x = inputs_.data();
      const std::array<double, 3>& g = input_gain_[i];  // 1/scale
      if (dc.inputs == NetworkInputs::kDesired) {
        // The motor's desired trajectory (with shaping, the one the motor must follow).
        x[0] = c.target_position * g[0];
        x[1] = c.target_velocity * g[1];
        x[2] = c.target_acceleration * g[2];
      } else {
        x[0] = y.position * g[0];  // eq 23: [x1, x2, x3] = [θ, θ̇, θ̈]
        x[1] = y.velocity * g[1];
        x[2] = hist.acceleration * g[2];
      }
      if (dc.bias_input) x[3] = 1.0;
      double nn = net.forward(x);
      if (!net.tripped()) {
        // eqs 26–32 with ε = PD torque (feedback-error learning); the gain is 1 except under the
        // fault matrix's poisoned-training test hook.
        double eps = c.pd_torque;
        if (config_.anti_windup) {
          // Train on what the actuator could deliver: beyond the drive's limit the PD torque is
          // not applied, and learning from it would wind the network up.
          if (jc.torque_limit > 0.0) {
            eps = std::clamp(nn + c.pd_torque, -jc.torque_limit, jc.torque_limit) - nn;
          }
          // Past its own clamp the network's output has no effect: do not push it further.
          if (std::abs(net.raw_output()) > dc.output_limit && eps * net.raw_output() > 0.0) {
            eps = 0.0;
          }
          if (eps != c.pd_torque) c.flags |= kFlagLearningHeld;
        }
        c.training_signal = eps * training_gain_[i];
        net.learn(c.training_signal);
        c.rates = net.rates();
      }
      if (net.tripped()) {
        // A non-finite value anywhere in the network: it was reset to its initial weights,
        // learning is frozen, and this joint runs on PD alone until cleared.
        nn = 0.0;
        c.flags |= kFlagNnFallback;
        status = worse(status, StepStatus::kDegraded);
      } else if (std::abs(net.raw_output()) > dc.output_limit) {
        c.flags |= kFlagNnClamped;
      }
      c.nn_torque = nn;
      c.torque = nn + c.pd_torque;  // eq 14: U = N + kp·e + kd·ė
    }
    // The link error measures the deflection only while the motor is on its target: not while
    // the drive saturates, nor while the motor is further off its target than the deflection
    // (a step the motor cannot follow).
    const bool saturated = jc.torque_limit > 0.0 && std::abs(c.torque) >= jc.torque_limit;
    const bool tracking = std::abs(c.error) <= std::abs(c.target_position - r.position);
    if (shaping_ && link_model_ != nullptr && y.has_link_position && !saturated && tracking &&
        jc.transmission.compliance_rate > 0.0 && std::isfinite(y.link_position)) {
      // The link error is (1/K − 1/K̂)·τl plus what the motor loop leaves: normalised LMS on the
      // compliance against the predicted τl. τ0 keeps the step finite where τl ≈ 0; the bounds
      // keep K̂ within 1/4–4× the configured stiffness (a wrong encoder cannot run it away).
      constexpr double kTau0 = 1e-4;  // [N·m]
      const double tau = c.link_torque;
      const double e_link = r.position - y.link_position;
      const double k0 = jc.transmission.stiffness;
      compliance_[i] = std::clamp(compliance_[i] + jc.transmission.compliance_rate * e_link * tau /
                                                       (tau * tau + kTau0 * kTau0),
                                  0.25 / k0, 4.0 / k0);
    }
  }

  if (mode_ == ControlMode::kComputedTorque) {
    if (model_ == nullptr) {
      for (std::size_t i = 0; i < n; ++i) command[i].flags |= kFlagNoModel;
      return worse(status, StepStatus::kDegraded);
    }
    bool ok = true;
    for (std::size_t i = 0; i < n; ++i) {
      const JointControllerConfig& jc = joints_[i];
      const JointReference& r = reference[i];
      const JointControl& c = command[i];
      if ((c.flags & kFlagInvalidMeasurement) != 0 || !std::isfinite(r.acceleration)) {
        ok = false;
        break;
      }
      q_[i] = measurement[i].position;
      qd_[i] = measurement[i].velocity;
      // eq 3: u = θ̈d + Kv·ė + Kw·e
      qdd_[i] = c.target_acceleration + jc.kv * c.error_rate + jc.kw * c.error;
    }
    if (ok) {
      // eq 2: U = D̂(θ)·u + B̂(θ,θ̇)·θ̇ + Ĝ(θ) — the model's inverse dynamics at θ̈ = u.
      model_->inverse_dynamics(q_, qd_, qdd_, tau_);
      for (std::size_t i = 0; i < n; ++i) {
        if (std::isfinite(tau_[i])) {
          command[i].model_torque = tau_[i];
          command[i].torque = tau_[i];
        } else {
          command[i].flags |= kFlagNoModel;  // keep PD for this joint
          status = worse(status, StepStatus::kDegraded);
        }
      }
    } else {
      for (std::size_t i = 0; i < n; ++i) command[i].flags |= kFlagNoModel;
      status = worse(status, StepStatus::kDegraded);
    }
  }
  return status;
}

}  // namespace trocar::control
