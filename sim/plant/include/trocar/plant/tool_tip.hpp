#pragma once
/// @file
/// Where the instrument tip is: the end frame of the Table 1 chain (B3, the instrument length,
/// down joint 11's axis) from its forward kinematics, as a function of the tracked joints'
/// link-side angles, every other joint at its scenario hold position. The one computation of the
/// tool-tip error, shared by the offline bench (trocar-bench) and the DDS client (trocarctl
/// run-paper), so both report the same millimetres for the same angles.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <span>
#include <vector>

#include "trocar/plant/config.hpp"
#include "trocar/plant/rigid_body_model.hpp"

namespace trocar::plant {

/// The tool tip of one plant configuration. Construction allocates; position() does not.
class ToolTip {
 public:
  /// @throws PlantConfigError if the configuration is invalid.
  explicit ToolTip(const PlantConfig& config);
  /// The tip as a function of `joints` (Table 1 numbers, distinct, in the order position() takes
  /// them), active or passive: a passive joint's measured angle (its joint-side encoder) puts the
  /// chain where the set-up joints really are instead of at their hold positions.
  /// @throws PlantConfigError if the configuration is invalid or a number is not a Table 1 joint
  ///         or is listed twice.
  ToolTip(const PlantConfig& config, std::vector<int> joints);

  /// Table 1 numbers of the joints position() takes, in the order it takes them
  /// (config.scenario.tracked, or the constructor's `joints`).
  [[nodiscard]] const std::vector<int>& tracked_joints() const noexcept { return tracked_; }
  /// The instrument length B3 [m] the chain ends with.
  [[nodiscard]] double instrument_length() const noexcept { return instrument_length_; }

  /// Tip position in the world frame [m] with tracked joint i at q[i] (link side; [m] for a
  /// prismatic joint) and the others held. A q of the wrong size gives NaN. RT-safe.
  [[nodiscard]] Eigen::Vector3d position(std::span<const double> q) noexcept;

  /// The tip's pose (the end frame of the chain: position [m] and orientation) in the world
  /// frame, with q as for position(). A q of the wrong size gives a NaN translation. RT-safe.
  [[nodiscard]] Eigen::Isometry3d pose(std::span<const double> q) noexcept;

  /// |tip(a) − tip(b)| [mm]. RT-safe.
  [[nodiscard]] double distance_mm(std::span<const double> a, std::span<const double> b) noexcept;

 private:
  RigidBodyModel model_;
  RigidBodyData data_;
  Eigen::VectorXd q_;
  std::vector<int> tracked_;
  std::vector<int> index_;  // index in q_ of each tracked joint
  double instrument_length_ = 0.0;
};

}  // namespace trocar::plant
