#include "trocar/trajectory/plan.hpp"

#include <algorithm>
#include <cmath>

namespace trocar::trajectory {
namespace {

// Relative slack on limit comparisons so a spline that touches a limit exactly (e.g. planned at
// the limit) is not refused for rounding.
constexpr double kSlack = 1e-9;

bool above(double value, double limit) noexcept {
  return value > limit + kSlack * (1.0 + std::abs(limit));
}

Violation make(Reason reason, int point, int column, int joint, double value = 0.0,
               double limit = 0.0, double time = -1.0, bool along_path = false) noexcept {
  Violation v;
  v.reason = reason;
  v.point = point;
  v.column = column;
  v.joint = joint;
  v.value = value;
  v.limit = limit;
  v.time = time;
  v.along_path = along_path;
  return v;
}

// Checks one segment of joint `joint` ending at `point` that starts at absolute time t0.
// Positions must stay in [lo, hi].
Violation check_segment(const Segment& s, const JointLimits& jl, double lo, double hi, int point,
                        int column, int joint, double t0) noexcept {
  // Finite inputs can still give non-finite coefficients (overflow); a NaN would pass every
  // comparison below, so it is refused first.
  for (double c : s.c) {
    if (!std::isfinite(c)) return make(Reason::kNonFinite, point, column, joint, c, 0.0, t0, true);
  }
  if (!std::isfinite(s.duration)) {
    return make(Reason::kNonFinite, point, column, joint, s.duration, 0.0, t0, true);
  }
  const Range p = range(s, Quantity::kPosition);
  if (p.min < lo - kSlack * (1.0 + std::abs(lo))) {
    return make(Reason::kPositionLimit, point, column, joint, p.min, lo, t0 + p.min_at, true);
  }
  if (above(p.max, hi)) {
    return make(Reason::kPositionLimit, point, column, joint, p.max, hi, t0 + p.max_at, true);
  }
  const Range v = range(s, Quantity::kVelocity);
  if (above(-v.min, jl.max_velocity)) {
    return make(Reason::kVelocityLimit, point, column, joint, v.min, jl.max_velocity, t0 + v.min_at,
                true);
  }
  if (above(v.max, jl.max_velocity)) {
    return make(Reason::kVelocityLimit, point, column, joint, v.max, jl.max_velocity, t0 + v.max_at,
                true);
  }
  const Range a = range(s, Quantity::kAcceleration);
  if (above(-a.min, jl.max_acceleration)) {
    return make(Reason::kAccelerationLimit, point, column, joint, a.min, jl.max_acceleration,
                t0 + a.min_at, true);
  }
  if (above(a.max, jl.max_acceleration)) {
    return make(Reason::kAccelerationLimit, point, column, joint, a.max, jl.max_acceleration,
                t0 + a.max_at, true);
  }
  return Violation{};
}

bool finite_all(const std::vector<double>& values, std::size_t& bad) noexcept {
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (!std::isfinite(values[i])) {
      bad = i;
      return false;
    }
  }
  return true;
}

// Fritsch–Butland weighted harmonic mean of two slopes (0 at a local extremum), the velocity
// estimate of the positions-only profile: it never exceeds 3·min(|d0|, |d1|), so the estimate
// itself introduces no overshoot (Fritsch & Butland 1984, eq. 5).
double monotone_velocity(double d0, double h0, double d1, double h1) noexcept {
  if (d0 * d1 <= 0.0) return 0.0;
  const double w0 = 2.0 * h1 + h0;
  const double w1 = h1 + 2.0 * h0;
  return (w0 + w1) / (w0 / d0 + w1 / d1);
}

}  // namespace

