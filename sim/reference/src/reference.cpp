#include "trocar/reference/reference.hpp"

#include <cmath>
#include <numbers>

namespace trocar::reference {

const char* to_string(Shape s) noexcept {
  switch (s) {
    case Shape::kSquare:
      return "square";
    case Shape::kSawtooth:
      return "sawtooth";
    case Shape::kSine:
      return "sine";
    case Shape::kChirp:
      return "chirp";
  }
  return "?";
}

const char* to_string(Variant v) noexcept { return v == Variant::kRaw ? "raw" : "smoothed"; }

const char* to_string(Timing t) noexcept { return t == Timing::kInstant ? "instant" : "sampled"; }

bool parse(const std::string& text, Timing& out) noexcept {
  for (Timing t : {Timing::kInstant, Timing::kSampled}) {
    if (text == to_string(t)) {
      out = t;
      return true;
    }
  }
  return false;
}

bool parse(const std::string& text, Shape& out) noexcept {
  for (Shape s : {Shape::kSquare, Shape::kSawtooth, Shape::kSine, Shape::kChirp}) {
    if (text == to_string(s)) {
      out = s;
      return true;
    }
  }
  return false;
}

Reference::Reference(const ReferenceConfig& config, double dt) : c_(config), dt_(dt) {
  const double r0 = raw(c_.start_time).position;
  for (double& x : x_) x = r0;
  previous_position_ = r0;
}

ReferenceSample Reference::raw(double t) const noexcept {
  const double a = c_.amplitude;
  const double period = c_.period;
  const double phase = t / period + c_.phase;
  const double frac = phase - std::floor(phase);
  const double w = 2.0 * std::numbers::pi / period;
  ReferenceSample s;
  switch (c_.shape) {
    case Shape::kSquare:
      s.position = frac < 0.5 ? a : -a;
      break;
    case Shape::kSawtooth:  // ramp from −A to +A over a period, then drop
      s.position = a * (2.0 * frac - 1.0);
      s.velocity = 2.0 * a / period;
      break;
    case Shape::kSine:
      s.position = a * std::sin(2.0 * std::numbers::pi * frac);
      s.velocity = a * w * std::cos(2.0 * std::numbers::pi * frac);
      s.acceleration = -a * w * w * std::sin(2.0 * std::numbers::pi * frac);
      s.jerk = -a * w * w * w * std::cos(2.0 * std::numbers::pi * frac);
      s.snap = a * w * w * w * w * std::sin(2.0 * std::numbers::pi * frac);
      break;
    case Shape::kChirp: {  // 1/period → 4/period over the duration
      const double f0 = 1.0 / period, f1 = 4.0 / period;
      const double rate = (f1 - f0) / c_.duration;
      const double arg = 2.0 * std::numbers::pi * (f0 * t + 0.5 * rate * t * t + c_.phase);
      const double darg = 2.0 * std::numbers::pi * (f0 + rate * t);
      s.position = a * std::sin(arg);
      s.velocity = a * darg * std::cos(arg);
      s.acceleration =
          -a * darg * darg * std::sin(arg) + a * 2.0 * std::numbers::pi * rate * std::cos(arg);
      break;
    }
  }
  s.position += c_.offset;
  return s;
}

ReferenceSample Reference::next() noexcept {
  const double t = c_.start_time + static_cast<double>(k_) * dt_;
  ++k_;
  const ReferenceSample r = raw(t);
  if (c_.variant == Variant::kRaw) return r;
  const double w = c_.prefilter_omega;
  ReferenceSample s;
  s.position = x_[3];
  s.velocity = w * (x_[2] - x_[3]);
  s.acceleration = w * w * (x_[1] - 2.0 * x_[2] + x_[3]);
  s.jerk = w * w * w * (x_[0] - 3.0 * x_[1] + 3.0 * x_[2] - x_[3]);
  s.snap = w * w * w * w * (r.position - 4.0 * x_[0] + 6.0 * x_[1] - 4.0 * x_[2] + x_[3]);
  // Four cascaded lags ω/(s+ω) with the input held over the tick, 10 RK4 substeps (ω·h ≤ 0.003).
  const int sub = 10;
  const double h = dt_ / sub;
  auto f = [w, in = r.position](const double* x, double* dx) {
    dx[0] = w * (in - x[0]);
    for (int i = 1; i < 4; ++i) dx[i] = w * (x[i - 1] - x[i]);
  };
  for (int n = 0; n < sub; ++n) {
    double k1[4], k2[4], k3[4], k4[4], xt[4];
    f(x_, k1);
    for (int i = 0; i < 4; ++i) xt[i] = x_[i] + 0.5 * h * k1[i];
    f(xt, k2);
    for (int i = 0; i < 4; ++i) xt[i] = x_[i] + 0.5 * h * k2[i];
    f(xt, k3);
    for (int i = 0; i < 4; ++i) xt[i] = x_[i] + h * k3[i];
    f(xt, k4);
    for (int i = 0; i < 4; ++i) x_[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
  }
  if (c_.timing == Timing::kSampled) {
    // Mean velocity over [k−1, k] (at k = 0 the filter has been at rest) and mean acceleration
    // over [k, k+1] from the states just advanced to k+1.
    const double next_velocity = w * (x_[2] - x_[3]);
    s.acceleration = (next_velocity - s.velocity) / dt_;
    s.velocity = (s.position - previous_position_) / dt_;
    previous_position_ = s.position;
  }
  return s;
}

}  // namespace trocar::reference
