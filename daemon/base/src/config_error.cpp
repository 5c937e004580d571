#include "trocar/base/config_error.hpp"

#include <charconv>
#include <system_error>

namespace trocar::base {

std::string format_value(double value) {
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  if (result.ec != std::errc{}) return "?";
  return std::string(buffer, result.ptr);
}

}  // namespace trocar::base
