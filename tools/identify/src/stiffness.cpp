#include "trocar/identify/stiffness.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <stdexcept>

namespace trocar::identify {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

// Second-order Butterworth low-pass (bilinear, prewarped), run forward then backward: zero phase,
// so the torque and the positions stay aligned, and every signal gets the same filter, so the
// linear terms of the model hold between the filtered signals as between the raw ones.
std::vector<double> filtfilt(const std::vector<double>& x, double cutoff_hz, double period_s) {
  const double k = std::tan(std::numbers::pi * cutoff_hz * period_s);
  const double q = std::numbers::sqrt2;
  const double norm = 1.0 / (1.0 + q * k + k * k);
  const double b0 = k * k * norm, b1 = 2.0 * b0, b2 = b0;
  const double a1 = 2.0 * (k * k - 1.0) * norm, a2 = (1.0 - q * k + k * k) * norm;
  auto pass = [&](std::vector<double>& v) {
    // Started in steady state at the first sample: no step at the edge.
    double x1 = v.front(), x2 = v.front(), y1 = v.front(), y2 = v.front();
    for (double& s : v) {
      const double y = b0 * s + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
      x2 = x1;
      x1 = s;
      y2 = y1;
      y1 = y;
      s = y;
    }
  };
  std::vector<double> y = x;
  pass(y);
  std::reverse(y.begin(), y.end());
  pass(y);
  std::reverse(y.begin(), y.end());
  return y;
}

// The filtered signals the fit works on: each stretch of the recording filtered and
// differentiated on its own (central differences: its first and last sample are dropped), the
// stretches one after the other. `use` marks the rows the fit takes: not within the edges of a
// stretch (filter transients; with motor sensing only, the simulated link's start too).
struct Signals {
  double period = 0.0;
  std::vector<double> qm, vm, am;  // motor position, velocity, acceleration
  std::vector<double> tau;         // torque whose mean acts on the acceleration at k
  std::vector<double> ql, vl, al;  // link position, velocity, acceleration (link encoder only)
  std::vector<double> sl;          // the link friction's smooth sign, filtered like the rest
  std::vector<char> first;         // the row starts a stretch
  std::vector<char> use;
  std::size_t used = 0;
};

void append_stretch(Signals& s, const JointRecording& r, const StiffnessOptions& o,
                    std::size_t begin, std::size_t end, std::size_t skip_start,
                    std::size_t skip_end, std::size_t fill_guard) {
  const std::size_t n = end - begin;
  if (n < 3) return;
  const double t = r.period_s;
  auto slice = [&](const std::vector<double>& v) {
    return std::vector<double>(v.begin() + static_cast<std::ptrdiff_t>(begin),
                               v.begin() + static_cast<std::ptrdiff_t>(end));
  };
  const std::vector<double> qm = filtfilt(slice(r.motor_position), o.filter_hz, t);
  // Under a zero-order hold, θ[k+1] − 2θ[k] + θ[k−1] = T²/J · (τ[k−1] + τ[k]) / 2 exactly for an
  // inertia: the acceleration at k is that of the mean of the torques on either side.
  const std::vector<double> raw_tau = slice(r.torque);
  std::vector<double> tau(n);
  tau[0] = raw_tau[0];
  for (std::size_t k = 1; k < n; ++k) tau[k] = 0.5 * (raw_tau[k - 1] + raw_tau[k]);
  tau = filtfilt(tau, o.filter_hz, t);
  std::vector<double> ql, sl;
  if (!r.link_position.empty()) {
    const std::vector<double> raw_ql = slice(r.link_position);
    ql = filtfilt(raw_ql, o.filter_hz, t);
    // The friction's sign of the link's velocity before filtering, then filtered like every
    // other signal: the filter commutes with the linear terms only, and on a light link the
    // friction is as large as the spring's torque.
    sl.assign(n, 0.0);
    for (std::size_t k = 1; k + 1 < n; ++k) {
      sl[k] = std::tanh((raw_ql[k + 1] - raw_ql[k - 1]) / (2.0 * t) / o.coulomb_velocity);
    }
    sl = filtfilt(sl, o.filter_hz, t);
  }
  for (std::size_t k = 1; k + 1 < n; ++k) {
    s.qm.push_back(qm[k]);
    s.vm.push_back((qm[k + 1] - qm[k - 1]) / (2.0 * t));
    s.am.push_back((qm[k + 1] - 2.0 * qm[k] + qm[k - 1]) / (t * t));
    s.tau.push_back(tau[k]);
    if (!ql.empty()) {
      s.ql.push_back(ql[k]);
      s.vl.push_back((ql[k + 1] - ql[k - 1]) / (2.0 * t));
      s.al.push_back((ql[k + 1] - 2.0 * ql[k] + ql[k - 1]) / (t * t));
      s.sl.push_back(sl[k]);
    }
    s.first.push_back(k == 1 ? 1 : 0);
    // Not within edge_s of a filled sample either (its position was interpolated).
    const std::size_t abs_k = begin + k;
    const auto lo = std::lower_bound(r.filled.begin(), r.filled.end(),
                                     abs_k > fill_guard ? abs_k - fill_guard : 0);
    const bool near_fill = lo != r.filled.end() && *lo <= abs_k + fill_guard;
    const bool inside = k >= skip_start && k + skip_end < n && !near_fill;
    s.use.push_back(inside ? 1 : 0);
    s.used += inside ? 1u : 0u;
  }
}

Signals prepare(const JointRecording& r, const StiffnessOptions& o) {
  Signals s;
  s.period = r.period_s;
  const bool link = !r.link_position.empty();
  const auto rows = [&](double seconds) {
    return static_cast<std::size_t>(std::ceil(seconds / r.period_s));
  };
  const std::size_t skip_end = rows(o.edge_s);
  const std::size_t fill_guard = rows(o.fill_guard_s);
  const std::size_t skip_start = rows(link ? o.edge_s : std::max(o.edge_s, o.settle_s));
  std::size_t begin = 0;
  for (std::size_t b : r.breaks) {
    append_stretch(s, r, o, begin, b, skip_start, skip_end, fill_guard);
    begin = b;
  }
  append_stretch(s, r, o, begin, r.motor_position.size(), skip_start, skip_end, fill_guard);
  return s;
}

// Least squares τ ≈ A·x over rows [from, to); returns x and the residual RMS.
struct LinearFit {
  VectorXd x;
  double residual_rms = std::numeric_limits<double>::infinity();
  double torque_rms = 0.0;
};

LinearFit solve(const MatrixXd& a, const VectorXd& tau) {
  LinearFit f;
  // Columns scaled to unit norm: the regressors differ by orders of magnitude (accelerations of
  // hundreds of rad/s² beside deflections of milliradians). Normal equations on the scaled
  // columns: a handful of columns, thousands of rows, solved hundreds of times per fit.
  VectorXd scale = a.colwise().norm().transpose();
  for (Eigen::Index c = 0; c < scale.size(); ++c) {
    if (!(scale[c] > 0.0)) return f;  // a regressor without signal: K is not determined
  }
  const MatrixXd as = a * scale.cwiseInverse().asDiagonal();
  const MatrixXd ata = as.transpose() * as;
  const Eigen::LDLT<MatrixXd> ldlt(ata);
  // Nearly collinear columns (a link that moves with the motor) do not determine the split.
  const VectorXd dg = ldlt.vectorD();
  if (ldlt.info() != Eigen::Success || !(dg.minCoeff() > 1e-12 * dg.maxCoeff())) return f;
  f.x = ldlt.solve(as.transpose() * tau).cwiseQuotient(scale);
  const VectorXd res = tau - a * f.x;
  const double m = static_cast<double>(tau.size());
  f.residual_rms = std::sqrt(res.squaredNorm() / m);
  f.torque_rms = std::sqrt(tau.squaredNorm() / m);
  return f;
}

// The used rows in [from, to).
std::size_t used_rows(const Signals& s, std::size_t from, std::size_t to) {
  std::size_t m = 0;
  for (std::size_t k = from; k < to; ++k) m += s.use[k] != 0 ? 1u : 0u;
  return m;
}

// Motor equation rows with a known (measured or simulated) link: columns
// [θ̈m, θ̇m, tanh(θ̇m/v0), 1, extra...].
MatrixXd motor_columns(const Signals& s, std::size_t from, std::size_t to, double v0, int extra) {
  MatrixXd a(static_cast<Eigen::Index>(used_rows(s, from, to)), 4 + extra);
  Eigen::Index i = 0;
  for (std::size_t k = from; k < to; ++k) {
    if (s.use[k] == 0) continue;
    a(i, 0) = s.am[k];
    a(i, 1) = s.vm[k];
    a(i, 2) = std::tanh(s.vm[k] / v0);
    a(i, 3) = 1.0;
    ++i;
  }
  return a;
}

VectorXd torque_rows(const Signals& s, std::size_t from, std::size_t to) {
  VectorXd t(static_cast<Eigen::Index>(used_rows(s, from, to)));
  Eigen::Index i = 0;
  for (std::size_t k = from; k < to; ++k) {
    if (s.use[k] != 0) t[i++] = s.tau[k];
  }
  return t;
}

// A rigid joint: τ = Jm·θ̈m + Bm·θ̇m + Fm·s + b (the reference a transmission mode must beat).
LinearFit fit_rigid(const Signals& s, std::size_t from, std::size_t to, double v0) {
  return solve(motor_columns(s, from, to, v0, 0), torque_rows(s, from, to));
}

// The link equation divided by Jl, linear in (ω_l², D/Jl, Bl/Jl, Fl/Jl, Gl/Jl):
//   θ̈l = ω_l²·δ + (D/Jl)·δ̇ − (Bl/Jl)·θ̇l − (Fl/Jl)·tanh(θ̇l/v0) − Gl/Jl.
// Returns ω_l² (0 when not determined), corrected for the central difference's
// (2 − 2·cos ωT)/T² = ω²·(1 − ω²T²/12 + …) at the mode itself.
double link_mode_w2(const Signals& s, std::size_t from, std::size_t to) {
  const auto rows = static_cast<Eigen::Index>(used_rows(s, from, to));
  MatrixXd a(rows, 5);
  VectorXd y(rows);
  const double t = s.period;
  Eigen::Index i = 0;
  for (std::size_t k = from; k < to; ++k) {
    if (s.use[k] == 0) continue;
    a(i, 0) = s.qm[k] - s.ql[k];
    a(i, 1) = s.vm[k] - s.vl[k];
    a(i, 2) = -s.vl[k];
    a(i, 3) = -s.sl[k];
    a(i, 4) = -1.0;
    y[i] = s.al[k];
    ++i;
  }
  const LinearFit f = solve(a, y);
  if (f.x.size() == 0 || !(f.x[0] > 0.0)) return 0.0;
  const double c = 1.0 - 0.5 * f.x[0] * t * t;  // cos ωT
  if (!(c > -1.0)) return f.x[0];
  const double w = std::acos(c) / t;
  return w * w;
}

struct Result {
  double k = 0.0, d = 0.0, jm = 0.0, jl = 0.0, w2 = 0.0;
  LinearFit fit;
};

// With a link encoder: τ = Jm·θ̈m + Bm·θ̇m + Fm·s + b + K·δ + D·δ̇, linear.
Result fit_with_link(const Signals& s, std::size_t from, std::size_t to, double v0) {
  MatrixXd a = motor_columns(s, from, to, v0, 2);
  Eigen::Index i = 0;
  for (std::size_t k = from; k < to; ++k) {
    if (s.use[k] == 0) continue;
    a(i, 4) = s.qm[k] - s.ql[k];
    a(i, 5) = s.vm[k] - s.vl[k];
    ++i;
  }
  Result r;
  r.fit = solve(a, torque_rows(s, from, to));
  if (r.fit.x.size() == 0) return r;
  r.jm = r.fit.x[0];
  r.k = r.fit.x[4];
  r.d = r.fit.x[5];
  return r;
}

// Motor sensing only. The link is simulated from the measured motor motion for a candidate
// p = (log K/Jl, log D/Jl, Gl/Jl, Fl/Jl); the spring torque is then Jl·h with
// h = (K/Jl)·δ + (D/Jl)·δ̇, so the motor equation is linear in (Jm, Bm, Fm, b, Jl).
struct Candidate {
  std::array<double, 4> p{};
};

double link_accel(const std::array<double, 4>& p, double w2, double c, double qm, double vm,
                  double ql, double vl, double v0) {
  return w2 * (qm - ql) + c * (vm - vl) - p[2] - p[3] * std::tanh(vl / v0);
}

Result fit_motor_only(const Signals& s, const std::array<double, 4>& p, std::size_t from,
                      std::size_t to, double v0) {
  const double w2 = std::exp(p[0]);
  const double c = std::exp(p[1]);
  const double t = s.period;
  // RK4 with the motor motion linear within each period; substeps keep ω·h ≤ 0.1.
  const int sub = std::max(1, static_cast<int>(std::ceil(t * std::sqrt(w2) / 0.1)));
  const double h = t / sub;
  std::vector<double> hl(s.qm.size(), 0.0);
  // The link is simulated from the start of the stretch that holds `from` to `to`, anew at each
  // stretch: it starts where the motor is, less the static deflection of Gl, at the motor's
  // speed (that transient is what the settle time leaves out).
  std::size_t begin = from;
  while (begin > 0 && s.first[begin] == 0) --begin;
  double ql = 0.0, vl = 0.0;
  for (std::size_t k = begin; k < to; ++k) {
    if (s.first[k] != 0) {
      ql = s.qm[k] - p[2] / w2;
      vl = s.vm[k];
    }
    hl[k] = w2 * (s.qm[k] - ql) + c * (s.vm[k] - vl);
    if (k + 1 == to || s.first[k + 1] != 0) continue;
    for (int j = 0; j < sub; ++j) {
      auto motor = [&](double frac, double& q, double& v) {
        q = s.qm[k] + frac * (s.qm[k + 1] - s.qm[k]);
        v = s.vm[k] + frac * (s.vm[k + 1] - s.vm[k]);
      };
      const double f0 = static_cast<double>(j) / sub, f1 = (j + 0.5) / sub,
                   f2 = static_cast<double>(j + 1) / sub;
      double q0, v0m, q1, v1m, q2, v2m;
      motor(f0, q0, v0m);
      motor(f1, q1, v1m);
      motor(f2, q2, v2m);
      const double k1q = vl, k1v = link_accel(p, w2, c, q0, v0m, ql, vl, v0);
      const double k2q = vl + 0.5 * h * k1v,
                   k2v = link_accel(p, w2, c, q1, v1m, ql + 0.5 * h * k1q, vl + 0.5 * h * k1v, v0);
      const double k3q = vl + 0.5 * h * k2v,
                   k3v = link_accel(p, w2, c, q1, v1m, ql + 0.5 * h * k2q, vl + 0.5 * h * k2v, v0);
      const double k4q = vl + h * k3v,
                   k4v = link_accel(p, w2, c, q2, v2m, ql + h * k3q, vl + h * k3v, v0);
      ql += h / 6.0 * (k1q + 2.0 * k2q + 2.0 * k3q + k4q);
      vl += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
    }
    if (!std::isfinite(ql) || !std::isfinite(vl)) return {};
  }
  MatrixXd a = motor_columns(s, from, to, v0, 1);
  Eigen::Index i = 0;
  for (std::size_t k = from; k < to; ++k) {
    if (s.use[k] != 0) a(i++, 4) = hl[k];
  }
  Result r;
  r.fit = solve(a, torque_rows(s, from, to));
  if (r.fit.x.size() == 0) return r;
  r.jm = r.fit.x[0];
  r.jl = r.fit.x[4];
  r.w2 = w2;
  r.k = r.jl * w2;
  r.d = r.jl * c;
  return r;
}

// Nelder–Mead over the link candidate; the objective is the torque residual of the linear fit.
std::array<double, 4> minimise(const Signals& s, std::array<double, 4> start,
                               const std::array<double, 4>& step, std::size_t from, std::size_t to,
                               double v0, double max_hz, int iterations) {
  const double max_w2 = std::pow(2.0 * std::numbers::pi * max_hz, 2.0);
  auto cost = [&](const std::array<double, 4>& p) {
    if (std::exp(p[0]) > max_w2) return std::numeric_limits<double>::infinity();
    const Result r = fit_motor_only(s, p, from, to, v0);
    // A negative link inertia is not a link.
    return r.jl > 0.0 ? r.fit.residual_rms : std::numeric_limits<double>::infinity();
  };
  std::array<std::array<double, 4>, 5> x{};
  std::array<double, 5> f{};
  x[0] = start;
  for (int i = 0; i < 4; ++i) {
    x[static_cast<std::size_t>(i + 1)] = start;
    x[static_cast<std::size_t>(i + 1)][static_cast<std::size_t>(i)] +=
        step[static_cast<std::size_t>(i)];
  }
  for (std::size_t i = 0; i < 5; ++i) f[i] = cost(x[i]);
  for (int it = 0; it < iterations; ++it) {
    std::array<std::size_t, 5> order{0, 1, 2, 3, 4};
    std::sort(order.begin(), order.end(),
              [&](std::size_t a, std::size_t b) { return f[a] < f[b]; });
    std::array<std::array<double, 4>, 5> xs{};
    std::array<double, 5> fs{};
    for (std::size_t i = 0; i < 5; ++i) {
      xs[i] = x[order[i]];
      fs[i] = f[order[i]];
    }
    x = xs;
    f = fs;
    std::array<double, 4> centroid{};
    for (std::size_t i = 0; i < 4; ++i) {
      for (std::size_t d = 0; d < 4; ++d) centroid[d] += x[i][d] / 4.0;
    }
    auto along = [&](double a) {
      std::array<double, 4> p{};
      for (std::size_t d = 0; d < 4; ++d) p[d] = centroid[d] + a * (x[4][d] - centroid[d]);
      return p;
    };
    const auto xr = along(-1.0);
    const double fr = cost(xr);
    if (fr < f[0]) {
      const auto xe = along(-2.0);
      const double fe = cost(xe);
      if (fe < fr) {
        x[4] = xe;
        f[4] = fe;
      } else {
        x[4] = xr;
        f[4] = fr;
      }
    } else if (fr < f[3]) {
      x[4] = xr;
      f[4] = fr;
    } else {
      const auto xc = along(fr < f[4] ? -0.5 : 0.5);
      const double fc = cost(xc);
      if (fc < std::min(fr, f[4])) {
        x[4] = xc;
        f[4] = fc;
      } else {
        for (std::size_t i = 1; i < 5; ++i) {
          for (std::size_t d = 0; d < 4; ++d) x[i][d] = x[0][d] + 0.5 * (x[i][d] - x[0][d]);
          f[i] = cost(x[i]);
        }
      }
    }
  }
  std::size_t best = 0;
  for (std::size_t i = 1; i < 5; ++i) {
    if (f[i] < f[best]) best = i;
  }
  return x[best];
}

Result fit(const Signals& s, std::size_t from, std::size_t to, double v0, bool link, double max_hz,
           std::array<double, 4>& p, bool search) {
  if (link) return fit_with_link(s, from, to, v0);
  if (search) {
    // The locked-rotor mode first, on a grid from 1 Hz to max_hz (5 % damping, no link load),
    // then every link parameter together from the best. Above max_hz the filtered data cannot
    // tell a link from part of the rotor (the link then moves with it).
    double best = std::numeric_limits<double>::infinity();
    for (int i = 0; i <= 60; ++i) {
      const double w = 2.0 * std::numbers::pi * std::pow(max_hz, i / 60.0);
      const std::array<double, 4> q{std::log(w * w), std::log(0.1 * w), 0.0, 0.0};
      const Result r = fit_motor_only(s, q, from, to, v0);
      if (r.jl > 0.0 && r.fit.residual_rms < best) {
        best = r.fit.residual_rms;
        p = q;
      }
    }
    if (!std::isfinite(best)) return {};
    const double w2 = std::exp(p[0]);
    p = minimise(s, p, {0.05, 0.3, 0.002 * w2, 0.002 * w2}, from, to, v0, max_hz, 300);
  } else {
    const double w2 = std::exp(p[0]);
    p = minimise(s, p, {0.02, 0.1, 0.001 * w2, 0.001 * w2}, from, to, v0, max_hz, 100);
  }
  return fit_motor_only(s, p, from, to, v0);
}

}  // namespace