const char* to_string(Reason reason) noexcept {
  switch (reason) {
    case Reason::kNone:
      return "none";
    case Reason::kNoJoints:
      return "no_joints";
    case Reason::kEmpty:
      return "empty";
    case Reason::kTooManyPoints:
      return "too_many_points";
    case Reason::kUnknownJoint:
      return "unknown_joint";
    case Reason::kDuplicateJoint:
      return "duplicate_joint";
    case Reason::kSizeMismatch:
      return "size_mismatch";
    case Reason::kNonFinite:
      return "non_finite";
    case Reason::kNonIncreasingTime:
      return "non_increasing_time";
    case Reason::kPositionLimit:
      return "position_limit";
    case Reason::kVelocityLimit:
      return "velocity_limit";
    case Reason::kAccelerationLimit:
      return "acceleration_limit";
    case Reason::kInvalidTolerance:
      return "invalid_tolerance";
    case Reason::kBusy:
      return "busy";
    case Reason::kPathTolerance:
      return "path_tolerance";
    case Reason::kGoalTolerance:
      return "goal_tolerance";
    case Reason::kHeld:
      return "held";
    case Reason::kStopped:
      return "stopped";
    case Reason::kDurationTooLong:
      return "duration_too_long";
  }
  return "invalid";
}

Plan::Plan(std::size_t max_points, std::size_t joint_count)
    : max_points_(std::max<std::size_t>(1, max_points)),
      joint_count_(joint_count),
      follows_(joint_count, 0),
      times_(max_points_, 0.0),
      knots_(max_points_ * joint_count),
      segments_(std::max<std::size_t>(1, max_points_ - 1) * joint_count),
      end_(joint_count),
      path_tol_(joint_count, 0.0),
      goal_tol_(joint_count, 0.0) {}

