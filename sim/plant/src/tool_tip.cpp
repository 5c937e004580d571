#include "trocar/plant/tool_tip.hpp"

#include <algorithm>
#include <array>
#include <limits>
#include <string>
#include <utility>

namespace trocar::plant {
namespace {

const PlantConfig& checked(const PlantConfig& c) {
  validate(c);
  return c;
}

// Only the given joints move; the chain fixes every other one at its hold position.
std::array<bool, kTable1Joints> free_mask(const std::vector<int>& joints) {
  std::array<bool, kTable1Joints> free{};
  for (std::size_t i = 0; i < joints.size(); ++i) {
    const int jn = joints[i];
    if (jn < 1 || jn > kTable1Joints || free[static_cast<std::size_t>(jn - 1)]) {
      throw PlantConfigError("tool tip joints[" + std::to_string(i) + "]: " + std::to_string(jn) +
                             (jn < 1 || jn > kTable1Joints ? " is not a joint of Table 1 (1..11)"
                                                           : " is listed twice"));
    }
    free[static_cast<std::size_t>(jn - 1)] = true;
  }
  return free;
}

}  // namespace

ToolTip::ToolTip(const PlantConfig& config) : ToolTip(config, config.scenario.tracked) {}

ToolTip::ToolTip(const PlantConfig& config, std::vector<int> joints)
    : model_(table1_chain(checked(config), free_mask(joints))),
      data_(model_.make_data()),
      q_(Eigen::VectorXd::Zero(model_.dof())),
      tracked_(std::move(joints)),
      instrument_length_(config.lengths.b3) {
  for (const int jn : tracked_) index_.push_back(model_.joint_index_of_link(jn - 1));
}

Eigen::Isometry3d ToolTip::pose(std::span<const double> q) noexcept {
  if (q.size() != tracked_.size()) {
    Eigen::Isometry3d nan = Eigen::Isometry3d::Identity();
    nan.translation().setConstant(std::numeric_limits<double>::quiet_NaN());
    return nan;
  }
  for (std::size_t i = 0; i < q.size(); ++i) q_[index_[i]] = q[i];
  model_.forward_kinematics(data_, q_);
  return data_.end_world;
}

Eigen::Vector3d ToolTip::position(std::span<const double> q) noexcept {
  return pose(q).translation();
}

double ToolTip::distance_mm(std::span<const double> a, std::span<const double> b) noexcept {
  const Eigen::Vector3d pa = position(a);
  return 1e3 * (pa - position(b)).norm();
}

}  // namespace trocar::plant
