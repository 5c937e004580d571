#pragma once
/// @file
/// The checks every per-joint configuration list shares (the supervisor's hard limits and the
/// trajectory soft limits): one place, so both refuse a joint with the same words. Each throws
/// ConfigError "<key>: <value> <rule>". Lifecycle only, never on the RT path.

#include <cstddef>
#include <string>

#include "trocar/base/config_error.hpp"

namespace trocar::base {

/// Throws ConfigError(key + ": " + value + " " + rule).
[[noreturn]] void fail_config(const std::string& key, const std::string& value,
                              const std::string& rule);

/// `value` finite and > 0, else "<key>: <value> must be > 0".
void require_positive(const std::string& key, double value);

/// `value` finite and ≥ 0, else "<key>: <value> must be ≥ 0".
void require_non_negative(const std::string& key, double value);

/// A position range: min finite, max finite and > min. `key` is the joint's, e.g.
/// "safety.joints[1]".
void require_position_range(const std::string& key, double min_position, double max_position);

/// The identity and range of joints[i] (any list of structs with `name`, `min_position` and
/// `max_position`): the name is non-empty and not that of an earlier joint, the range valid.
/// `key` is "<path>.joints[i]".
template <class Joints>
void require_joint(const Joints& joints, std::size_t i, const std::string& key) {
  const auto& j = joints[i];
  if (j.name.empty()) fail_config(key + ".name", "\"\"", "must not be empty");
  for (std::size_t k = 0; k < i; ++k) {
    if (joints[k].name == j.name) {
      fail_config(key + ".name", "\"" + j.name + "\"",
                  "is already joints[" + std::to_string(k) + "]");
    }
  }
  require_position_range(key, j.min_position, j.max_position);
}

}  // namespace trocar::base