namespace {

// The steps of prepare(), each returning its violation (ok() when none). `joint_of` maps a
// trajectory column to the daemon's joint.

// Joints named, points there, not too many; every column names a configured joint, once.
Violation check_structure(const JointTrajectory& trajectory, const TrajectoryLimits& limits,
                          std::size_t max_points, std::size_t plan_joints,
                          std::vector<int>& joint_of) {
  const std::size_t n_joints = limits.joints.size();
  const auto& names = trajectory.joint_names;
  const std::size_t m = names.size();
  const std::size_t n = trajectory.points.size();
  if (m == 0) return make(Reason::kNoJoints, -1, -1, -1);
  if (n == 0) return make(Reason::kEmpty, -1, -1, -1);
  if (n > max_points) {
    return make(Reason::kTooManyPoints, -1, -1, -1, static_cast<double>(n),
                static_cast<double>(max_points));
  }
  if (plan_joints != n_joints) {
    return make(Reason::kSizeMismatch, -1, -1, -1, static_cast<double>(plan_joints),
                static_cast<double>(n_joints));
  }
  joint_of.assign(m, -1);
  for (std::size_t c = 0; c < m; ++c) {
    const auto col = static_cast<int>(c);
    for (std::size_t j = 0; j < n_joints; ++j) {
      if (limits.joints[j].name == names[c]) joint_of[c] = static_cast<int>(j);
    }
    if (joint_of[c] < 0) return make(Reason::kUnknownJoint, -1, col, -1);
    for (std::size_t k = 0; k < c; ++k) {
      if (names[k] == names[c]) return make(Reason::kDuplicateJoint, -1, col, joint_of[c]);
    }
  }
  return Violation{};
}

// Every point has the same fields, all finite, at increasing times, within the longest duration.
Violation check_points(const JointTrajectory& trajectory, const TrajectoryLimits& limits,
                       const std::vector<int>& joint_of) {
  const auto& points = trajectory.points;
  const std::size_t m = trajectory.joint_names.size();
  const std::size_t n = points.size();
  const bool has_v = !points[0].velocities.empty();
  const bool has_a = !points[0].accelerations.empty();
  for (std::size_t k = 0; k < n; ++k) {
    const auto pk = static_cast<int>(k);
    const TrajectoryPoint& p = points[k];
    if (p.positions.size() != m) {
      return make(Reason::kSizeMismatch, pk, -1, -1, static_cast<double>(p.positions.size()),
                  static_cast<double>(m));
    }
    if (p.velocities.empty() == has_v || (has_v && p.velocities.size() != m)) {
      return make(Reason::kSizeMismatch, pk, -1, -1, static_cast<double>(p.velocities.size()),
                  static_cast<double>(has_v ? m : 0));
    }
    if (p.accelerations.empty() == has_a || (has_a && p.accelerations.size() != m)) {
      return make(Reason::kSizeMismatch, pk, -1, -1, static_cast<double>(p.accelerations.size()),
                  static_cast<double>(has_a ? m : 0));
    }
    if (has_a && !has_v)
      return make(Reason::kSizeMismatch, pk, -1, -1, 0.0, static_cast<double>(m));
    std::size_t bad = 0;
    if (!std::isfinite(p.time_from_start)) {
      return make(Reason::kNonFinite, pk, -1, -1, p.time_from_start);
    }
    if (!finite_all(p.positions, bad) || !finite_all(p.velocities, bad) ||
        !finite_all(p.accelerations, bad)) {
      return make(Reason::kNonFinite, pk, static_cast<int>(bad), joint_of[bad]);
    }
    const double previous = k == 0 ? 0.0 : points[k - 1].time_from_start;
    if (!(p.time_from_start > previous)) {
      return make(Reason::kNonIncreasingTime, pk, -1, -1, p.time_from_start, previous);
    }
  }
  if (const double duration = points[n - 1].time_from_start; duration > limits.max_duration_s) {
    return make(Reason::kDurationTooLong, static_cast<int>(n - 1), -1, -1, duration,
                limits.max_duration_s);
  }
  return Violation{};
}

// Per-column path and goal tolerances (none, or one finite, non-negative value per column) and
// the goal time tolerance (`goal_time`, the trajectory's or the configured one).
Violation check_tolerances(const JointTrajectory& trajectory, const std::vector<int>& joint_of,
                           double goal_time) {
  const std::size_t m = trajectory.joint_names.size();
  const auto per_column = [&](const std::vector<double>& tol) -> Violation {
    if (tol.empty()) return Violation{};
    if (tol.size() != m) {
      return make(Reason::kInvalidTolerance, -1, -1, -1, static_cast<double>(tol.size()),
                  static_cast<double>(m));
    }
    for (std::size_t c = 0; c < m; ++c) {
      if (!std::isfinite(tol[c]) || tol[c] < 0.0) {
        return make(Reason::kInvalidTolerance, -1, static_cast<int>(c), joint_of[c], tol[c]);
      }
    }
    return Violation{};
  };
  if (Violation v = per_column(trajectory.path_tolerance); !v.ok()) return v;
  if (Violation v = per_column(trajectory.goal_tolerance); !v.ok()) return v;
  if (!std::isfinite(goal_time) || goal_time < 0.0) {
    return make(Reason::kInvalidTolerance, -1, -1, -1, goal_time);
  }
  return Violation{};
}

// The soft position, velocity and acceleration limits at the points themselves.
Violation check_point_limits(const JointTrajectory& trajectory, const TrajectoryLimits& limits,
                             const std::vector<int>& joint_of) {
  const auto& points = trajectory.points;
  const bool has_v = !points[0].velocities.empty();
  const bool has_a = !points[0].accelerations.empty();
  for (std::size_t k = 0; k < points.size(); ++k) {
    const auto pk = static_cast<int>(k);
    const TrajectoryPoint& p = points[k];
    for (std::size_t c = 0; c < joint_of.size(); ++c) {
      const int j = joint_of[c];
      const JointLimits& jl = limits.joints[static_cast<std::size_t>(j)];
      const auto col = static_cast<int>(c);
      const double t = p.time_from_start;
      if (p.positions[c] < jl.min_position) {
        return make(Reason::kPositionLimit, pk, col, j, p.positions[c], jl.min_position, t);
      }
      if (p.positions[c] > jl.max_position) {
        return make(Reason::kPositionLimit, pk, col, j, p.positions[c], jl.max_position, t);
      }
      if (has_v && above(std::abs(p.velocities[c]), jl.max_velocity)) {
        return make(Reason::kVelocityLimit, pk, col, j, p.velocities[c], jl.max_velocity, t);
      }
      if (has_a && above(std::abs(p.accelerations[c]), jl.max_acceleration)) {
        return make(Reason::kAccelerationLimit, pk, col, j, p.accelerations[c], jl.max_acceleration,
                    t);
      }
    }
  }
  return Violation{};
}

// The limits along every laid-out segment, and along the hold after the last point: a trajectory
// that ends moving decelerates within the acceleration limit (stop()), and that ramp must stay
// inside the soft limits too.
Violation check_spline_limits(const Plan& plan, const TrajectoryLimits& limits,
                              const std::vector<int>& joint_of) {
  const std::size_t n = plan.point_count();
  for (std::size_t k = 0; k + 1 < n; ++k) {
    for (std::size_t c = 0; c < joint_of.size(); ++c) {
      const auto j = static_cast<std::size_t>(joint_of[c]);
      const JointLimits& jl = limits.joints[j];
      Violation v =
          check_segment(plan.segment(k, j), jl, jl.min_position, jl.max_position,
                        static_cast<int>(k + 1), static_cast<int>(c), joint_of[c], plan.time(k));
      if (!v.ok()) return v;
    }
  }
  for (std::size_t c = 0; c < joint_of.size(); ++c) {
    const auto j = static_cast<std::size_t>(joint_of[c]);
    const JointLimits& jl = limits.joints[j];
    const Segment hold = stop(plan.end_state(j), jl.max_acceleration);
    if (hold.duration <= 0.0) continue;
    Violation v = check_segment(hold, jl, jl.min_position, jl.max_position, static_cast<int>(n - 1),
                                static_cast<int>(c), joint_of[c], plan.time(n - 1));
    if (!v.ok()) return v;
  }
  return Violation{};
}

// The stitch from `start` (the state the trajectory starts from, one per joint; none: no check)
// to point 0, its violation naming the trajectory's column of the joint.
Violation check_stitch(const Plan& plan, std::span<const JointState> start,
                       const TrajectoryLimits& limits, const std::vector<int>& joint_of) {
  const std::size_t n_joints = limits.joints.size();
  if (start.size() != n_joints) return Violation{};
  std::vector<Segment> scratch(n_joints);
  Violation v = stitch(plan, start, limits, scratch);
  if (!v.ok()) {
    for (std::size_t c = 0; c < joint_of.size(); ++c) {
      if (joint_of[c] == v.joint) v.column = static_cast<int>(c);
    }
  }
  return v;
}

}  // namespace

