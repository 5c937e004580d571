#pragma once
/// @file
/// Hand motion for a test console (`trocarctl servo`, the teleoperation benchmark): a source of
/// joint positions and velocities at any instant after the clutch, either a synthetic surgeon's
/// hand or a recorded one (trocar/ctl/hand_file.hpp).
///
/// The synthetic hand is a seeded sum of sinusoids per joint: the voluntary motion, band-limited
/// to [min_hz, max_hz] (0.1–1.5 Hz: the bandwidth of deliberate surgical hand motion), plus
/// physiological tremor in [tremor_min_hz, tremor_max_hz] (8–12 Hz). The tremor's default
/// amplitude assumes the published figures for surgeons' hand-held instruments (Riviere & Khosla,
/// "Microscale tracking of surgical instrument motion", MICCAI 1999; Singh & Riviere,
/// "Physiological tremor amplitude during retinal microsurgery", 2002): about 50–100 µm at the
/// instrument tip per axis. Over the 0.2–0.5 m from the distal joints to the tip that is
/// 1e-4–5e-4 rad; the default 2e-4 rad peak (two close tones, so it beats like real tremor's
/// narrow band) sits inside that range. Position and velocity are analytic (no sampling).

#include <cstdint>
#include <span>
#include <vector>

namespace trocar::ctl {

/// A hand's motion: joint positions [rad] and velocities [rad/s] at time t after the clutch
/// (before it, t < 0, the hand rests where it starts).
class MotionSource {
 public:
  virtual ~MotionSource() = default;
  [[nodiscard]] virtual std::size_t joints() const noexcept = 0;
  /// Position and velocity at `t` [s]; both spans hold joints() values. Does not allocate.
  virtual void sample(double t, std::span<double> position,
                      std::span<double> velocity) const noexcept = 0;
};

struct HandConfig {
  std::uint64_t seed = 1;
  /// Σ of the voluntary components' amplitudes per joint [rad]: the motion stays within
  /// ±amplitude of its centre, hence within 2·amplitude of the origin.
  double amplitude = 0.15;
  int components = 4;  ///< voluntary sinusoids per joint
  double min_hz = 0.1;
  double max_hz = 1.5;
  /// Σ of the two tremor tones' amplitudes per joint [rad] (0: no tremor).
  double tremor_amplitude = 2e-4;
  double tremor_min_hz = 8.0;
  double tremor_max_hz = 12.0;
  /// The clutch engages over this long [s] (quintic fade-in of the motion: position and velocity
  /// start at origin and 0). 0: the motion starts at full speed (still at the origin).
  double engage_s = 0.5;
};

/// Checks a HandConfig. @throws CtlError(kExitUsage) naming the field, its value and why.
void validate(const HandConfig& config);

/// One sinusoid a·sin(2π f t + φ).
struct HandTone {
  double amplitude = 0;
  double hz = 0;
  double phase = 0;
};

/// The synthetic hand: θ_j(t) = origin_j + w(t)·Σ_k a_k (sin(2π f_k t + φ_k) − sin φ_k), with
/// w the clutch's fade-in, so θ(0) = origin exactly.
class SyntheticHand final : public MotionSource {
 public:
  /// @param origin the arm's setpoint at the clutch, one per joint.
  /// @throws CtlError(kExitUsage) on an invalid config (see validate()).
  SyntheticHand(const HandConfig& config, std::vector<double> origin);

  [[nodiscard]] std::size_t joints() const noexcept override { return origin_.size(); }
  void sample(double t, std::span<double> position,
              std::span<double> velocity) const noexcept override;

  /// The tones of joint j: the voluntary ones first, then the tremor's.
  [[nodiscard]] const std::vector<HandTone>& tones(std::size_t j) const { return tones_[j]; }
  [[nodiscard]] const HandConfig& config() const noexcept { return config_; }

 private:
  HandConfig config_;
  std::vector<double> origin_;
  std::vector<std::vector<HandTone>> tones_;
};

}  // namespace trocar::ctl
