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

/// When the derivatives of a smoothed sample are taken (ignored for `raw`).
enum class Timing {
  /// θ̇d(k) and θ̈d(k), the prefilter's derivatives at the tick.
  kInstant,
  /// Matched to a sampled loop: θ̇d = (θd(k) − θd(k−1))/T, the mean over the last tick, which is
  /// what a backward-difference encoder velocity measures (so ė = Δe/T compares like with like);
  /// θ̈d = (θ̇d(k+1) − θ̇d(k))/T, the mean over the coming tick, which is what a torque held by
  /// a zero-order hold over that tick must produce. Both are exact for the prefilter states.
  kSampled,
};

const char* to_string(Shape s) noexcept;
const char* to_string(Variant v) noexcept;
const char* to_string(Timing t) noexcept;
bool parse(const std::string& text, Shape& out) noexcept;
/// Parses "instant" | "sampled". @return false if unknown.
bool parse(const std::string& text, Timing& out) noexcept;

struct ReferenceConfig {
  Shape shape = Shape::kSquare;
  Variant variant = Variant::kSmoothed;
  double amplitude = 0.5;         ///< [rad]
  double period = 2.0;            ///< [s]
  double phase = 0.0;             ///< fraction of a period (joint 11: 0.25)
  double offset = 0.0;            ///< [rad]
  double prefilter_omega = 25.0;  ///< ω of the prefilter [rad/s]
  double duration = 12.0;         ///< chirp sweep length [s]
  /// Time of the first sample [s]: a run that starts later in the same signal (the bench aligns
  /// the end of runs of different lengths on a chirp, whose frequency depends on t).
  double start_time = 0.0;
  Timing timing = Timing::kInstant;  ///< derivative timing of the smoothed variant
};

struct ReferenceSample {
  double position = 0.0, velocity = 0.0, acceleration = 0.0;
  /// Third and fourth derivatives at the tick (the prefilter's states; `raw`: a sine's own, 0 for
  /// the other shapes). Deflection shaping of a flexible joint needs them.
  double jerk = 0.0, snap = 0.0;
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
  double previous_position_ = 0.0;  // θd(k−1), for Timing::kSampled
};

}  // namespace trocar::reference
