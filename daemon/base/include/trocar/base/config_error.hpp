#pragma once
/// @file
/// The one configuration error of trocar and the one way its messages print a number. Every
/// validate() and loader throws ConfigError; what() names the key path, the value and the rule,
/// e.g. "rt.priority: 0 must be in [1, 99]".

#include <stdexcept>
#include <string>

namespace trocar::base {

/// A configuration that cannot be used. Thrown by lifecycle calls only, never on the RT path.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Formats a double the way config messages print it (shortest round-trip form, e.g. "0.25").
std::string format_value(double value);

}  // namespace trocar::base
