#include "trocar/ctl/hand.hpp"

#include <cmath>
#include <numbers>
#include <random>
#include <string>

#include "trocar/ctl/client.hpp"

namespace trocar::ctl {
namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

[[noreturn]] void bad(const char* field, double value, const char* why) {
  char b[64];
  std::snprintf(b, sizeof b, "%g", value);
  throw CtlError(kExitUsage, std::string("hand.") + field + ": " + b + " " + why);
}

// The clutch's fade-in: quintic smoothstep w(s) = 10s³ − 15s⁴ + 6s⁵ (w, w', w'' continuous at
// both ends), so the first samples of a stream ask for neither a velocity nor an acceleration
// step.
void fade(double t, double engage_s, double& w, double& dw) {
  if (engage_s <= 0 || t >= engage_s) {
    w = 1.0;
    dw = 0.0;
    return;
  }
  const double s = t <= 0 ? 0.0 : t / engage_s;
  w = s * s * s * (10.0 + s * (-15.0 + 6.0 * s));
  dw = 30.0 * s * s * (1.0 - s) * (1.0 - s) / engage_s;
}

}  // namespace

void validate(const HandConfig& c) {
  if (!std::isfinite(c.amplitude) || c.amplitude < 0 || c.amplitude > 1.0) {
    bad("amplitude", c.amplitude, "must be in [0, 1] rad");
  }
  if (c.components < 1 || c.components > 16) {
    bad("components", c.components, "must be in [1, 16]");
  }
  if (!std::isfinite(c.min_hz) || !std::isfinite(c.max_hz) || c.min_hz <= 0 ||
      c.max_hz < c.min_hz) {
    bad("max_hz", c.max_hz, "must be >= min_hz > 0");
  }
  if (!std::isfinite(c.tremor_amplitude) || c.tremor_amplitude < 0 || c.tremor_amplitude > 0.01) {
    bad("tremor_amplitude", c.tremor_amplitude, "must be in [0, 0.01] rad");
  }
  if (!std::isfinite(c.tremor_min_hz) || !std::isfinite(c.tremor_max_hz) || c.tremor_min_hz <= 0 ||
      c.tremor_max_hz < c.tremor_min_hz) {
    bad("tremor_max_hz", c.tremor_max_hz, "must be >= tremor_min_hz > 0");
  }
  if (!std::isfinite(c.engage_s) || c.engage_s < 0 || c.engage_s > 10) {
    bad("engage_s", c.engage_s, "must be in [0, 10] s");
  }
}

SyntheticHand::SyntheticHand(const HandConfig& config, std::vector<double> origin)
    : config_(config), origin_(std::move(origin)) {
  validate(config_);
  // One generator for the whole hand: joint j's tones depend on the seed and j only.
  std::mt19937_64 rng(config_.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  tones_.resize(origin_.size());
  for (auto& tones : tones_) {
    // Voluntary motion: frequencies log-uniform over the band, amplitudes ∝ 1/f (hand motion's
    // power falls with frequency), normalised so that they sum to `amplitude`.
    double weight_sum = 0;
    for (int k = 0; k < config_.components; ++k) {
      HandTone t;
      t.hz = config_.min_hz * std::pow(config_.max_hz / config_.min_hz, unit(rng));
      t.amplitude = 1.0 / t.hz;
      t.phase = kTwoPi * unit(rng);
      weight_sum += t.amplitude;
      tones.push_back(t);
    }
    for (auto& t : tones) t.amplitude *= config_.amplitude / weight_sum;
    // Tremor: two tones 0.2–0.6 Hz apart within the band, equal halves of the amplitude.
    const double f = config_.tremor_min_hz +
                     (config_.tremor_max_hz - config_.tremor_min_hz) * (0.1 + 0.8 * unit(rng));
    const double df = std::min(0.2 + 0.4 * unit(rng), config_.tremor_max_hz - f);
    for (double hz : {f, f + df}) {
      HandTone t;
      t.hz = hz;
      t.amplitude = 0.5 * config_.tremor_amplitude;
      t.phase = kTwoPi * unit(rng);
      tones.push_back(t);
    }
  }
}

void SyntheticHand::sample(double t, std::span<double> position,
                           std::span<double> velocity) const noexcept {
  if (t < 0) {  // before the clutch the hand is at its origin
    for (std::size_t j = 0; j < origin_.size(); ++j) {
      position[j] = origin_[j];
      velocity[j] = 0.0;
    }
    return;
  }
  double w = 1, dw = 0;
  fade(t, config_.engage_s, w, dw);
  for (std::size_t j = 0; j < origin_.size(); ++j) {
    double x = 0, v = 0;
    for (const HandTone& tone : tones_[j]) {
      const double omega = kTwoPi * tone.hz;
      x += tone.amplitude * (std::sin(omega * t + tone.phase) - std::sin(tone.phase));
      v += tone.amplitude * omega * std::cos(omega * t + tone.phase);
    }
    position[j] = origin_[j] + w * x;
    velocity[j] = dw * x + w * v;
  }
}

}  // namespace trocar::ctl