void Plan::lay_out(const JointTrajectory& trajectory, const TrajectoryLimits& limits,
                   std::span<const JointState> start, const std::vector<int>& joint_of,
                   double goal_time) {
  const std::size_t n_joints = limits.joints.size();
  const auto& points = trajectory.points;
  const std::size_t n = points.size();
  const bool has_v = !points[0].velocities.empty();
  const bool has_a = !points[0].accelerations.empty();
  profile_ = has_a ? Profile::kQuintic : (has_v ? Profile::kCubic : Profile::kPositionsOnly);
  point_count_ = n;
  start_ns_ = trajectory.start_time_ns.value_or(Plan::kStartNow);
  goal_time_tol_ = goal_time;
  std::fill(follows_.begin(), follows_.end(), std::uint8_t{0});
  for (std::size_t k = 0; k < n; ++k) times_[k] = points[k].time_from_start;
  for (std::size_t j = 0; j < n_joints; ++j) {
    path_tol_[j] = limits.joints[j].path_tolerance;
    goal_tol_[j] = limits.joints[j].goal_tolerance;
  }
  const bool have_start = start.size() == n_joints;
  for (std::size_t c = 0; c < joint_of.size(); ++c) {
    const auto j = static_cast<std::size_t>(joint_of[c]);
    follows_[j] = 1;
    if (!trajectory.path_tolerance.empty()) path_tol_[j] = trajectory.path_tolerance[c];
    if (!trajectory.goal_tolerance.empty()) goal_tol_[j] = trajectory.goal_tolerance[c];
    lay_out_column(trajectory, c, j, have_start ? &start[j] : nullptr);
  }
}

