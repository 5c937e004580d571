#include "trocar/plant/model_adapter.hpp"

namespace trocar::plant {
namespace {

std::array<bool, kTable1Joints> tracked_mask(const PlantConfig& c) {
  validate(c);
  std::array<bool, kTable1Joints> free{};
  for (int t : c.scenario.tracked) free[static_cast<std::size_t>(t - 1)] = true;
  return free;
}

}  // namespace

RigidModelAdapter::RigidModelAdapter(const PlantConfig& config, const ModelAdapterOptions& options)
    : model_(table1_chain(config, tracked_mask(config))),
      data_(model_.make_data()),
      options_(options) {
  const auto& tracked = config.scenario.tracked;
  const auto n = static_cast<Eigen::Index>(tracked.size());
  for (int t : tracked) {
    const JointConfig& jc = config.joints[static_cast<std::size_t>(t - 1)];
    order_.push_back(model_.joint_index_of_link(t - 1));
    rotor_.push_back(jc.motor.inertia);
    link_friction_.push_back(jc.friction);
    motor_friction_.push_back(jc.motor.friction);
  }
  for (Eigen::VectorXd* v : {&q_, &qd_, &qdd_, &tau_}) *v = Eigen::VectorXd::Zero(n);
}

void RigidModelAdapter::inverse_dynamics(std::span<const double> q, std::span<const double> qd,
                                         std::span<const double> qdd,
                                         std::span<double> tau) noexcept {
  const std::size_t n = order_.size();
  if (q.size() != n || qd.size() != n || qdd.size() != n || tau.size() != n) return;
  for (std::size_t i = 0; i < n; ++i) {
    const auto m = static_cast<Eigen::Index>(order_[i]);
    q_[m] = q[i];
    qd_[m] = qd[i];
    qdd_[m] = qdd[i];
  }
  model_.inverse_dynamics(data_, q_, qd_, qdd_, tau_);  // RNEA: D̂θ̈ + B̂θ̇ + Ĝ
  for (std::size_t i = 0; i < n; ++i) {
    double t = tau_[static_cast<Eigen::Index>(order_[i])];
    if (options_.rotor_inertia) t += rotor_[i] * qdd[i];
    if (options_.friction) {
      t += friction_torque(link_friction_[i], qd[i]);
      if (options_.motor_friction) t += friction_torque(motor_friction_[i], qd[i]);
    }
    tau[i] = t;
  }
}

}  // namespace trocar::plant
