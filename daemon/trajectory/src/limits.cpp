#include "trocar/trajectory/limits.hpp"

#include <cmath>

#include "trocar/base/joint_checks.hpp"

namespace trocar::trajectory {
namespace {

// Upper bound of max_duration_s: a day, far beyond any procedure, and far below where the
// nanosecond times of the RT side (int64) lose exactness.
constexpr double kMaxDurationBound = 86400.0;

using base::fail_config;
using base::require_non_negative;
using base::require_positive;

}  // namespace

void validate(const TrajectoryLimits& limits, const std::string& path) {
  if (limits.joints.empty()) fail_config(path + ".joints", "[]", "must list at least one joint");
  for (std::size_t i = 0; i < limits.joints.size(); ++i) {
    const JointLimits& j = limits.joints[i];
    const std::string key = path + ".joints[" + std::to_string(i) + "]";
    base::require_joint(limits.joints, i, key);
    require_positive(key + ".max_velocity", j.max_velocity);
    require_positive(key + ".max_acceleration", j.max_acceleration);
    require_non_negative(key + ".path_tolerance", j.path_tolerance);
    require_non_negative(key + ".goal_tolerance", j.goal_tolerance);
  }
  if (limits.max_points < 1 || limits.max_points > 100000) {
    fail_config(path + ".max_points", std::to_string(limits.max_points), "must be in [1, 100000]");
  }
  require_non_negative(path + ".goal_time_tolerance", limits.goal_time_tolerance);
  if (!std::isfinite(limits.max_duration_s) || limits.max_duration_s <= 0.0 ||
      limits.max_duration_s > kMaxDurationBound) {
    fail_config(path + ".max_duration_s", base::format_value(limits.max_duration_s),
                "must be in (0, " + base::format_value(kMaxDurationBound) + "] s");
  }
  if (limits.submission_slots < 2 || limits.submission_slots > 64) {
    fail_config(path + ".submission_slots", std::to_string(limits.submission_slots),
                "must be in [2, 64]");
  }
}

}  // namespace trocar::trajectory
