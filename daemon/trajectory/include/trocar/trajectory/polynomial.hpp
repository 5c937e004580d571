#pragma once
/// @file
/// Polynomial segments of one joint: p(u) = c0 + c1·u + … + c5·u⁵ on u ∈ [0, T].
///
/// Everything here is allocation-free and RT-safe (fixed-size arrays, bounded loops).

#include <array>

namespace trocar::trajectory {

/// Position, velocity and acceleration of one joint at one instant.
struct JointState {
  double position = 0.0;
  double velocity = 0.0;
  double acceleration = 0.0;
};

/// Coefficients c0…c5 of a quintic (lower degrees have trailing zeros) and its duration.
struct Segment {
  std::array<double, 6> c{};
  double duration = 0.0;  ///< T [s]; evaluation clamps u to [0, T].

  /// State at local time u (clamped to [0, T]). RT-safe.
  [[nodiscard]] JointState at(double u) const noexcept;
  /// State at u = T. RT-safe.
  [[nodiscard]] JointState end() const noexcept { return at(duration); }
};

/// The quintic that joins (p0, v0, a0) at u = 0 to (p1, v1, a1) at u = T: position, velocity and
/// acceleration continuous at both ends (C²). T must be > 0. RT-safe.
Segment quintic(const JointState& from, const JointState& to, double duration) noexcept;

/// The cubic Hermite segment that joins (p0, v0) to (p1, v1) in T (C¹; accelerations follow).
/// RT-safe.
Segment cubic(double p0, double v0, double p1, double v1, double duration) noexcept;

/// A segment that stays at `position` (zero velocity and acceleration). RT-safe.
Segment constant(double position) noexcept;

/// Extremes of one quantity of a segment over [0, T].
struct Range {
  double min = 0.0;
  double min_at = 0.0;  ///< local time of the minimum.
  double max = 0.0;
  double max_at = 0.0;
};

/// Which derivative of the segment a Range refers to.
enum class Quantity { kPosition = 0, kVelocity = 1, kAcceleration = 2 };

/// Exact extremes of position, velocity or acceleration along the segment: the endpoints and every
/// interior critical point (real roots of the next derivative, isolated recursively and refined by
/// bisection). RT-safe: bounded work, no allocation.
Range range(const Segment& segment, Quantity quantity) noexcept;

/// The quintic that takes a joint from `from` to rest with |acceleration| ≤ max_acceleration and
/// without reversing: its velocity is the cubic Hermite from (v0, a0) to (0, 0), so it is
/// continuous in p, v and a with `from` and ends at rest at p0 + v0·T/2 + a0·T²/12. T is the
/// shortest found (bounded search) meeting the limit; 0 when `from` is already at rest. If |a0|
/// itself exceeds the limit, the limit used is |a0|. RT-safe.
Segment stop(const JointState& from, double max_acceleration) noexcept;

}  // namespace trocar::trajectory
