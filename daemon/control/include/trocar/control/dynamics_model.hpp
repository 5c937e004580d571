#pragma once
/// @file
/// The model interface of the computed-torque baseline (eqs 2–3).

#include <span>

namespace trocar::control {

/// A rigid-body model that gives the inverse dynamics of eq (1) without u_d:
/// τ = D̂(θ)·θ̈ + B̂(θ,θ̇)·θ̇ + F̂(θ,θ̇) + Ĝ(θ).
/// Computed torque (eq 2) is then τ evaluated at θ̈ = u of eq 3.
class DynamicsModel {
 public:
  virtual ~DynamicsModel() = default;
  /// Number of joints the model describes.
  [[nodiscard]] virtual int dof() const noexcept = 0;
  /// Inverse dynamics at (q, qd, qdd) into tau; all spans have dof() entries.
  /// RT-safe: implementations must not allocate, lock, log or throw.
  virtual void inverse_dynamics(std::span<const double> q, std::span<const double> qd,
                                std::span<const double> qdd, std::span<double> tau) noexcept = 0;
};

}  // namespace trocar::control
