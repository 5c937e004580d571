#include "trocar/trajectory/polynomial.hpp"

#include <algorithm>
#include <cmath>

namespace trocar::trajectory {
namespace {

constexpr int kMaxDegree = 5;
constexpr int kBisections = 60;

// Value of sum c[i]·u^i for i = 0..degree (Horner).
double eval(const double* c, int degree, double u) noexcept {
  double value = c[degree];
  for (int i = degree - 1; i >= 0; --i) value = value * u + c[i];
  return value;
}

// Real roots of the polynomial c (degree ≤ kMaxDegree) in [lo, hi], ascending. Critical points of
// c (roots of c') split [lo, hi] into monotone pieces; each piece holds at most one root, found by
// bisection on a sign change. Returns the count; `out` holds up to kMaxDegree + 1 entries.
int roots_in(const double* c, int degree, double lo, double hi, double* out) noexcept {
  while (degree > 0 && c[degree] == 0.0) --degree;
  if (degree == 0) return 0;
  if (degree == 1) {
    const double r = -c[0] / c[1];
    if (r >= lo && r <= hi) {
      out[0] = r;
      return 1;
    }
    return 0;
  }
  double derivative[kMaxDegree];
  for (int i = 1; i <= degree; ++i) derivative[i - 1] = static_cast<double>(i) * c[i];
  double points[kMaxDegree + 2];
  int n = 0;
  points[n++] = lo;
  n += roots_in(derivative, degree - 1, lo, hi, points + n);
  points[n++] = hi;

  int count = 0;
  for (int k = 0; k + 1 < n; ++k) {
    double a = points[k];
    double b = points[k + 1];
    double fa = eval(c, degree, a);
    const double fb = eval(c, degree, b);
    if (fa == 0.0) {
      if (count == 0 || out[count - 1] != a) out[count++] = a;
      continue;
    }
    if ((fa < 0.0) == (fb < 0.0) || fb == 0.0) continue;
    for (int it = 0; it < kBisections && b - a > 0.0; ++it) {
      const double m = 0.5 * (a + b);
      const double fm = eval(c, degree, m);
      if ((fm < 0.0) == (fa < 0.0)) {
        a = m;
        fa = fm;
      } else {
        b = m;
      }
    }
    if (count < kMaxDegree + 1) out[count++] = 0.5 * (a + b);
  }
  if (eval(c, degree, hi) == 0.0 && count < kMaxDegree + 1 &&
      (count == 0 || out[count - 1] != hi)) {
    out[count++] = hi;
  }
  return count;
}

}  // namespace

JointState Segment::at(double u) const noexcept {
  const double t = std::clamp(u, 0.0, duration);
  JointState s;
  s.position = c[0] + t * (c[1] + t * (c[2] + t * (c[3] + t * (c[4] + t * c[5]))));
  s.velocity = c[1] + t * (2.0 * c[2] + t * (3.0 * c[3] + t * (4.0 * c[4] + t * 5.0 * c[5])));
  s.acceleration = 2.0 * c[2] + t * (6.0 * c[3] + t * (12.0 * c[4] + t * 20.0 * c[5]));
  return s;
}

Segment quintic(const JointState& from, const JointState& to, double duration) noexcept {
  // Standard quintic boundary-value solution (e.g. Biagiotti & Melchiorri, "Trajectory Planning
  // for Automatic Machines and Robots", eq. 2.5).
  const double T = duration;
  const double T2 = T * T;
  const double T3 = T2 * T;
  const double h = to.position - from.position;
  const double v0 = from.velocity;
  const double v1 = to.velocity;
  const double a0 = from.acceleration;
  const double a1 = to.acceleration;
  Segment s;
  s.duration = T;
  s.c[0] = from.position;
  s.c[1] = v0;
  s.c[2] = 0.5 * a0;
  s.c[3] = (20.0 * h - (8.0 * v1 + 12.0 * v0) * T - (3.0 * a0 - a1) * T2) / (2.0 * T3);
  s.c[4] = (-30.0 * h + (14.0 * v1 + 16.0 * v0) * T + (3.0 * a0 - 2.0 * a1) * T2) / (2.0 * T3 * T);
  s.c[5] = (12.0 * h - 6.0 * (v1 + v0) * T + (a1 - a0) * T2) / (2.0 * T3 * T2);
  return s;
}

Segment cubic(double p0, double v0, double p1, double v1, double duration) noexcept {
  const double T = duration;
  const double h = p1 - p0;
  Segment s;
  s.duration = T;
  s.c[0] = p0;
  s.c[1] = v0;
  s.c[2] = (3.0 * h - (2.0 * v0 + v1) * T) / (T * T);
  s.c[3] = (-2.0 * h + (v0 + v1) * T) / (T * T * T);
  return s;
}

Segment constant(double position) noexcept {
  Segment s;
  s.c[0] = position;
  return s;
}

Range range(const Segment& segment, Quantity quantity) noexcept {
  // Coefficients of the requested derivative.
  double q[6] = {};
  int degree = 0;
  const auto& c = segment.c;
  switch (quantity) {
    case Quantity::kPosition:
      for (int i = 0; i < 6; ++i) q[i] = c[static_cast<std::size_t>(i)];
      degree = 5;
      break;
    case Quantity::kVelocity:
      for (int i = 1; i < 6; ++i)
        q[i - 1] = static_cast<double>(i) * c[static_cast<std::size_t>(i)];
      degree = 4;
      break;
    case Quantity::kAcceleration:
      for (int i = 2; i < 6; ++i) {
        q[i - 2] = static_cast<double>(i * (i - 1)) * c[static_cast<std::size_t>(i)];
      }
      degree = 3;
      break;
  }
  const double T = segment.duration;
  Range r;
  r.min = r.max = eval(q, degree, 0.0);
  auto consider = [&](double u) {
    const double value = eval(q, degree, u);
    if (value < r.min) {
      r.min = value;
      r.min_at = u;
    }
    if (value > r.max) {
      r.max = value;
      r.max_at = u;
    }
  };
  if (T <= 0.0) return r;
  consider(T);
  double derivative[kMaxDegree] = {};
  for (int i = 1; i <= degree; ++i) derivative[i - 1] = static_cast<double>(i) * q[i];
  double critical[kMaxDegree + 1];
  const int n = roots_in(derivative, degree - 1, 0.0, T, critical);
  for (int k = 0; k < n; ++k) consider(critical[k]);
  return r;
}

Segment stop(const JointState& from, double max_acceleration) noexcept {
  const double v0 = from.velocity;
  const double a0 = from.acceleration;
  if (v0 == 0.0 && a0 == 0.0) return constant(from.position);
  const double limit = std::max(max_acceleration, std::abs(a0)) * (1.0 + 1e-9);
  // Velocity v(t) = v0·h00(s) + T·a0·h10(s), s = t/T (cubic Hermite to (0, 0)). Its acceleration
  // a(t) = v0·h00'(s)/T + a0·h10'(s) is quadratic in s; |h00'| ≤ 1.5, |h10'| ≤ 1, so the v0 term
  // alone needs T ≥ 1.5·|v0|/limit. Grow T from there until the exact max meets the limit.
  double T = std::max(1.5 * std::abs(v0) / limit, 1e-6);
  Segment s;
  for (int it = 0; it < 200; ++it) {
    s = Segment{};
    s.duration = T;
    const double c2v = (-3.0 * v0 - 2.0 * a0 * T) / (T * T);  // v = v0 + a0 t + c2v t² + c3v t³
    const double c3v = (2.0 * v0 + a0 * T) / (T * T * T);
    s.c[0] = from.position;
    s.c[1] = v0;
    s.c[2] = 0.5 * a0;
    s.c[3] = c2v / 3.0;
    s.c[4] = c3v / 4.0;
    const Range a = range(s, Quantity::kAcceleration);
    if (std::max(std::abs(a.min), std::abs(a.max)) <= limit) break;
    T *= 1.05;
  }
  return s;
}

}  // namespace trocar::trajectory
