#include "trocar/plant/plant.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace trocar::plant {
namespace {

const PlantConfig& checked(const PlantConfig& config) {
  validate(config);
  return config;
}

bool is_tracked(const PlantConfig& c, int number) {
  return std::find(c.scenario.tracked.begin(), c.scenario.tracked.end(), number) !=
         c.scenario.tracked.end();
}

std::array<bool, kTable1Joints> free_mask(const PlantConfig& c) {
  std::array<bool, kTable1Joints> free{};
  for (int jn = 1; jn <= kTable1Joints; ++jn) {
    const bool active = kTable1[static_cast<std::size_t>(jn - 1)].active;
    free[static_cast<std::size_t>(jn - 1)] =
        is_tracked(c, jn) || (active && c.scenario.hold_mode == HoldMode::kPd) ||
        (!active && c.scenario.passive == PassiveMode::kBraked);
  }
  return free;
}

}  // namespace

Plant::Plant(const PlantConfig& config)
    : config_(checked(config)),
      model_(table1_chain(config_, free_mask(config_))),
      data_(model_.make_data()),
      rng_(config_.sensors.seed) {
  substeps_ = config_.integration.substeps;
  const auto mask = free_mask(config_);
  for (int jn = 1; jn <= kTable1Joints; ++jn) {
    const auto k = static_cast<std::size_t>(jn - 1);
    if (!mask[k]) continue;
    const JointConfig& jc = config_.joints[k];
    FreeJoint f;
    f.number = jn;
    const auto it = std::find(config_.scenario.tracked.begin(), config_.scenario.tracked.end(), jn);
    f.tracked = it == config_.scenario.tracked.end()
                    ? -1
                    : static_cast<int>(it - config_.scenario.tracked.begin());
    if (!kTable1[k].active) {
      f.passive = static_cast<int>(passive_.size());
      f.brake = jc.brake;
      passive_.push_back(static_cast<int>(free_.size()));
      passive_numbers_.push_back(jn);
    }
    f.held = f.tracked < 0 && f.passive < 0;
    f.torque_limit = jc.motor.torque_limit;
    f.resolution = encoder_resolution(config_, jn);
    f.link_friction = jc.friction;
    f.motor_friction = jc.motor.friction;
    f.hold = jc.hold;
    if (jc.transmission.flexible) {
      f.flexible = nm_++;
      f.stiffness = jc.transmission.stiffness;
      f.damping = jc.transmission.damping;
      f.motor_inertia = jc.motor.inertia;
    } else {
      f.armature = jc.motor.inertia;
    }
    free_.push_back(f);
  }
  nf_ = static_cast<int>(free_.size());
  tracked_.assign(config_.scenario.tracked.size(), -1);
  tracked_numbers_ = config_.scenario.tracked;
  flexible_.assign(static_cast<std::size_t>(nm_), -1);
  for (int i = 0; i < nf_; ++i) {
    const FreeJoint& f = free_[static_cast<std::size_t>(i)];
    if (f.tracked >= 0) tracked_[static_cast<std::size_t>(f.tracked)] = i;
    if (f.flexible >= 0) flexible_[static_cast<std::size_t>(f.flexible)] = i;
  }
  for (const DisturbanceConfig& d : config_.disturbances) {
    Disturbance r;
    r.config = d;
    if (d.type == DisturbanceConfig::Type::kSinusoid) {
      for (int i = 0; i < nf_; ++i) {
        if (free_[static_cast<std::size_t>(i)].number == d.joint) r.free_index = i;
      }
      r.omega = 2.0 * std::numbers::pi * d.frequency;
    }
    has_payload_ = has_payload_ || d.type == DisturbanceConfig::Type::kPayload;
    has_contact_ = has_contact_ || d.type == DisturbanceConfig::Type::kContact;
    disturbances_.push_back(r);
  }
  const auto n = static_cast<Eigen::Index>(2 * nf_ + 2 * nm_);
  for (Eigen::VectorXd* v : {&x_, &k1_, &k2_, &k3_, &k4_, &xt_}) *v = Eigen::VectorXd::Zero(n);
  for (Eigen::VectorXd* v : {&u_, &tau_, &qdd_, &armature_, &meas_pos_, &meas_prev_, &meas_vel_}) {
    *v = Eigen::VectorXd::Zero(nf_);
  }
  for (int i = 0; i < nf_; ++i) armature_[i] = free_[static_cast<std::size_t>(i)].armature;
  jac_ = Eigen::Matrix<double, 3, Eigen::Dynamic>::Zero(3, nf_);

  // Gravity feed-forward of the hold loops: G at the scenario pose.
  Eigen::VectorXd q(nf_), g(nf_);
  for (int i = 0; i < nf_; ++i) q[i] = free_[static_cast<std::size_t>(i)].hold.position;
  model_.gravity_forces(data_, q, g);
  for (int i = 0; i < nf_; ++i) free_[static_cast<std::size_t>(i)].hold_gravity = g[i];
  reset();
}

