#include "trocar/safety/config.hpp"

#include <cmath>

#include "trocar/rt/spsc_ring.hpp"

namespace trocar::safety {
namespace {

[[noreturn]] void fail(const std::string& key, const std::string& value, const std::string& rule) {
  throw ConfigError(key + ": " + value + " " + rule);
}

void positive(const std::string& key, double value) {
  if (!std::isfinite(value) || value <= 0.0) fail(key, rt::format_value(value), "must be > 0");
}

void non_negative(const std::string& key, double value) {
  if (!std::isfinite(value) || value < 0.0) fail(key, rt::format_value(value), "must be ≥ 0");
}

void at_least_one(const std::string& key, std::uint32_t value) {
  if (value < 1) fail(key, std::to_string(value), "must be ≥ 1");
}

}  // namespace

void validate(const SupervisorConfig& config, const std::string& path) {
  if (config.joints.empty()) fail(path + ".joints", "[]", "must list at least one joint");
  for (std::size_t i = 0; i < config.joints.size(); ++i) {
    const JointSafetyConfig& j = config.joints[i];
    const std::string key = path + ".joints[" + std::to_string(i) + "]";
    if (j.name.empty()) fail(key + ".name", "\"\"", "must not be empty");
    for (std::size_t k = 0; k < i; ++k) {
      if (config.joints[k].name == j.name) {
        fail(key + ".name", "\"" + j.name + "\"", "is already joints[" + std::to_string(k) + "]");
      }
    }
    if (!std::isfinite(j.min_position)) {
      fail(key + ".min_position", rt::format_value(j.min_position), "must be finite");
    }
    if (!std::isfinite(j.max_position) || j.max_position <= j.min_position) {
      fail(key + ".max_position", rt::format_value(j.max_position),
           "must be finite and > min_position (" + rt::format_value(j.min_position) + ")");
    }
    positive(key + ".max_torque", j.max_torque);
    positive(key + ".following_error_window", j.following_error_window);
    non_negative(key + ".stiffness", j.stiffness);
    non_negative(key + ".output_weight_bound", j.output_weight_bound);
  }
  positive(path + ".link_consistency_tolerance", config.link_consistency_tolerance);
  at_least_one(path + ".link_consistency_cycles", config.link_consistency_cycles);
  at_least_one(path + ".following_error_timeout_cycles", config.following_error_timeout_cycles);
  at_least_one(path + ".max_consecutive_overruns", config.max_consecutive_overruns);
  at_least_one(path + ".enable_timeout_cycles", config.enable_timeout_cycles);
  at_least_one(path + ".fault_reset_cycles", config.fault_reset_cycles);
  at_least_one(path + ".mode_blend_cycles", config.mode_blend_cycles);
  const auto mode = static_cast<unsigned>(config.initial_mode);
  if (mode > static_cast<unsigned>(Mode::kComputedTorque)) {
    fail(path + ".initial_mode", std::to_string(mode), "is not pd, adaptive or computed_torque");
  }
  if (!rt::is_power_of_two(config.event_capacity)) {
    fail(path + ".event_capacity", std::to_string(config.event_capacity), "must be a power of two");
  }
}

const char* to_string(Mode mode) noexcept {
  switch (mode) {
    case Mode::kPd:
      return "pd";
    case Mode::kAdaptive:
      return "adaptive";
    case Mode::kComputedTorque:
      return "computed_torque";
  }
  return "invalid";
}

bool parse(const std::string& text, Mode& out) noexcept {
  if (text == "pd") {
    out = Mode::kPd;
  } else if (text == "adaptive") {
    out = Mode::kAdaptive;
  } else if (text == "computed_torque") {
    out = Mode::kComputedTorque;
  } else {
    return false;
  }
  return true;
}

}  // namespace trocar::safety
