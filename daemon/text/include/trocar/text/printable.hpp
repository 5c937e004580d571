#pragma once
/// @file
/// Outside text made safe for a log line or a terminal. Ids, joint names, file names and reason
/// texts come from clients, files and the command line; written raw, a newline in one forges a
/// separate log line and an ESC byte drives the operator's terminal. Every such text goes through
/// printable() (or quoted()) before it is logged or printed.

#include <string>
#include <string_view>

namespace trocar::text {

/// `s` with everything that is not printable UTF-8 escaped, so the result is one line of
/// printable text that reads back unambiguously:
/// - `\n`, `\r`, `\t` and `\\` (the backslash itself, so an escape in the input cannot pose as one
///   of ours);
/// - every other C0 control byte, DEL and every byte that is not part of valid UTF-8 (stray
///   continuation bytes, truncated sequences, overlong forms, surrogates, > U+10FFFF) as `\xHH`;
/// - valid UTF-8 code points that terminals or editors act on rather than show: the C1 controls
///   U+0080–U+009F (U+009B is CSI on many terminals), the line and paragraph separators
///   U+2028/U+2029 and the bidirectional overrides and isolates U+202A–U+202E, U+2066–U+2069,
///   as `\u{HHHH}`.
/// Everything else, printable ASCII and valid UTF-8 (`θ`, `é`, CJK, emoji), is kept as is.
[[nodiscard]] std::string printable(std::string_view s);

/// printable(s) between single quotes, with a `'` inside escaped as `\'`: the form trocar's
/// messages use for values ("trajectory 'abc' …"), so where the value ends is never in doubt.
[[nodiscard]] std::string quoted(std::string_view s);

}  // namespace trocar::text
