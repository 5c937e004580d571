#pragma once
/// @file
/// Validation and preparation of a trajectory into a preallocated Plan (knots and spline segments
/// per joint), and the RT-safe check of the segment that stitches the plan to the current state.

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "trocar/trajectory/limits.hpp"
#include "trocar/trajectory/polynomial.hpp"
#include "trocar/trajectory/trajectory.hpp"

namespace trocar::trajectory {

/// How the points are interpolated (from the fields given, see TrajectoryPoint).
enum class Profile : std::uint8_t { kQuintic, kCubic, kPositionsOnly };

/// A validated trajectory, laid out for allocation-free sampling. Storage for max_points × joints
/// is allocated at construction; prepare() fills it without reallocating.
class Plan {
 public:
  /// Value of start_ns() for "start at the next tick".
  static constexpr std::int64_t kStartNow = INT64_MIN;

  Plan(std::size_t max_points, std::size_t joint_count);

  [[nodiscard]] std::uint64_t id() const noexcept { return id_; }
  void set_id(std::uint64_t id) noexcept { id_ = id; }
  [[nodiscard]] std::int64_t start_ns() const noexcept { return start_ns_; }
  [[nodiscard]] Profile profile() const noexcept { return profile_; }
  [[nodiscard]] std::size_t point_count() const noexcept { return point_count_; }
  [[nodiscard]] std::size_t joint_count() const noexcept { return joint_count_; }
  /// True if the trajectory names daemon joint j.
  [[nodiscard]] bool follows(std::size_t j) const noexcept { return follows_[j] != 0; }
  /// time_from_start of point k [s].
  [[nodiscard]] double time(std::size_t k) const noexcept { return times_[k]; }
  [[nodiscard]] double end_time() const noexcept { return times_[point_count_ - 1]; }
  /// Knot state of daemon joint j at point k (what the spline passes through).
  [[nodiscard]] const JointState& knot(std::size_t k, std::size_t j) const noexcept {
    return knots_[k * joint_count_ + j];
  }
  /// Segment of daemon joint j from point k to point k + 1 (k < point_count − 1).
  [[nodiscard]] const Segment& segment(std::size_t k, std::size_t j) const noexcept {
    return segments_[k * joint_count_ + j];
  }
  /// Where the spline of joint j ends (the state the hold starts from).
  [[nodiscard]] const JointState& end_state(std::size_t j) const noexcept { return end_[j]; }
  [[nodiscard]] double path_tolerance(std::size_t j) const noexcept { return path_tol_[j]; }
  [[nodiscard]] double goal_tolerance(std::size_t j) const noexcept { return goal_tol_[j]; }
  [[nodiscard]] double goal_time_tolerance() const noexcept { return goal_time_tol_; }

  [[nodiscard]] std::size_t max_points() const noexcept { return max_points_; }

 private:
  friend Violation prepare(const JointTrajectory&, const TrajectoryLimits&,
                           std::span<const JointState>, Plan&);

  /// prepare()'s layout step, once every check on the points has passed: the profile, times,
  /// tolerances and, per column (`joint_of`: column → daemon joint), lay_out_column().
  void lay_out(const JointTrajectory& trajectory, const TrajectoryLimits& limits,
               std::span<const JointState> start, const std::vector<int>& joint_of,
               double goal_time);
  /// The knots, segments and end state of daemon joint `joint` from trajectory column `column`;
  /// `start`: where the joint is (positions-only velocity estimates use it), or null.
  void lay_out_column(const JointTrajectory& trajectory, std::size_t column, std::size_t joint,
                      const JointState* start);

  std::size_t max_points_;
  std::size_t joint_count_;
  std::uint64_t id_ = 0;
  std::int64_t start_ns_ = kStartNow;
  Profile profile_ = Profile::kPositionsOnly;
  std::size_t point_count_ = 0;
  std::vector<std::uint8_t> follows_;
  std::vector<double> times_;
  std::vector<JointState> knots_;
  std::vector<Segment> segments_;
  std::vector<JointState> end_;
  std::vector<double> path_tol_;
  std::vector<double> goal_tol_;
  double goal_time_tol_ = 0.0;
};

/// Validates `trajectory` against `limits` and lays it out in `plan` (sized for limits). Checks,
/// in this order: joints, points, sizes, finiteness, times (increasing, the last within
/// max_duration_s), tolerances, limits at the points, then soft position, velocity and
/// acceleration limits along every spline segment (exact extremes, not samples). When `start`
/// holds the state the trajectory starts from (one per joint, see stitch_origin()), the segment
/// from it to point 0 is checked too (and positions-only velocity estimates use it). Non-RT (the
/// plan's storage is reused, but messages are not built here).
/// @return Violation with reason kNone when valid (plan then holds it), else the first failure.
Violation prepare(const JointTrajectory& trajectory, const TrajectoryLimits& limits,
                  std::span<const JointState> start, Plan& plan);

/// Builds the stitch segment of every followed joint: the quintic from `current` (the desired
/// state at activation) to point 0 over time(0), so p, v and a stay continuous; and checks it
/// against the limits. A joint outside its soft limits may move back in (the position bound is
/// widened to include where it is). With `delay_s` (one per joint, each < time(0)), joint j's
/// stitch starts at delay_s[j] instead (the joint rests at `current` until then, e.g. the end of
/// its hold ramp) and lasts time(0) − delay_s[j]. RT-safe.
/// @return a violation with along_path = true and point = 0, or reason kNone.
Violation stitch(const Plan& plan, std::span<const JointState> current,
                 const TrajectoryLimits& limits, std::span<Segment> out,
                 std::span<const double> delay_s = {}) noexcept;

/// The result of validate(): the violation and its text.
struct ValidationResult {
  Violation violation;
  std::string text;  ///< empty when valid.
  [[nodiscard]] bool ok() const noexcept { return violation.ok(); }
};

/// prepare() into a temporary plan, plus the message. Non-RT (allocates).
ValidationResult validate(const JointTrajectory& trajectory, const TrajectoryLimits& limits,
                          std::span<const JointState> start = {});

/// Text naming the reason, point and joint, e.g. "point 3, joint 'wrist_pitch': velocity 2.41 rad/s
/// at t = 1.234 s along the spline from point 2 exceeds the limit 2". Joint names come from
/// `joint_names` when column ≥ 0, else from limits. Non-RT.
std::string describe(const Violation& violation, const TrajectoryLimits& limits,
                     std::span<const std::string> joint_names = {});

}  // namespace trocar::trajectory
