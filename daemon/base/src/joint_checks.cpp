#include "trocar/base/joint_checks.hpp"

#include <cmath>

namespace trocar::base {

void fail_config(const std::string& key, const std::string& value, const std::string& rule) {
  throw ConfigError(key + ": " + value + " " + rule);
}

void require_positive(const std::string& key, double value) {
  if (!std::isfinite(value) || value <= 0.0) fail_config(key, format_value(value), "must be > 0");
}

void require_non_negative(const std::string& key, double value) {
  if (!std::isfinite(value) || value < 0.0) fail_config(key, format_value(value), "must be ≥ 0");
}

void require_position_range(const std::string& key, double min_position, double max_position) {
  if (!std::isfinite(min_position)) {
    fail_config(key + ".min_position", format_value(min_position), "must be finite");
  }
  if (!std::isfinite(max_position) || max_position <= min_position) {
    fail_config(key + ".max_position", format_value(max_position),
                "must be finite and > min_position (" + format_value(min_position) + ")");
  }
}

}  // namespace trocar::base
