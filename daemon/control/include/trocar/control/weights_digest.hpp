#pragma once
/// @file
/// A digest of an arm's learned network weights (idl/trocar.idl, WeightsDigest): FNV-1a 64 over
/// the IEEE-754 little-endian bytes of every joint's ω(1) (column-major), ω(2) and ω(3), joints in
/// the controller's order. The same values the weights file holds (weights_io.hpp), so a digest
/// names the file a run saved without shipping it; the recurrent state (H, α, β) is not learned
/// and is left out.
///
/// The RT thread only copies the weights (copy_weights(), a few KB); hashing is for the non-RT
/// side, over that copy or over a stopped controller.

#include <cstddef>
#include <cstdint>
#include <span>

#include "trocar/control/controller.hpp"

namespace trocar::control {

/// FNV-1a 64 offset basis and prime.
inline constexpr std::uint64_t kFnv1a64Offset = 0xcbf29ce484222325ULL;
inline constexpr std::uint64_t kFnv1a64Prime = 0x100000001b3ULL;

/// Weights of one network: inputs·hidden + hidden + hidden.
[[nodiscard]] std::size_t weight_count(const Drnn& network) noexcept;
/// Weights of every joint's network (what copy_weights() writes and a digest covers).
[[nodiscard]] std::size_t weight_count(const Controller& controller) noexcept;

/// Copies every joint's ω(1), ω(2), ω(3) into `out`, in digest order. Copies nothing and returns
/// 0 when `out` has fewer than weight_count(controller) entries. RT-safe (memcpy only).
/// @return the number of weights written.
std::size_t copy_weights(const Controller& controller, std::span<double> out) noexcept;

/// FNV-1a 64 over the little-endian bytes of `weights`, in order.
[[nodiscard]] std::uint64_t weights_digest(std::span<const double> weights) noexcept;
/// The digest of the controller's current weights (non-RT: iterates, never allocates).
[[nodiscard]] std::uint64_t weights_digest(const Controller& controller) noexcept;

}  // namespace trocar::control
