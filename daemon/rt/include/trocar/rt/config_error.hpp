#pragma once
/// @file
/// The exception thrown by the validate() functions of the RT-side configs (rt, trajectory,
/// safety). what() names the key path, the value and the rule, e.g.
/// "rt.priority: 0 must be in [1, 99]".

#include <stdexcept>
#include <string>

namespace trocar::rt {

/// A configuration that cannot be used. Thrown by validate() only (lifecycle, never RT).
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Formats a double the way config messages print it (shortest round-trip form, e.g. "0.25").
std::string format_value(double value);

}  // namespace trocar::rt
