#include "trocar/ctl/stream_schedule.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>

#include "trocar/ctl/client.hpp"
#include "trocar/text/printable.hpp"

namespace trocar::ctl {
namespace {

[[noreturn]] void bad(const char* option, double value, const char* why) {
  char b[64];
  std::snprintf(b, sizeof b, "%g", value);
  throw CtlError(kExitUsage, std::string(option) + ": " + b + " " + why);
}

}  // namespace

void parse_burst(const std::string& text, ScheduleConfig& c) {
  const auto at = text.find('@');
  auto fail = [&]() {
    throw CtlError(kExitUsage, "--burst: " + text::quoted(text) +
                                   " is not N@M (N samples back-to-back every M ms, e.g. 5@200)");
  };
  if (at == std::string::npos || at == 0 || at + 1 == text.size()) fail();
  const std::string n = text.substr(0, at), m = text.substr(at + 1);
  char* end = nullptr;
  const long count = std::strtol(n.c_str(), &end, 10);
  if (end != n.c_str() + n.size()) fail();
  const double every_ms = std::strtod(m.c_str(), &end);
  if (end != m.c_str() + m.size()) fail();
  if (count < 2 || count > 1000)
    bad("--burst N", static_cast<double>(count), "must be in [2, 1000]");
  if (!std::isfinite(every_ms) || every_ms <= 0) bad("--burst M", every_ms, "must be > 0 ms");
  c.burst_count = static_cast<int>(count);
  c.burst_every_s = every_ms * 1e-3;
}

void validate(const ScheduleConfig& c) {
  if (!std::isfinite(c.rate_hz) || c.rate_hz < 1 || c.rate_hz > 10000) {
    bad("--rate", c.rate_hz, "must be in [1, 10000] Hz");
  }
  if (!std::isfinite(c.duration_s) || c.duration_s <= 0 || c.duration_s > 3600) {
    bad("--duration", c.duration_s, "must be in (0, 3600] s");
  }
  const double period = 1.0 / c.rate_hz;
  if (!std::isfinite(c.jitter_s) || c.jitter_s < 0 || c.jitter_s > 10 * period) {
    bad("--jitter-ms", c.jitter_s * 1e3, "must be in [0, 10 periods]");
  }
  if (!std::isfinite(c.drop) || c.drop < 0 || c.drop > 0.5)
    bad("--drop", c.drop, "must be in [0, 0.5]");
  if (c.burst_count != 0) {
    if (c.burst_count < 2) bad("--burst N", c.burst_count, "must be >= 2");
    // A burst must end before the next one starts.
    if (!(c.burst_every_s > c.burst_count * period)) {
      bad("--burst M", c.burst_every_s * 1e3, "ms must be longer than N periods");
    }
  }
}

std::vector<PlannedSample> plan_stream(const ScheduleConfig& c) {
  validate(c);
  const double period = 1.0 / c.rate_hz;
  const auto n = static_cast<std::size_t>(std::floor(c.duration_s * c.rate_hz + 1e-9)) + 1;
  // Separate generators, so a change of the drop fraction leaves the jitter the same.
  std::mt19937_64 jitter_rng(c.seed), drop_rng(c.seed ^ 0x9e3779b97f4a7c15ULL);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0), unit(0.0, 1.0);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::vector<PlannedSample> plan(n);
  double previous = 0;
  for (std::size_t k = 0; k < n; ++k) {
    PlannedSample& s = plan[k];
    s.sequence = k + 1;
    double j = 0;
    if (c.jitter_s > 0) {
      j = c.jitter == JitterKind::kUniform ? c.jitter_s * uniform(jitter_rng)
                                           : c.jitter_s * std::clamp(gauss(jitter_rng), -3.0, 3.0);
    }
    // An instant cannot precede the stream's start nor follow the sample before it by less than
    // kMinSpacingS: a console's clock moves on between two samplings, and two equal stamps
    // would leave the daemon's step check no time to divide by.
    s.sample_s = std::max(previous + kMinSpacingS, static_cast<double>(k) * period + j);
    if (k == 0) s.sample_s = 0;
    s.send_s = s.sample_s;
    previous = s.sample_s;
    const double u = unit(drop_rng);
    s.dropped = k > 0 && u < c.drop;
  }
  if (c.burst_count > 0) {
    // A burst starts at the first sample at or after each multiple of burst_every_s.
    double next_burst = c.burst_every_s;
    for (std::size_t k = 1; k < n; ++k) {
      // (A sample at the burst's instant up to rounding belongs to it.)
      if (plan[k].sample_s + 1e-9 < next_burst) continue;
      const std::size_t last = k + static_cast<std::size_t>(c.burst_count) - 1;
      if (last >= n) break;  // only whole bursts
      for (std::size_t i = k; i <= last; ++i) {
        plan[i].send_s = plan[last].sample_s;
        plan[i].burst = true;
      }
      k = last;
      while (next_burst <= plan[last].sample_s) next_burst += c.burst_every_s;
    }
  }
  return plan;
}

}  // namespace trocar::ctl