void Plan::lay_out_column(const JointTrajectory& trajectory, std::size_t column, std::size_t joint,
                          const JointState* start) {
  const auto& points = trajectory.points;
  const std::size_t n = points.size();
  const std::size_t c = column;
  const std::size_t j = joint;
  const bool has_v = profile_ != Profile::kPositionsOnly;
  const bool has_a = profile_ == Profile::kQuintic;
  for (std::size_t k = 0; k < n; ++k) {
    JointState& knot = knots_[k * joint_count_ + j];
    knot.position = points[k].positions[c];
    knot.velocity = has_v ? points[k].velocities[c] : 0.0;
    knot.acceleration = has_a ? points[k].accelerations[c] : 0.0;
  }
  if (profile_ == Profile::kPositionsOnly) {
    // Velocities from the neighbouring slopes; the slope into point 0 comes from the current
    // state when known. Zero at the last point and zero accelerations everywhere.
    double prev_p = start != nullptr ? start->position : points[0].positions[c];
    double prev_t = 0.0;
    for (std::size_t k = 0; k + 1 < n; ++k) {
      const double pk = points[k].positions[c];
      const double tk = points[k].time_from_start;
      const double h0 = tk - prev_t;
      const double h1 = points[k + 1].time_from_start - tk;
      const double d0 = (pk - prev_p) / h0;
      const double d1 = (points[k + 1].positions[c] - pk) / h1;
      knots_[k * joint_count_ + j].velocity = monotone_velocity(d0, h0, d1, h1);
      prev_p = pk;
      prev_t = tk;
    }
  }
  for (std::size_t k = 0; k + 1 < n; ++k) {
    const JointState& a = knots_[k * joint_count_ + j];
    const JointState& b = knots_[(k + 1) * joint_count_ + j];
    const double T = times_[k + 1] - times_[k];
    segments_[k * joint_count_ + j] = profile_ == Profile::kCubic
                                          ? cubic(a.position, a.velocity, b.position, b.velocity, T)
                                          : quintic(a, b, T);
  }
  if (profile_ == Profile::kCubic) {
    // Knot accelerations are those of the cubic segments: the stitch ends with the acceleration
    // segment 0 starts with, so the join to it is C².
    knots_[j].acceleration = n > 1 ? 2.0 * segments_[j].c[2] : 0.0;
  }
  end_[j] = n > 1 ? segments_[(n - 2) * joint_count_ + j].end() : knots_[j];
}

Violation prepare(const JointTrajectory& trajectory, const TrajectoryLimits& limits,
                  std::span<const JointState> start, Plan& plan) {
  std::vector<int> joint_of;  // column → daemon joint
  if (Violation v =
          check_structure(trajectory, limits, std::min(limits.max_points, plan.max_points_),
                          plan.joint_count_, joint_of);
      !v.ok()) {
    return v;
  }
  if (Violation v = check_points(trajectory, limits, joint_of); !v.ok()) return v;
  const double goal_time = trajectory.goal_time_tolerance.value_or(limits.goal_time_tolerance);
  if (Violation v = check_tolerances(trajectory, joint_of, goal_time); !v.ok()) return v;
  if (Violation v = check_point_limits(trajectory, limits, joint_of); !v.ok()) return v;

  plan.lay_out(trajectory, limits, start, joint_of, goal_time);
  if (Violation v = check_spline_limits(plan, limits, joint_of); !v.ok()) return v;
  if (Violation v = check_stitch(plan, start, limits, joint_of); !v.ok()) return v;
  return Violation{};
}

Violation stitch(const Plan& plan, std::span<const JointState> current,
                 const TrajectoryLimits& limits, std::span<Segment> out,
                 std::span<const double> delay_s) noexcept {
  const std::size_t n_joints = plan.joint_count();
  if (current.size() != n_joints || out.size() != n_joints || limits.joints.size() != n_joints ||
      (!delay_s.empty() && delay_s.size() != n_joints)) {
    return make(Reason::kSizeMismatch, 0, -1, -1, static_cast<double>(current.size()),
                static_cast<double>(n_joints));
  }
  const double t0 = plan.time(0);
  for (std::size_t j = 0; j < n_joints; ++j) {
    if (!plan.follows(j)) continue;
    const double delay = delay_s.empty() ? 0.0 : delay_s[j];
    out[j] = quintic(current[j], plan.knot(0, j), t0 - delay);
    const JointLimits& jl = limits.joints[j];
    const double lo = std::min(jl.min_position, current[j].position);
    const double hi = std::max(jl.max_position, current[j].position);
    Violation v = check_segment(out[j], jl, lo, hi, 0, -1, static_cast<int>(j), delay);
    if (!v.ok()) return v;
  }
  return Violation{};
}

