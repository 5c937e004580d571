#include "trocar/control/drnn.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <type_traits>

namespace trocar::control {
namespace {

// splitmix64: a tiny, portable generator so the initial weights are identical on every
// platform and standard library (std::uniform_real_distribution is not).
std::uint64_t splitmix64(std::uint64_t& s) noexcept {
  std::uint64_t z = (s += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// Uniform in [−scale, scale).
double uniform(std::uint64_t& s, double scale) noexcept {
  const double unit = static_cast<double>(splitmix64(s) >> 11) * 0x1.0p-53;  // [0, 1)
  return scale * (2.0 * unit - 1.0);
}

bool same_shape(const DrnnState& a, const DrnnState& b) noexcept {
  return a.w1.rows() == b.w1.rows() && a.w1.cols() == b.w1.cols() && a.w2.size() == b.w2.size() &&
         a.w3.size() == b.w3.size() && a.h_prev.size() == b.h_prev.size() &&
         a.alpha.size() == b.alpha.size() && a.beta.rows() == b.beta.rows() &&
         a.beta.cols() == b.beta.cols();
}

bool all_finite(const DrnnState& s) noexcept {
  return s.w1.allFinite() && s.w2.allFinite() && s.w3.allFinite() && s.h_prev.allFinite() &&
         s.alpha.allFinite() && s.beta.allFinite();
}

// A run of W adjacent hidden units (W = 2: one SSE2/NEON register). Every operation on it is
// elementwise, so each unit gets exactly the operations of the one-unit-at-a-time form.
template <int W>
using Lanes = Eigen::Array<double, W, 1>;

template <int W>
Eigen::Map<Lanes<W>> at(double* p) noexcept {
  return Eigen::Map<Lanes<W>>(p);
}
template <int W>
Eigen::Map<const Lanes<W>> at(const double* p) noexcept {
  return Eigen::Map<const Lanes<W>>(p);
}

// Calls f(lanes, j) for units j, j + 1 (lanes = integral_constant<int, 2>) and, when h is odd,
// once for the last unit alone (integral_constant<int, 1>).
template <class F>
inline void across_units(int h, F&& f) noexcept {
  int j = 0;
  for (; j + 2 <= h; j += 2) f(std::integral_constant<int, 2>{}, j);
  if (j < h) f(std::integral_constant<int, 1>{}, j);
}

// A sum taken only to see whether every value was finite: its order does not matter (it could
// only for finite values near overflow, 1e308), so it runs in two lanes plus one.
struct FiniteCheck {
  Lanes<2> pair = Lanes<2>::Zero();
  double single = 0.0;
  template <int W>
  void add(const Lanes<W>& v) noexcept {
    if constexpr (W == 2) {
      pair += v;
    } else {
      single += v(0);
    }
  }
  [[nodiscard]] double sum() const noexcept { return pair.sum() + single; }
};

// The largest |value| over units: exact in any order, so it too runs in two lanes plus one.
struct MaxAbs {
  Lanes<2> pair = Lanes<2>::Zero();
  double single = 0.0;
  template <int W>
  void add(const Lanes<W>& v) noexcept {
    if constexpr (W == 2) {
      pair = pair.max(v.abs());
    } else {
      single = std::max(single, std::abs(v(0)));
    }
  }
  [[nodiscard]] double value() const noexcept { return std::max(single, pair.maxCoeff()); }
};

}  // namespace

double sigmoid(double u) noexcept { return 1.0 / (1.0 + std::exp(-u)); }

Drnn::Drnn(const DrnnConfig& config)
    : config_(config), hidden_(config.hidden), inputs_(input_count(config)) {
  validate(config_);
  const Eigen::Index h = hidden_;
  const Eigen::Index m = inputs_;
  initial_.w1.resize(m, h);
  initial_.w2.resize(h);
  initial_.w3.resize(h);
  std::uint64_t s = config_.seed;
  for (Eigen::Index j = 0; j < h; ++j) {
    for (Eigen::Index i = 0; i < m; ++i) initial_.w1(i, j) = uniform(s, config_.init_input_weight);
    initial_.w2(j) = uniform(s, config_.init_feedback_weight);
    initial_.w3(j) = uniform(s, config_.init_output_weight);
  }
  initial_.h_prev = Eigen::VectorXd::Zero(h);
  initial_.alpha = Eigen::VectorXd::Zero(h);
  initial_.beta = Eigen::MatrixXd::Zero(m, h);
  state_ = initial_;
  keep_output_weight_max();
  x_ = Eigen::VectorXd::Zero(m);
  h_ = Eigen::VectorXd::Zero(h);
  dfdu_ = Eigen::VectorXd::Zero(h);
}

double Drnn::forward(const double* x) noexcept {
  if (tripped_) {
    raw_output_ = 0.0;
    return 0.0;
  }
  // The input count is 3 or 4: fixed at compile time so the inner loops unroll.
  return inputs_ == 4 ? forward_fixed<4>(x) : forward_fixed<3>(x);
}

template <int M>
double Drnn::forward_fixed(const double* x) noexcept {
  constexpr int m_count = M;
  // x(k) in locals: the stores to β below could alias the members' heap storage, so the compiler
  // would reload every input after every store.
  double xk[static_cast<std::size_t>(M)];
  double check = 0.0;
  double norm2 = 0.0;
  for (int m = 0; m < m_count; ++m) {
    xk[m] = x[m];
    x_[m] = x[m];
    check += x[m];
    norm2 += x[m] * x[m];
  }
  if (!std::isfinite(check) || !std::isfinite(norm2)) {
    trip();
    return 0.0;
  }
  x_norm_ = std::sqrt(norm2);

  const int h = hidden_;
  double* alpha = state_.alpha.data();
  double* beta = state_.beta.data();    // row m: β_m· over the units
  const double* w1 = state_.w1.data();  // row m: ω(1)_m· over the units
  const double* w2 = state_.w2.data();
  const double* w3 = state_.w3.data();
  double* h_prev = state_.h_prev.data();
  double* hk = h_.data();
  double* dk = dfdu_.data();
  // The recurrence is diagonal: unit j's eqs 24, 29 and 30 need only unit j's own values, so each
  // pass runs across units, two at a time. The sigmoids have a pass of their own: their exps are
  // long dependency chains, and only side by side do they overlap one another (in one fused pass
  // per pair, the same instructions took 15 % longer).
  across_units(h, [&](auto lanes, int j) {
    constexpr int W = decltype(lanes)::value;
    // eq 24: u_j(k) = ω(2)_j·H_j(k−1) + Σ_m ω(1)_mj·x_m(k), summed over m in order.
    Lanes<W> uj = at<W>(w2 + j) * at<W>(h_prev + j);
    for (int m = 0; m < m_count; ++m) uj += at<W>(w1 + m * h + j) * xk[m];
    at<W>(hk + j) = uj;  // u_j(k) until F(u_j(k)) replaces it below
  });
  across_units(h, [&](auto lanes, int j) {
    constexpr int W = decltype(lanes)::value;
    // eq 24: H_j(k) = F(u_j(k)), the logistic sigmoid, and F'(u_j(k)).
    Lanes<W> f;
    Lanes<W> d;
    sigmoid_units<W>(at<W>(hk + j), f, d);
    at<W>(hk + j) = f;
    at<W>(dk + j) = d;
  });
  FiniteCheck sens;
  across_units(h, [&](auto lanes, int j) {
    constexpr int W = decltype(lanes)::value;
    const Lanes<W> d = at<W>(dk + j);
    const Lanes<W> w2j = at<W>(w2 + j);
    // eq 29: α_j(k) = F'(u_j(k))·[H_j(k−1) + ω(2)_j·α_j(k−1)].
    const Lanes<W> a = d * (at<W>(h_prev + j) + w2j * at<W>(alpha + j));
    at<W>(alpha + j) = a;
    sens.add(a);
    for (int m = 0; m < m_count; ++m) {
      // eq 30: β_mj(k) = F'(u_j(k))·[x_m(k) + ω(2)_j·β_mj(k−1)].
      auto betam = at<W>(beta + m * h + j);
      const Lanes<W> b = d * (xk[m] + w2j * betam);
      betam = b;
      sens.add(b);
    }
    // H(k) becomes H(k−1) of the next step (a trip below zeroes it again).
    at<W>(h_prev + j) = at<W>(hk + j);
  });
  double out = 0.0;
  for (int j = 0; j < h; ++j) out += w3[j] * hk[j];  // eq 25: O(k) = Σ_j ω(3)_j·H_j(k), in order.
  if (!std::isfinite(out) || !std::isfinite(sens.sum())) {
    trip();
    return 0.0;
  }
  raw_output_ = out;
  have_forward_ = true;
  return std::clamp(out, -config_.output_limit, config_.output_limit);
}

void Drnn::learn(double epsilon) noexcept {
  if (tripped_ || !learning_ || !have_forward_) {
    rates_ = EffectiveRates{};
    return;
  }
  if (!std::isfinite(epsilon)) {
    trip();
    return;
  }
  if (inputs_ == 4) {
    learn_fixed<4>(epsilon);
  } else {
    learn_fixed<3>(epsilon);
  }
}

template <int M>
void Drnn::learn_fixed(double epsilon) noexcept {
  constexpr int m_count = M;
  const int h = hidden_;
  double* w1 = state_.w1.data();
  double* w2 = state_.w2.data();
  double* w3 = state_.w3.data();
  const double* alpha = state_.alpha.data();
  const double* beta = state_.beta.data();
  const double* hk = h_.data();

  // Lemma 1 (eq 37) per layer, with the gradients of this step: ∂O/∂ω(2)_j = ω(3)_j·α_j and
  // ∂O/∂ω(1)_mj = ω(3)_j·β_mj. With |α|, |β/x| bounded as in the proof of Theorem 1 this gives
  // δ2 < (2/h)·(1/|ω3|max)² and δ1 < (2/h)·(1/(|ω3|max·‖x‖))² (the paper's eqs 40–41 drop
  // factors; this is the form that follows from its own Lemma). Applied every step.
  // (The maximum of the weights the last step left, kept since: max_abs_output_weight().)
  const double w3max = max_abs_output_weight();
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const double two_over_h = 2.0 / h;
  rates_.bound2 = w3max > 0.0 ? two_over_h / (w3max * w3max) : kInf;
  const double wx = w3max * x_norm_;
  rates_.bound1 = wx > 0.0 ? two_over_h / (wx * wx) : kInf;
  // In locals: the weight stores below could alias the members, which would be reloaded after
  // every store.
  const double delta1 = std::min(config_.delta1, config_.rate_safety * rates_.bound1);
  const double delta2 = std::min(config_.delta2, config_.rate_safety * rates_.bound2);
  const double delta3 = config_.delta3;  // < 2/h by validate() (eq 38)
  rates_.delta1 = delta1;
  rates_.delta2 = delta2;
  rates_.delta3 = delta3;

  // eqs 26–28 and 31: ω(k+1) = ω(k) − δ·∇E = ω(k) + δ·ε·∂O/∂ω. The gradients use ω(3)(k).
  // The optional box on ω(3) is a projection: it never moves a weight away from the step's
  // target, so the step's error bound (Lemma 1) still holds, and |ω3| stays inside Theorem 1's
  // premise online.
  const double w3_limit = config_.output_weight_limit > 0.0 ? config_.output_weight_limit : kInf;
  // δ·ε·ω(3)_j is evaluated left to right, so the products common to a unit (δ1·g, δ2·g) and to
  // every unit (δ3·ε) are the same values computed once.
  const double d3e = delta3 * epsilon;
  FiniteCheck check;
  MaxAbs w3max_next;  // max |ω(3)(k+1)|, from the values just stored
  across_units(h, [&](auto lanes, int j) {
    constexpr int W = decltype(lanes)::value;
    const Lanes<W> w3j = at<W>(w3 + j);
    const Lanes<W> g = epsilon * w3j;
    const Lanes<W> c1 = delta1 * g;
    for (int m = 0; m < m_count; ++m) {
      auto w1m = at<W>(w1 + m * h + j);
      w1m += c1 * at<W>(beta + m * h + j);  // eq 28
      check.add(Lanes<W>(w1m));
    }
    auto w2j = at<W>(w2 + j);
    w2j += (delta2 * g) * at<W>(alpha + j);  // eq 27
    // eq 26, then the box by std::clamp's own comparisons, so a NaN stays a NaN for the check
    // below (δ3·ε overflowing to ∞ times an H of exactly 0 makes one; Eigen leaves what max/min
    // give a NaN undefined).
    const Lanes<W> v = w3j + d3e * at<W>(hk + j);
    const Lanes<W> w3n = (v < -w3_limit).select(-w3_limit, (w3_limit < v).select(w3_limit, v));
    at<W>(w3 + j) = w3n;
    check.add(Lanes<W>(w2j + w3n));
    w3max_next.add(w3n);
  });
  // A NaN anywhere trips (and reset() sets the maximum of the initial weights).
  w3_max_ = w3max_next.value();
  w3_max_valid_ = true;
  if (!std::isfinite(check.sum())) trip();
}

double Drnn::output_weight_max() const noexcept {
  const double* w3 = state_.w3.data();
  MaxAbs m;
  across_units(hidden_, [&](auto lanes, int j) {
    constexpr int W = decltype(lanes)::value;
    m.add(Lanes<W>(at<W>(w3 + j)));
  });
  return m.value();
}

void Drnn::keep_output_weight_max() noexcept {
  w3_max_ = output_weight_max();
  w3_max_valid_ = true;
}

void Drnn::reset() noexcept {
  // Same shapes: Eigen assigns in place, no allocation.
  state_.w1 = initial_.w1;
  state_.w2 = initial_.w2;
  state_.w3 = initial_.w3;
  state_.h_prev.setZero();
  state_.alpha.setZero();
  state_.beta.setZero();
  keep_output_weight_max();
  h_.setZero();
  dfdu_.setZero();
  raw_output_ = 0.0;
  have_forward_ = false;
  rates_ = EffectiveRates{};
  tripped_ = false;
}

void Drnn::trip() noexcept {
  reset();
  tripped_ = true;
}

void Drnn::set_state(const DrnnState& state) {
  if (!same_shape(state, state_)) {
    throw base::ConfigError("network state: shape (inputs " + std::to_string(state.w1.rows()) +
                            ", hidden " + std::to_string(state.w1.cols()) +
                            ") does not match the network (inputs " + std::to_string(inputs_) +
                            ", hidden " + std::to_string(hidden_) + ")");
  }
  if (!all_finite(state)) throw base::ConfigError("network state: contains a non-finite value");
  state_ = state;
  keep_output_weight_max();
  for (int j = 0; j < hidden_; ++j) h_[j] = state_.h_prev[j];
  have_forward_ = false;
  tripped_ = false;
}

double Drnn::output_gradient_w2(int j) const noexcept { return state_.w3[j] * state_.alpha[j]; }

double Drnn::output_gradient_w1(int m, int j) const noexcept {
  return state_.w3[j] * state_.beta(m, j);
}

}  // namespace trocar::control