void Plant::reset() noexcept { settle({}); }

void Plant::reset(std::span<const double> positions) noexcept {
  if (positions.size() != tracked_.size()) return;
  settle(positions);
}

void Plant::settle(std::span<const double> positions) noexcept {
  time_ = 0.0;
  steps_ = 0;
  rng_.seed(config_.sensors.seed);
  normal_.reset();
  x_.setZero();
  for (int i = 0; i < nf_; ++i) {
    const FreeJoint& f = free_[static_cast<std::size_t>(i)];
    x_[i] = f.hold.position;
    if (f.tracked >= 0 && !positions.empty())
      x_[i] = positions[static_cast<std::size_t>(f.tracked)];
  }
  // Static equilibrium: each passive joint's brake and each flexible joint's spring carry the
  // gravity torque on their links. The brakes' deflection moves the arm and so the gravity they
  // carry: a fixed-point iteration, contracting by about max |∂G/∂q|/stiffness (< 1e-3) a step.
  for (int it = 0; it < 4 && !passive_.empty(); ++it) {
    model_.gravity_forces(data_, x_.head(nf_), tau_);
    for (const int i : passive_) {
      const FreeJoint& f = free_[static_cast<std::size_t>(i)];
      x_[i] = f.hold.position - tau_[i] / f.brake.stiffness;
    }
  }
  model_.gravity_forces(data_, x_.head(nf_), tau_);
  for (int k = 0; k < nm_; ++k) {
    const int i = flexible_[static_cast<std::size_t>(k)];
    const FreeJoint& f = free_[static_cast<std::size_t>(i)];
    x_[2 * nf_ + k] = x_[i] + tau_[i] / f.stiffness;
  }
  u_.setZero();
  sample_sensors(true);
}

void Plant::set_state(const Eigen::Ref<const Eigen::VectorXd>& x) noexcept {
  if (x.size() != x_.size()) return;
  x_ = x;
  sample_sensors(true);
}

double Plant::sensor_value(std::size_t i) const noexcept {
  const FreeJoint& f = free_[i];
  return f.flexible >= 0 ? x_[2 * nf_ + f.flexible] : x_[static_cast<Eigen::Index>(i)];
}

void Plant::sample_sensors(bool first) noexcept {
  const double noise = config_.sensors.noise_counts;
  for (int i = 0; i < nf_; ++i) {
    const FreeJoint& f = free_[static_cast<std::size_t>(i)];
    double v = sensor_value(static_cast<std::size_t>(i));
    if (noise > 0.0) v += noise * f.resolution * normal_(rng_);
    const double y = f.resolution * std::round(v / f.resolution);  // encoder quantisation
    meas_prev_[i] = first ? y : meas_pos_[i];
    meas_pos_[i] = y;
    meas_vel_[i] = (meas_pos_[i] - meas_prev_[i]) / config_.integration.control_period;
  }
}