ValidationResult validate(const JointTrajectory& trajectory, const TrajectoryLimits& limits,
                          std::span<const JointState> start) {
  Plan plan(
      std::min<std::size_t>(std::max<std::size_t>(trajectory.points.size(), 1), limits.max_points),
      limits.joints.size());
  ValidationResult result;
  result.violation = prepare(trajectory, limits, start, plan);
  if (!result.ok()) result.text = describe(result.violation, limits, trajectory.joint_names);
  return result;
}

std::string describe(const Violation& v, const TrajectoryLimits& limits,
                     std::span<const std::string> joint_names) {
  std::string where;
  if (v.point >= 0) where = "point " + std::to_string(v.point);
  std::string joint;
  if (v.column >= 0 && static_cast<std::size_t>(v.column) < joint_names.size()) {
    joint = joint_names[static_cast<std::size_t>(v.column)];
  } else if (v.joint >= 0 && static_cast<std::size_t>(v.joint) < limits.joints.size()) {
    joint = limits.joints[static_cast<std::size_t>(v.joint)].name;
  }
  if (!joint.empty()) where += (where.empty() ? "" : ", ") + std::string("joint '") + joint + "'";
  const std::string prefix = where.empty() ? "" : where + ": ";
  std::string at;
  if (v.time >= 0.0) at = " at t = " + base::format_value(v.time) + " s";
  if (v.along_path) {
    at += v.point == 0 ? " on the way from the current desired state to point 0"
                       : " along the spline from point " + std::to_string(v.point - 1);
  }
  switch (v.reason) {
    case Reason::kNone:
      return "ok";
    case Reason::kNoJoints:
      return "no joint names";
    case Reason::kEmpty:
      return "no points";
    case Reason::kTooManyPoints:
      return base::format_value(v.value) + " points, more than the maximum " +
             base::format_value(v.limit);
    case Reason::kUnknownJoint:
      return prefix + "unknown joint";
    case Reason::kDuplicateJoint:
      return prefix + "joint named twice";
    case Reason::kSizeMismatch:
      return prefix + "field has " + base::format_value(v.value) + " values, expected " +
             base::format_value(v.limit) +
             " (positions one per joint; velocities/accelerations on every point or none, "
             "accelerations only with velocities)";
    case Reason::kNonFinite:
      return prefix + "non-finite value" + (v.column < 0 ? " in time_from_start" : "");
    case Reason::kNonIncreasingTime:
      return prefix + "time_from_start " + base::format_value(v.value) + " s must be > " +
             base::format_value(v.limit) + " s" +
             (v.point == 0 ? " (the trajectory starts from the current desired state at t = 0)"
                           : " (the previous point's time)");
    case Reason::kPositionLimit:
      return prefix + "position " + base::format_value(v.value) + at + " outside the soft limit " +
             base::format_value(v.limit);
    case Reason::kVelocityLimit:
      return prefix + "velocity " + base::format_value(v.value) + at + " exceeds the limit " +
             base::format_value(v.limit);
    case Reason::kAccelerationLimit:
      return prefix + "acceleration " + base::format_value(v.value) + at + " exceeds the limit " +
             base::format_value(v.limit);
    case Reason::kInvalidTolerance:
      return prefix + "tolerance " + base::format_value(v.value) +
             " invalid (one per joint name, finite and ≥ 0)";
    case Reason::kBusy:
      return "every submission slot is in flight; poll outcomes and retry";
    case Reason::kPathTolerance:
      return prefix + "following error " + base::format_value(v.value) + at +
             " exceeds the path tolerance " + base::format_value(v.limit);
    case Reason::kGoalTolerance:
      return prefix + "final error " + base::format_value(v.value) +
             " still above the goal tolerance " + base::format_value(v.limit) + at;
    case Reason::kHeld:
      return "stopped by the hold command";
    case Reason::kStopped:
      return "stopped by the supervisor (disable, fault, e-stop or reset)";
    case Reason::kDurationTooLong:
      return prefix + "duration " + base::format_value(v.value) +
             " s (time_from_start of the last point) exceeds the limit " +
             base::format_value(v.limit) + " s (trajectory.max_duration_s)";
  }
  return "invalid reason";
}

}  // namespace trocar::trajectory
