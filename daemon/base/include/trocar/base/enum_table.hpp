#pragma once
/// @file
/// Enum <-> text from one table: each enum that is read from and written to text (configs, logs)
/// lists its values with their names once, and both directions look them up there, so a value
/// added to the enum and its table cannot be printable but not parseable, or the reverse.

#include <array>
#include <cstddef>
#include <string_view>

namespace trocar::base {

/// One row of an enum's table.
template <class E>
struct EnumName {
  E value;
  const char* name;
};

/// The name of `value` in `table`, or `fallback` if the value has none. RT-safe.
template <class E, std::size_t N>
[[nodiscard]] constexpr const char* enum_name(const std::array<EnumName<E>, N>& table, E value,
                                              const char* fallback) noexcept {
  for (const EnumName<E>& row : table) {
    if (row.value == value) return row.name;
  }
  return fallback;
}

/// The value named `text` in `table` into `out`. @return false (and `out` unchanged) if no row
/// has that name.
template <class E, std::size_t N>
[[nodiscard]] constexpr bool enum_parse(const std::array<EnumName<E>, N>& table,
                                        std::string_view text, E& out) noexcept {
  for (const EnumName<E>& row : table) {
    if (text == row.name) {
      out = row.value;
      return true;
    }
  }
  return false;
}

}  // namespace trocar::base
