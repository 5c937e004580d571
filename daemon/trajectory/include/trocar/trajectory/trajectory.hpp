#pragma once
/// @file
/// A joint trajectory as clients submit it (non-RT, may allocate), and the reasons it can fail.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace trocar::trajectory {

/// One waypoint. Which fields are given picks the interpolation (the same for every point):
/// positions + velocities + accelerations → quintic (C²); positions + velocities → cubic Hermite
/// (C¹); positions only → quintic with velocities estimated (Fritsch–Butland, zero at local
/// extrema, so no overshoot from the estimate), zero acceleration at every point and zero velocity
/// at the last one (C², no linear kinks).
struct TrajectoryPoint {
  std::vector<double> positions;      ///< one per joint name [rad] / [m].
  std::vector<double> velocities;     ///< empty, or one per joint name.
  std::vector<double> accelerations;  ///< empty, or one per joint name (requires velocities).
  double time_from_start = 0.0;       ///< [s] after the start; > 0 and strictly increasing.
};

/// A trajectory for some or all of the daemon's joints. Joints not named hold (decelerating to
/// rest within their acceleration limit from wherever they are).
struct JointTrajectory {
  std::vector<std::string> joint_names;
  std::vector<TrajectoryPoint> points;
  /// CLOCK_MONOTONIC instant [ns] at which time_from_start = 0; nullopt (or an instant already past
  /// when the RT side sees it) starts at the next tick.
  std::optional<std::int64_t> start_time_ns;
  /// Per joint name; empty: the configured defaults (JointLimits::path_tolerance).
  std::vector<double> path_tolerance;
  /// Per joint name; empty: the configured defaults (JointLimits::goal_tolerance).
  std::vector<double> goal_tolerance;
  /// Overrides TrajectoryLimits::goal_time_tolerance when set [s].
  std::optional<double> goal_time_tolerance;
};

/// Why a trajectory was refused or ended without success.
enum class Reason : std::uint8_t {
  kNone = 0,
  // --- refused before acceptance (validation) ---
  kNoJoints,           ///< joint_names is empty.
  kEmpty,              ///< no points.
  kTooManyPoints,      ///< more points than TrajectoryLimits::max_points.
  kUnknownJoint,       ///< a joint name the daemon does not have.
  kDuplicateJoint,     ///< a joint name given twice.
  kSizeMismatch,       ///< a point's field sizes differ from the joint count, or fields mixed.
  kNonFinite,          ///< NaN or infinity in a time, position, velocity or acceleration.
  kNonIncreasingTime,  ///< time_from_start not > 0 and strictly increasing.
  kPositionLimit,      ///< a point or the spline between points leaves the soft limits.
  kVelocityLimit,      ///< |v| above the limit at a point or anywhere along the spline.
  kAccelerationLimit,  ///< |a| above the limit at a point or anywhere along the spline.
  kInvalidTolerance,   ///< a tolerance of the wrong size, negative or non-finite.
  kBusy,               ///< every submission slot is in flight; try again after polling.
  // --- ended after acceptance ---
  kPathTolerance,  ///< |desired − measured| exceeded the path tolerance while moving.
  kGoalTolerance,  ///< not within the goal tolerance by end + goal_time_tolerance.
  kHeld,           ///< the supervisor's hold command stopped it.
  kStopped,        ///< the supervisor disabled, faulted or e-stopped (or the reference was reset).
  // --- refused before acceptance, added later (codes are stable, so appended) ---
  kDurationTooLong,  ///< the last point's time_from_start exceeds TrajectoryLimits::max_duration_s.
};

/// Short stable name of a reason ("velocity_limit", …).
const char* to_string(Reason reason) noexcept;

/// Where and why a trajectory failed; plain data (travels from RT to non-RT in outcomes).
struct Violation {
  Reason reason = Reason::kNone;
  int point = -1;      ///< point index, or -1.
  int column = -1;     ///< index in joint_names, or -1.
  int joint = -1;      ///< index in the daemon's joints (TrajectoryLimits::joints), or -1.
  double value = 0.0;  ///< the offending value (position, velocity, error, …).
  double limit = 0.0;  ///< the bound it broke.
  double time = -1.0;  ///< time from start [s] of the violation, or -1.
  /// True when the violation lies on the spline segment that ends at `point` (from point − 1, or
  /// from the current desired state when point == 0) rather than at the point itself.
  bool along_path = false;

  [[nodiscard]] bool ok() const noexcept { return reason == Reason::kNone; }
};

}  // namespace trocar::trajectory
