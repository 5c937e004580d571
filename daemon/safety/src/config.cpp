#include "trocar/safety/config.hpp"

#include <cmath>

#include "trocar/base/joint_checks.hpp"
#include "trocar/rt/spsc_ring.hpp"

namespace trocar::safety {
namespace {

using base::fail_config;
using base::require_non_negative;
using base::require_positive;

void at_least_one(const std::string& key, std::uint32_t value) {
  if (value < 1) fail_config(key, std::to_string(value), "must be ≥ 1");
}

}  // namespace

void validate(const SupervisorConfig& config, const std::string& path) {
  if (config.joints.empty()) fail_config(path + ".joints", "[]", "must list at least one joint");
  for (std::size_t i = 0; i < config.joints.size(); ++i) {
    const JointSafetyConfig& j = config.joints[i];
    const std::string key = path + ".joints[" + std::to_string(i) + "]";
    base::require_joint(config.joints, i, key);
    require_positive(key + ".max_torque", j.max_torque);
    require_positive(key + ".following_error_window", j.following_error_window);
    require_non_negative(key + ".stiffness", j.stiffness);
    require_non_negative(key + ".output_weight_bound", j.output_weight_bound);
  }
  require_positive(path + ".link_consistency_tolerance", config.link_consistency_tolerance);
  at_least_one(path + ".link_consistency_cycles", config.link_consistency_cycles);
  at_least_one(path + ".following_error_timeout_cycles", config.following_error_timeout_cycles);
  at_least_one(path + ".max_consecutive_overruns", config.max_consecutive_overruns);
  at_least_one(path + ".enable_timeout_cycles", config.enable_timeout_cycles);
  at_least_one(path + ".fault_reset_cycles", config.fault_reset_cycles);
  at_least_one(path + ".mode_blend_cycles", config.mode_blend_cycles);
  const auto mode = static_cast<unsigned>(config.initial_mode);
  if (mode > static_cast<unsigned>(control::ControlMode::kComputedTorque)) {
    fail_config(path + ".initial_mode", std::to_string(mode),
                "is not pd, adaptive or computed_torque");
  }
  if (!rt::is_power_of_two(config.event_capacity)) {
    fail_config(path + ".event_capacity", std::to_string(config.event_capacity),
                "must be a power of two");
  }
}

}  // namespace trocar::safety