bool Plant::derivative(double t, const Eigen::VectorXd& x, Eigen::VectorXd& dx) noexcept {
  const auto q = x.head(nf_);
  const auto qd = x.segment(nf_, nf_);
  for (int i = 0; i < nf_; ++i) {
    const FreeJoint& f = free_[static_cast<std::size_t>(i)];
    double tau = -friction_torque(f.link_friction, qd[i]);
    if (f.passive >= 0) {
      // No motor: the brake's compliance is all that holds the joint (mechanical, continuous).
      tau += f.brake.stiffness * (f.hold.position - q[i]) - f.brake.damping * qd[i];
    } else if (f.flexible >= 0) {
      // Spong model (eqs 6–9 with M12 = 0): the spring/damper couples motor and link.
      const Eigen::Index m = 2 * nf_ + f.flexible;
      const Eigen::Index md = 2 * nf_ + nm_ + f.flexible;
      const double spring = f.stiffness * (x[m] - q[i]) + f.damping * (x[md] - qd[i]);
      tau += spring;
      dx[m] = x[md];
      dx[md] = (u_[i] - friction_torque(f.motor_friction, x[md]) - spring) / f.motor_inertia;
    } else {
      tau += u_[i] - friction_torque(f.motor_friction, qd[i]);
    }
    tau_[i] = tau;
  }
  // u_d of eq (1): D·θ̈ + B·θ̇ + F + G = U − u_d.
  if (has_payload_ || has_contact_) {
    model_.forward_kinematics(data_, q);
  }
  for (const Disturbance& d : disturbances_) {
    const DisturbanceConfig& c = d.config;
    switch (c.type) {
      case DisturbanceConfig::Type::kSinusoid:
        if (d.free_index >= 0) tau_[d.free_index] -= c.amplitude * std::sin(d.omega * t + c.phase);
        break;
      case DisturbanceConfig::Type::kPayload:
        if (t >= c.start) {
          // The grasped tissue's weight at the jaw, mapped by Jᵀ (its inertia is neglected).
          model_.end_point_jacobian(data_, c.point, jac_);
          tau_.noalias() += jac_.transpose() * (c.mass * model_.gravity());
        }
        break;
      case DisturbanceConfig::Type::kContact: {
        const Eigen::Vector3d p = data_.end_world * c.point;
        const Eigen::Vector3d n = c.normal.normalized();
        const double depth = (c.anchor - p).dot(n);
        if (depth > 0.0) {
          model_.end_point_jacobian(data_, c.point, jac_);
          const double speed = n.dot(jac_ * qd);
          // One-sided Kelvin–Voigt tissue: pushes out, never pulls.
          const double force = std::max(0.0, c.stiffness * depth - c.damping * speed);
          tau_.noalias() += jac_.transpose() * (force * n);
        }
        break;
      }
    }
  }
  if (!model_.forward_dynamics(data_, q, qd, tau_, armature_, qdd_)) return false;
  dx.head(nf_) = qd;
  dx.segment(nf_, nf_) = qdd_;
  return true;
}

