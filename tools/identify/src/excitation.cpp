#include "trocar/identify/excitation.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace trocar::identify {

std::vector<RestPoint> step_excitation(double start, const StepExcitationConfig& c) {
  const auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  if (!positive(c.amplitude) || !positive(c.rise_s) || !positive(c.dwell_s) ||
      !(std::isfinite(c.lead_s) && c.lead_s >= 0.0) || c.steps < 1 || !std::isfinite(start)) {
    throw std::invalid_argument(
        "step excitation: amplitude " + std::to_string(c.amplitude) + ", rise " +
        std::to_string(c.rise_s) + " s, dwell " + std::to_string(c.dwell_s) + " s, lead " +
        std::to_string(c.lead_s) + " s, " + std::to_string(c.steps) +
        " steps: amplitude and durations must be finite and > 0, steps ≥ 1");
  }
  std::vector<RestPoint> p;
  p.push_back({0.0, start});
  double t = c.lead_s;
  if (t > 0.0) p.push_back({t, start});
  // A 64-bit LCG (Knuth's MMIX constants): the same train for a seed on every machine.
  std::uint64_t s = c.seed * 6364136223846793005ULL + 1442695040888963407ULL;
  // Alternately to start + a and start − a: every move crosses the start, up to 2·amplitude.
  double sign = 1.0;
  for (int k = 0; k < c.steps; ++k) {
    s = s * 6364136223846793005ULL + 1442695040888963407ULL;
    const double u = static_cast<double>(s >> 11) * 0x1.0p-53;  // [0, 1)
    const double target = start + sign * c.amplitude * (0.5 + 0.5 * u);
    sign = -sign;
    t += c.rise_s;
    p.push_back({t, target});
    t += c.dwell_s;
    p.push_back({t, target});
  }
  p.push_back({t + c.rise_s, start});
  p.push_back({t + c.rise_s + c.dwell_s, start});
  return p;
}

double excitation_position(const std::vector<RestPoint>& p, double t) noexcept {
  if (p.empty()) return 0.0;
  if (t <= p.front().time_s) return p.front().position;
  for (std::size_t i = 1; i < p.size(); ++i) {
    if (t <= p[i].time_s) {
      const double d = p[i].time_s - p[i - 1].time_s;
      const double s = d > 0.0 ? (t - p[i - 1].time_s) / d : 1.0;
      // Rest-to-rest quintic: 10s³ − 15s⁴ + 6s⁵.
      const double blend = s * s * s * (10.0 + s * (-15.0 + 6.0 * s));
      return p[i - 1].position + (p[i].position - p[i - 1].position) * blend;
    }
  }
  return p.back().position;
}

}  // namespace trocar::identify
