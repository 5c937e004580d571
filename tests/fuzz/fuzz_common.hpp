#pragma once
/// @file
/// Shared helpers of the libFuzzer targets: an invariant check that aborts (so libFuzzer records
/// the input as a crash, and tools/sanitize.sh fails), and decoders of fuzz bytes into the values
/// that matter for trocar's inputs (doubles biased towards limits, zero, NaN and infinities).

#include <fuzzer/FuzzedDataProvider.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string>

namespace trocar::fuzz {

/// Prints "invariant failed: <what>" with the location and aborts.
[[noreturn]] inline void invariant_failed(const char* file, int line, const std::string& what) {
  std::fprintf(stderr, "%s:%d: invariant failed: %s\n", file, line, what.c_str());
  std::fflush(stderr);
  std::abort();
}

/// Checks an invariant; on failure reports `what` (a std::string expression, built only then).
#define TROCAR_FUZZ_CHECK(cond, what)                                          \
  do {                                                                         \
    if (!(cond)) ::trocar::fuzz::invariant_failed(__FILE__, __LINE__, (what)); \
  } while (0)

/// Open findings (tests/fuzz/README.md, "Findings") that the current run tolerates: the ids in
/// TROCAR_FUZZ_ALLOW (comma separated, e.g. "F1,F2"; tools/sanitize.sh takes them from
/// tests/fuzz/findings/OPEN). An input that hits an allowed finding is skipped (KnownFinding is
/// thrown and caught by the target); one that hits any other finding aborts. Empty: strict.
inline bool allowed(const char* id) {
  const char* env = std::getenv("TROCAR_FUZZ_ALLOW");
  if (env == nullptr) return false;
  const std::string list = std::string(",") + env + ",";
  return list.find(std::string(",") + id + ",") != std::string::npos;
}

/// Thrown to abandon an input that hit an allowed open finding.
struct KnownFinding {
  const char* id;
};

/// Reports finding `id` (an open one, documented in tests/fuzz/README.md): skips the input if
/// it is allowed, else fails like an invariant.
#define TROCAR_FUZZ_FINDING(cond, id, what)                                      \
  do {                                                                           \
    if (!(cond)) {                                                               \
      if (::trocar::fuzz::allowed(id)) throw ::trocar::fuzz::KnownFinding{id};   \
      ::trocar::fuzz::invariant_failed(__FILE__, __LINE__,                       \
                                       std::string("[") + (id) + "] " + (what)); \
    }                                                                            \
  } while (0)

/// "%.17g" of a double (for messages).
inline std::string num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

/// Bitwise equality of two doubles (NaN == NaN, 0 != -0): "unchanged" means bit-identical.
inline bool same_bits(double a, double b) noexcept { return std::memcmp(&a, &b, sizeof a) == 0; }

/// A double decoded from the input: mostly `scale` × a small fraction in [-2, 2) (so values land
/// inside and just outside typical limits), sometimes a special value, sometimes raw bits.
inline double fuzz_double(FuzzedDataProvider& in, double scale = 1.0) {
  const std::uint8_t kind = in.ConsumeIntegral<std::uint8_t>();
  switch (kind & 0x0F) {
    case 0:
      return std::numeric_limits<double>::quiet_NaN();
    case 1:
      return (kind & 0x10) ? std::numeric_limits<double>::infinity()
                           : -std::numeric_limits<double>::infinity();
    case 2:
      return (kind & 0x10) ? std::numeric_limits<double>::max()
                           : std::numeric_limits<double>::denorm_min();
    case 3: {
      const auto bits = in.ConsumeIntegral<std::uint64_t>();
      double v = 0.0;
      std::memcpy(&v, &bits, sizeof v);
      return v;
    }
    case 4:
      return (kind & 0x10) ? -0.0 : 0.0;
    default: {
      const auto q = in.ConsumeIntegral<std::int16_t>();
      return scale * static_cast<double>(q) / 16384.0;  // [-2, 2)
    }
  }
}

/// A finite double in [lo, hi] (for inputs the harness itself must keep sane).
inline double fuzz_in_range(FuzzedDataProvider& in, double lo, double hi) {
  const auto q = in.ConsumeIntegral<std::uint16_t>();
  return lo + (hi - lo) * static_cast<double>(q) / 65535.0;
}

}  // namespace trocar::fuzz