PlantStatus Plant::step(std::span<const double> torque) noexcept {
  if (torque.size() != tracked_.size()) return PlantStatus::kSizeMismatch;
  bool saturated = false;
  const double dt = config_.integration.control_period;
  for (int i = 0; i < nf_; ++i) {
    const FreeJoint& f = free_[static_cast<std::size_t>(i)];
    double u = 0.0;
    if (f.tracked >= 0) {
      u = torque[static_cast<std::size_t>(f.tracked)];
      if (!std::isfinite(u)) return PlantStatus::kNumericalFault;
    } else if (f.held) {
      // The joint's own position loop: PD on its encoder plus gravity feed-forward.
      u = f.hold_gravity + f.hold.kp * (f.hold.position - meas_pos_[i]) - f.hold.kd * meas_vel_[i];
    }
    const double us = std::clamp(u, -f.torque_limit, f.torque_limit);  // actuator saturation
    saturated = saturated || us != u;
    u_[i] = us;  // zero-order hold over the control period
  }
  const double h = dt / substeps_;
  const double t0 = static_cast<double>(steps_) * dt;
  k4_ = x_;  // the start state, restored on a fault
  for (int s = 0; s < substeps_; ++s) {
    const double t = t0 + s * h;
    bool ok = derivative(t, x_, k1_);
    xt_ = x_ + (0.5 * h) * k1_;
    ok = ok && derivative(t + 0.5 * h, xt_, k2_);
    xt_ = x_ + (0.5 * h) * k2_;
    ok = ok && derivative(t + 0.5 * h, xt_, k3_);
    k1_ += 2.0 * k2_;
    k1_ += 2.0 * k3_;
    xt_ = x_ + h * k3_;
    ok = ok && derivative(t + h, xt_, k2_);
    if (!ok) {
      x_ = k4_;
      return PlantStatus::kNumericalFault;
    }
    k1_ += k2_;
    x_ += (h / 6.0) * k1_;
  }
  if (!x_.allFinite()) {
    x_ = k4_;
    return PlantStatus::kNumericalFault;
  }
  ++steps_;
  time_ = static_cast<double>(steps_) * dt;
  sample_sensors(false);
  return saturated ? PlantStatus::kSaturated : PlantStatus::kOk;
}

double Plant::measured_position(int i) const noexcept {
  return meas_pos_[tracked_[static_cast<std::size_t>(i)]];
}
double Plant::measured_velocity(int i) const noexcept {
  return meas_vel_[tracked_[static_cast<std::size_t>(i)]];
}
double Plant::motor_position(int i) const noexcept {
  return sensor_value(static_cast<std::size_t>(tracked_[static_cast<std::size_t>(i)]));
}
double Plant::motor_velocity(int i) const noexcept {
  const FreeJoint& f = free_[static_cast<std::size_t>(tracked_[static_cast<std::size_t>(i)])];
  return f.flexible >= 0 ? x_[2 * nf_ + nm_ + f.flexible]
                         : x_[nf_ + tracked_[static_cast<std::size_t>(i)]];
}
double Plant::link_position(int i) const noexcept {
  return x_[tracked_[static_cast<std::size_t>(i)]];
}
double Plant::link_velocity(int i) const noexcept {
  return x_[nf_ + tracked_[static_cast<std::size_t>(i)]];
}
double Plant::applied_torque(int i) const noexcept {
  return u_[tracked_[static_cast<std::size_t>(i)]];
}

double Plant::passive_measured_position(int k) const noexcept {
  return meas_pos_[passive_[static_cast<std::size_t>(k)]];
}
double Plant::passive_position(int k) const noexcept {
  return x_[passive_[static_cast<std::size_t>(k)]];
}
double Plant::passive_velocity(int k) const noexcept {
  return x_[nf_ + passive_[static_cast<std::size_t>(k)]];
}

double Plant::energy() noexcept {
  const auto q = x_.head(nf_);
  const auto qd = x_.segment(nf_, nf_);
  double e = model_.kinetic_energy(data_, q, qd) + model_.potential_energy(data_, q);
  for (int i = 0; i < nf_; ++i) e += 0.5 * armature_[i] * qd[i] * qd[i];
  for (const int i : passive_) {
    const FreeJoint& f = free_[static_cast<std::size_t>(i)];
    const double defl = x_[i] - f.hold.position;
    e += 0.5 * f.brake.stiffness * defl * defl;
  }
  for (int k = 0; k < nm_; ++k) {
    const int i = flexible_[static_cast<std::size_t>(k)];
    const FreeJoint& f = free_[static_cast<std::size_t>(i)];
    const double defl = x_[2 * nf_ + k] - x_[i];
    const double wm = x_[2 * nf_ + nm_ + k];
    e += 0.5 * f.stiffness * defl * defl + 0.5 * f.motor_inertia * wm * wm;
  }
  return e;
}

Eigen::Isometry3d Plant::end_effector_pose() noexcept {
  model_.forward_kinematics(data_, x_.head(nf_));
  return data_.end_world;
}

}  // namespace trocar::plant
