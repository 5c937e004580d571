#pragma once
/// @file
/// Text from outside (ids, names) as it may appear in the daemon's log: escaped and quoted.

#include <string>
#include <string_view>

namespace trocar::bridge::log_text {

/// `s` with control bytes, DEL and backslash escaped.
inline std::string printable(std::string_view s) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out;
  for (const char c : s) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '\\') {
      out += "\\\\";
    } else if (u < 0x20 || u == 0x7f) {
      out += "\\x";
      out += kHex[u >> 4];
      out += kHex[u & 0xf];
    } else {
      out += c;
    }
  }
  return out;
}

/// printable(s) in single quotes.
inline std::string quoted(std::string_view s) { return "'" + printable(s) + "'"; }

}  // namespace trocar::bridge::log_text
