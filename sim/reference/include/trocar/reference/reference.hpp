#pragma once
/// @file
/// Reference signals of the paper's comparison (section 4), shared by the offline benchmark,
/// the daemon's demo and tests: square, sawtooth, sine, chirp; `raw` (the
/// literal signal) or `smoothed` by a 4th-order critically damped prefilter ω⁴/(s+ω)⁴ whose
/// states give θd, θ̇d and θ̈d.

#include <string>

namespace trocar::reference {

enum class Shape { kSquare, kSawtooth, kSine, kChirp };
enum class Variant { kRaw, kSmoothed };

const char* to_string(Shape s) noexcept;
const char* to_string(Variant v) noexcept;
bool parse(const std::string& text, Shape& out) noexcept;

struct ReferenceConfig {
  Shape shape = Shape::kSquare;
  Variant variant = Variant::kSmoothed;
  double amplitude = 0.5;     ///< [rad]
  double period = 2.0;        ///< [s]
  double phase = 0.0;         ///< fraction of a period (joint 11: 0.25)
  double offset = 0.0;        ///< [rad]
  double prefilter_omega = 25.0;  ///< ω of the prefilter [rad/s]
  double duration = 12.0;     ///< chirp sweep length [s]
};

struct ReferenceSample {
  double position = 0.0, velocity = 0.0, acceleration = 0.0;
};

/// A reference generator stepped at a fixed period.
class Reference {
 public:
  Reference(const ReferenceConfig& config, double dt);
  /// The reference at t = k·dt, then advances the prefilter to the next tick. RT-safe.
  ReferenceSample next() noexcept;
  /// The raw signal r(t) and its piecewise derivative.
  [[nodiscard]] ReferenceSample raw(double t) const noexcept;

 private:
  ReferenceConfig c_;
  double dt_;
  long k_ = 0;
  double x_[4] = {0, 0, 0, 0};
};

}  // namespace trocar::reference
