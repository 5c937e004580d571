#pragma once
/// @file
/// Bus budget: frames per cycle and worst-case bus load of a CanopenBus configuration.
/// Frame lengths follow ISO 11898-1 (classic base frame: 47 + 8·n bits without stuffing; the
/// 34 + 8·n bits from SOF to the CRC may carry up to ⌊(34 + 8·n − 1) / 4⌋ stuff bits, so an
/// 8-byte frame takes 111..135 bits).

#include <cstddef>
#include <cstdint>

namespace trocar::canopen {

struct CanopenBusConfig;

/// Bits of a classic CAN frame with an 11-bit identifier and `data_bytes` (0..8) of payload,
/// including the 3-bit interframe space; `worst_case_stuffing` adds the maximum stuff bits.
[[nodiscard]] constexpr std::uint32_t classic_frame_bits(std::size_t data_bytes,
                                                         bool worst_case_stuffing) noexcept {
  const auto n = static_cast<std::uint32_t>(data_bytes > 8 ? 8 : data_bytes);
  const std::uint32_t bits = 47 + 8 * n;
  return worst_case_stuffing ? bits + (34 + 8 * n - 1) / 4 : bits;
}

struct BusBudget {
  std::size_t frames_per_cycle = 0;   ///< SYNC + per drive: RPDO1, TPDO1, TPDO2.
  std::uint32_t bits_per_cycle = 0;   ///< worst case, those frames.
  double heartbeat_bits_per_s = 0.0;  ///< master + drive heartbeats, averaged.
  double load = 0.0;                  ///< worst-case fraction of bit_rate (cycle + heartbeats).
  double load_best_case = 0.0;        ///< same without stuff bits.
};

/// The budget of `config` (its drives, mode, period and bit rate). Pure.
[[nodiscard]] BusBudget bus_budget(const CanopenBusConfig& config) noexcept;

}  // namespace trocar::canopen
