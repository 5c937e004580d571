#include "trocar/rt/config_error.hpp"

#include <charconv>
#include <system_error>

namespace trocar::rt {

std::string format_value(double value) {
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  if (result.ec != std::errc{}) return "?";
  return std::string(buffer, result.ptr);
}

}  // namespace trocar::rt
