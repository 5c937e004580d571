#include "trocar/trajectory/limits.hpp"

#include <cmath>

namespace trocar::trajectory {
namespace {

// Upper bound of max_duration_s: a day, far beyond any procedure, and far below where the
// nanosecond times of the RT side (int64) lose exactness.
constexpr double kMaxDurationBound = 86400.0;

[[noreturn]] void fail(const std::string& key, const std::string& value, const std::string& rule) {
  throw base::ConfigError(key + ": " + value + " " + rule);
}

void positive(const std::string& key, double value) {
  if (!std::isfinite(value) || value <= 0.0) fail(key, base::format_value(value), "must be > 0");
}

void non_negative(const std::string& key, double value) {
  if (!std::isfinite(value) || value < 0.0) fail(key, base::format_value(value), "must be ≥ 0");
}

}  // namespace

void validate(const TrajectoryLimits& limits, const std::string& path) {
  if (limits.joints.empty()) fail(path + ".joints", "[]", "must list at least one joint");
  for (std::size_t i = 0; i < limits.joints.size(); ++i) {
    const JointLimits& j = limits.joints[i];
    const std::string key = path + ".joints[" + std::to_string(i) + "]";
    if (j.name.empty()) fail(key + ".name", "\"\"", "must not be empty");
    for (std::size_t k = 0; k < i; ++k) {
      if (limits.joints[k].name == j.name) {
        fail(key + ".name", "\"" + j.name + "\"", "is already joints[" + std::to_string(k) + "]");
      }
    }
    if (!std::isfinite(j.min_position)) {
      fail(key + ".min_position", base::format_value(j.min_position), "must be finite");
    }
    if (!std::isfinite(j.max_position) || j.max_position <= j.min_position) {
      fail(key + ".max_position", base::format_value(j.max_position),
           "must be finite and > min_position (" + base::format_value(j.min_position) + ")");
    }
    positive(key + ".max_velocity", j.max_velocity);
    positive(key + ".max_acceleration", j.max_acceleration);
    non_negative(key + ".path_tolerance", j.path_tolerance);
    non_negative(key + ".goal_tolerance", j.goal_tolerance);
  }
  if (limits.max_points < 1 || limits.max_points > 100000) {
    fail(path + ".max_points", std::to_string(limits.max_points), "must be in [1, 100000]");
  }
  non_negative(path + ".goal_time_tolerance", limits.goal_time_tolerance);
  if (!std::isfinite(limits.max_duration_s) || limits.max_duration_s <= 0.0 ||
      limits.max_duration_s > kMaxDurationBound) {
    fail(path + ".max_duration_s", base::format_value(limits.max_duration_s),
         "must be in (0, " + base::format_value(kMaxDurationBound) + "] s");
  }
  if (limits.submission_slots < 2 || limits.submission_slots > 64) {
    fail(path + ".submission_slots", std::to_string(limits.submission_slots), "must be in [2, 64]");
  }
}

}  // namespace trocar::trajectory
