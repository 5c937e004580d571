#pragma once
/// @file
/// The diagonal recurrent neural network N_i of one joint (section 3.2, eqs 23–32).

#include <Eigen/Core>
#include <cstdint>

#include "trocar/control/config.hpp"

namespace trocar::control {

namespace test_access {
struct DrnnAccess;
}

/// Learning rates actually applied in one step (after the Lemma 1 caps).
struct EffectiveRates {
  double delta1 = 0.0;
  double delta2 = 0.0;
  double delta3 = 0.0;
  double bound1 = 0.0;  ///< the Lemma 1 bound on δ1 this step (+inf when ω(3) = 0).
  double bound2 = 0.0;  ///< the Lemma 1 bound on δ2 this step (+inf when ω(3) = 0).
};

/// ω(1) and β: inputs × hidden, stored row-major, so one input's entries over all hidden units are
/// contiguous. Eqs 24, 28 and 30 then run across units, two per instruction, each unit's value
/// computed by exactly the operations (and in the order) of the one-unit-at-a-time form. Files,
/// digests and copy_weights() keep the column-major order (a unit's inputs together).
using InputMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

/// Weights and recurrent state of one network. Plain data, so it can be saved and compared.
struct DrnnState {
  InputMatrix w1;          ///< ω(1), inputs × hidden (eq 24).
  Eigen::VectorXd w2;      ///< ω(2), self-feedback of each hidden unit (eq 24).
  Eigen::VectorXd w3;      ///< ω(3), hidden → output (eq 25).
  Eigen::VectorXd h_prev;  ///< H(k−1).
  Eigen::VectorXd alpha;   ///< α_j(k−1) = ∂H_j/∂ω(2)_j (eq 29).
  InputMatrix beta;        ///< β_mj(k−1) = ∂H_j/∂ω(1)_mj (eq 30), inputs × hidden.
};

/// One joint's DRNN with its exact recursive sensitivities and guarded online learning.
///
/// Usage per control tick k: forward(x(k)) → O(k); then learn(ε(k)) with ε = kp·e + kd·ė
/// (feedback-error learning: the PD torque is what the network failed to supply).
/// All sizes are fixed at construction; forward() and learn() never allocate.
class Drnn {
 public:
  /// Builds the network and draws its initial weights from config.seed.
  /// @throws base::ConfigError if the configuration is invalid (see validate()).
  explicit Drnn(const DrnnConfig& config);

  /// Forward pass (eqs 23–25) and sensitivity recursion (eqs 29–30) for input x(k).
  /// Returns O(k) clamped to ±output_limit; returns 0 and trips the guard if anything is
  /// non-finite. x must have input_count() entries. RT-safe.
  double forward(const double* x) noexcept;

  /// Gradient step (eqs 26–28, 31–32) with training signal ε(k): ω ← ω + δ·ε·∂O/∂ω, with
  /// δ3 as configured and δ1, δ2 capped by Lemma 1 this step. Does nothing while tripped or
  /// when learning is off. Trips the guard on a non-finite ε or result. RT-safe.
  void learn(double epsilon) noexcept;

  /// Restores the initial weights and zeroes the recurrent state; clears the guard. Not RT:
  /// allowed in the loop only because it copies preallocated storage (RT-safe in practice).
  void reset() noexcept;

  /// True after a non-finite value was seen: the network was reset, outputs 0 and does not
  /// learn until clear_fault(). RT-safe.
  [[nodiscard]] bool tripped() const noexcept { return tripped_; }
  /// Re-arms a tripped network (weights are already the initial ones). RT-safe.
  void clear_fault() noexcept { tripped_ = false; }

  void set_learning(bool on) noexcept { learning_ = on; }
  [[nodiscard]] bool learning() const noexcept { return learning_; }

  [[nodiscard]] int hidden() const noexcept { return hidden_; }
  [[nodiscard]] int inputs() const noexcept { return inputs_; }
  [[nodiscard]] const DrnnConfig& config() const noexcept { return config_; }
  /// O(k) of the last forward() before clamping.
  [[nodiscard]] double raw_output() const noexcept { return raw_output_; }
  /// Rates applied by the last learn().
  [[nodiscard]] const EffectiveRates& rates() const noexcept { return rates_; }

  /// Current weights and recurrent state (α, β, H are those of the last forward()).
  [[nodiscard]] const DrnnState& state() const noexcept { return state_; }
  /// max_j |ω(3)_j| of the current weights: what Theorem 1 bounds and Lemma 1's rates divide
  /// by. Kept by every call that changes ω(3) (learn() finds it in the pass that updates the
  /// weights), so reading it costs a load. RT-safe.
  [[nodiscard]] double max_abs_output_weight() const noexcept {
    return w3_max_valid_ ? w3_max_ : output_weight_max();
  }
  /// Replaces weights and state (e.g. loaded learned weights).
  /// @throws base::ConfigError if a shape differs from this network's or a value is non-finite.
  void set_state(const DrnnState& state);
  /// ∂O/∂ω(2)_j and ∂O/∂ω(1)_mj at the last forward() (ω(3)_j·α_j and ω(3)_j·β_mj).
  [[nodiscard]] double output_gradient_w2(int j) const noexcept;
  [[nodiscard]] double output_gradient_w1(int m, int j) const noexcept;

 private:
  // Tests that poison weights on purpose (tests/assets/control); not in the daemon's code.
  friend struct test_access::DrnnAccess;

  void trip() noexcept;
  // max_j |ω(3)_j| computed from the weights (two units per instruction). RT-safe.
  [[nodiscard]] double output_weight_max() const noexcept;
  // Sets the kept maximum from the weights, after a change of them other than learn(). RT-safe.
  void keep_output_weight_max() noexcept;
  template <int M>
  double forward_fixed(const double* x) noexcept;
  template <int M>
  void learn_fixed(double epsilon) noexcept;

  DrnnConfig config_;
  int hidden_;
  int inputs_;
  DrnnState initial_;
  DrnnState state_;
  // Per-step workspace (preallocated).
  Eigen::VectorXd x_;     // x(k)
  Eigen::VectorXd h_;     // H(k)
  Eigen::VectorXd dfdu_;  // F'(u_j(k))
  double raw_output_ = 0.0;
  double x_norm_ = 0.0;
  // max_j |ω(3)_j| of state_.w3 while valid; DrnnAccess, which writes the weights directly,
  // clears the flag.
  double w3_max_ = 0.0;
  bool w3_max_valid_ = false;
  EffectiveRates rates_;
  bool tripped_ = false;
  bool learning_ = true;
  bool have_forward_ = false;
};

/// The logistic sigmoid F(u) = 1/(1+e^−u) of eq 24.
double sigmoid(double u) noexcept;

/// F(u) and F'(u) = F(u)·(1 − F(u)) of eq 24 for W adjacent hidden units (W = 2: one SSE2/NEON
/// register, Eigen's vectorised exp; W = 1: std::exp), exactly as Drnn::forward() evaluates
/// them. Public so that `trocar-perf` times this very code for its bound. RT-safe.
template <int W>
inline void sigmoid_units(const Eigen::Array<double, W, 1>& u, Eigen::Array<double, W, 1>& f,
                          Eigen::Array<double, W, 1>& df) noexcept {
  f = (1.0 + (-u).exp()).inverse();
  df = f * (1.0 - f);
}

}  // namespace trocar::control