StiffnessEstimate estimate_stiffness(const JointRecording& r, const StiffnessOptions& o) {
  const std::size_t n = r.motor_position.size();
  if (!(std::isfinite(r.period_s) && r.period_s > 0.0)) {
    throw std::invalid_argument("identify: period " + std::to_string(r.period_s) +
                                " s, must be finite and > 0");
  }
  if (r.torque.size() != n || (!r.link_position.empty() && r.link_position.size() != n)) {
    throw std::invalid_argument("identify: " + std::to_string(n) + " motor positions, " +
                                std::to_string(r.torque.size()) + " torques, " +
                                std::to_string(r.link_position.size()) +
                                " link positions: the sizes must agree (link: 0 or the same)");
  }
  for (std::size_t k = 0; k < n; ++k) {
    if (!std::isfinite(r.motor_position[k]) || !std::isfinite(r.torque[k]) ||
        (!r.link_position.empty() && !std::isfinite(r.link_position[k]))) {
      throw std::invalid_argument("identify: sample " + std::to_string(k) + " is not finite");
    }
  }
  for (std::size_t i = 0; i < r.filled.size(); ++i) {
    if (r.filled[i] >= n || (i > 0 && r.filled[i] <= r.filled[i - 1])) {
      throw std::invalid_argument(
          "identify: filled sample " + std::to_string(i) + " at " + std::to_string(r.filled[i]) +
          ": filled samples must be increasing and inside [0, " + std::to_string(n) + ")");
    }
  }
  for (std::size_t i = 0; i < r.breaks.size(); ++i) {
    if (r.breaks[i] == 0 || r.breaks[i] >= n || (i > 0 && r.breaks[i] <= r.breaks[i - 1])) {
      throw std::invalid_argument(
          "identify: break " + std::to_string(i) + " at sample " + std::to_string(r.breaks[i]) +
          ": breaks must be increasing and inside (0, " + std::to_string(n) + ")");
    }
  }
  if (!(o.filter_hz > 0.0 && o.filter_hz < 0.45 / r.period_s) || !(o.coulomb_velocity > 0.0) ||
      !(o.settle_s >= 0.0) || !(o.edge_s >= 0.0) || !(o.fill_guard_s >= 0.0) || o.parts < 2) {
    throw std::invalid_argument(
        "identify: options out of range (filter_hz in (0, 0.45/period), "
        "coulomb_velocity > 0, settle_s, edge_s, fill_guard_s >= 0, parts >= 2)");
  }
  if (!(std::isfinite(o.link_inertia) && o.link_inertia >= 0.0) ||
      !(o.min_mode_gain >= 0.0 && o.min_mode_gain < 1.0)) {
    throw std::invalid_argument("identify: link_inertia " + std::to_string(o.link_inertia) +
                                " (finite, >= 0), min_mode_gain " +
                                std::to_string(o.min_mode_gain) + " (in [0, 1))");
  }
  const Signals s = prepare(r, o);
  const bool link = !r.link_position.empty();
  if (static_cast<double>(s.used) * r.period_s < 2.0) {
    char buf[300];
    std::snprintf(buf, sizeof buf,
                  "identify: %zu samples in %zu stretches leave %.2f s to fit: too few, at least "
                  "2 s beside %.2f s at the start of each stretch and %.2f s at its end",
                  n, r.breaks.size() + 1, static_cast<double>(s.used) * r.period_s,
                  link ? o.edge_s : std::max(o.edge_s, o.settle_s), o.edge_s);
    throw std::invalid_argument(buf);
  }
  const std::size_t from = 0, to = s.qm.size();
  const double v0 = o.coulomb_velocity;
  std::array<double, 4> p{};
  const double max_hz = 0.5 * o.filter_hz;
  const Result whole = fit(s, from, to, v0, link, max_hz, p, true);
  const LinearFit rigid = fit_rigid(s, from, to, v0);
  if (whole.fit.x.size() == 0 || !(whole.k > 0.0) || !std::isfinite(whole.k)) {
    throw std::runtime_error(
        "identify: the data does not determine the stiffness (no motion, or no fit with a "
        "positive stiffness and link inertia)");
  }
  if (!link && whole.fit.residual_rms > (1.0 - o.min_mode_gain) * rigid.residual_rms) {
    char buf[400];
    std::snprintf(buf, sizeof buf,
                  "identify: the motor-side data shows no transmission mode: a rigid joint leaves "
                  "%.3g N·m RMS unexplained, the two-mass model %.3g (needs %.0f %% less); the "
                  "link is too light beside the rotor to be weighed from the motor: use a link "
                  "encoder",
                  rigid.residual_rms, whole.fit.residual_rms, 100.0 * o.min_mode_gain);
    throw std::runtime_error(buf);
  }
  const bool by_mode = link && o.link_inertia > 0.0;
  // The parts, each from the whole's optimum: their spread is the uncertainty (the residuals
  // are filtered, so their own variance would understate it).
  std::vector<double> ks, ds, ws;
  // Parts of equal used rows (a part may span stretches: the link restarts at each one).
  std::vector<std::size_t> cut{0};
  for (std::size_t k = 0, seen = 0; k < to; ++k) {
    seen += s.use[k] != 0 ? 1u : 0u;
    if (cut.size() < static_cast<std::size_t>(o.parts) &&
        seen * static_cast<std::size_t>(o.parts) >= s.used * cut.size()) {
      cut.push_back(k + 1);
    }
  }
  cut.push_back(to);
  for (std::size_t i = 0; i + 1 < cut.size(); ++i) {
    std::array<double, 4> q = p;
    const Result part = fit(s, cut[i], cut[i + 1], v0, link, max_hz, q, false);
    if (part.fit.x.size() != 0 && std::isfinite(part.k)) {
      ks.push_back(part.k);
      ds.push_back(part.d);
    }
    if (by_mode) ws.push_back(link_mode_w2(s, cut[i], cut[i + 1]));
  }
  auto sem = [](const std::vector<double>& v) {
    if (v.size() < 2) return std::numeric_limits<double>::infinity();
    double m = 0.0;
    for (double x : v) m += x / static_cast<double>(v.size());
    double ss = 0.0;
    for (double x : v) ss += (x - m) * (x - m);
    return std::sqrt(ss / static_cast<double>(v.size() - 1) / static_cast<double>(v.size()));
  };
  StiffnessEstimate e;
  e.stiffness = whole.k;
  e.stiffness_sigma = sem(ks);
  e.damping = whole.d;
  e.damping_sigma = sem(ds);
  e.motor_inertia = whole.jm;
  e.link_inertia = link ? o.link_inertia : whole.jl;
  e.locked_rotor_hz = link ? 0.0 : std::sqrt(whole.w2) / (2.0 * std::numbers::pi);
  e.torque_rms = whole.fit.torque_rms;
  e.residual_rms = whole.fit.residual_rms;
  e.rigid_residual_rms = rigid.residual_rms;
  e.samples = s.used;
  e.link_encoder = link;
  e.method = link ? "torque vs deflection" : "motor side only";
  if (link) {
    const double w2 = link_mode_w2(s, from, to);
    e.link_mode_hz = w2 > 0.0 ? std::sqrt(w2) / (2.0 * std::numbers::pi) : 0.0;
    e.stiffness_from_torque = whole.k;
    e.stiffness_from_torque_sigma = e.stiffness_sigma;
    if (by_mode && w2 > 0.0) {
      e.method = "link mode and model inertia";
      e.stiffness = o.link_inertia * w2;
      for (double& w : ws) w *= o.link_inertia;
      e.stiffness_sigma = sem(ws);
    }
  }
  return e;
}

std::string transmission_yaml(const std::string& joint, const StiffnessEstimate& e) {
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "# %s: identified from %zu samples (%s), K = %.4g ± %.2g N·m/rad, D = %.3g ± %.2g "
                "N·m·s/rad, residual %.3g of %.3g N·m RMS\n"
                "transmission: {stiffness: %.6g, damping: %.6g}\n",
                joint.c_str(), e.samples, e.method.c_str(), e.stiffness, e.stiffness_sigma,
                e.damping, e.damping_sigma, e.residual_rms, e.torque_rms, e.stiffness,
                std::max(0.0, e.damping));
  return buf;
}

}  // namespace trocar::identify
