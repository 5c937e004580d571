#pragma once
/// @file
/// Bus budget: frames per cycle and worst-case bus load of a CanopenBus configuration.
/// Frame lengths follow ISO 11898-1 (classic base frame: 47 + 8·n bits without stuffing; the
/// 34 + 8·n bits from SOF to the CRC may carry up to ⌊(34 + 8·n − 1) / 4⌋ stuff bits, so an
/// 8-byte frame takes 111..135 bits).
///
/// The multi-bus layout (bus_layout.hpp) is budgeted per bus by bus_load(): classic frames as
/// above, CAN FD frames by phase (fd_frame_bits), every frame of one cycle plus the heartbeats.

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace trocar::canopen {

struct CanopenBusConfig;
struct CanBusConfig;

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

/// Bits of one frame by phase: `nominal` at the arbitration bit rate, `data` at the data bit rate
/// (0 for a classic frame).
struct FrameBits {
  std::uint32_t nominal = 0;
  std::uint32_t data = 0;
  friend constexpr bool operator==(const FrameBits&, const FrameBits&) = default;
};

/// Bits of a CAN FD frame (ISO 11898-1:2015, base format, 11-bit identifier, bit rate switch)
/// with `data_bytes` rounded up to a valid FD length n (0..8, 12, 16, 20, 24, 32, 48, 64), the
/// 3-bit interframe space included:
///   nominal rate: SOF, identifier 11, RRS, IDE, FDF, res, BRS = 17, and after the data phase CRC
///     delimiter, ACK, ACK delimiter, EOF 7, IFS 3 = 13: 30 bits;
///   data rate: ESI, DLC 4, data 8·n, stuff count 4, CRC 17 (n ≤ 16) or 21, and the fixed stuff
///     bits of the CRC field (one before the stuff count, one after every 4th bit of stuff count
///     + CRC): 6 with CRC-17, 7 with CRC-21.
/// `worst_case_stuffing` adds the most dynamic stuff bits SOF..data can carry, ⌊(22 + 8·n − 1) /
/// 4⌋ = 5 + 2·n: 4 counted in the arbitration phase (⌊(17 − 1) / 4⌋), 1 + 2·n in the data phase.
/// So 12 bytes take 34 + 153 bits, 16 bytes 34 + 193, 64 bytes 34 + 678; bytes above 64 count
/// as 64.
[[nodiscard]] FrameBits fd_frame_bits(std::size_t data_bytes, bool worst_case_stuffing) noexcept;

/// Seconds on the wire of `bits` at the two rates.
[[nodiscard]] constexpr double frame_seconds(FrameBits bits, double bit_rate,
                                             double data_bit_rate) noexcept {
  return bits.nominal / bit_rate + (bits.data > 0 ? bits.data / data_bit_rate : 0.0);
}

/// The budget of one bus of a multi-bus layout at the master's period.
/// Per cycle: SYNC (classic, no counter), the master's RPDOs (FD: one shared frame; classic: one
/// per drive), every drive's TPDOs, every encoder's TPDO. Averaged: the master's heartbeat and
/// every node's (drives and encoders, drive_heartbeat_ms), classic 1-byte frames. PDOs on an FD
/// bus are FD frames with bit rate switch; SYNC and heartbeats stay classic on either bus.
struct BusLoad {
  std::string name;
  std::string interface;
  bool fd = false;
  std::uint32_t bit_rate = 0;
  std::uint32_t data_bit_rate = 0;
  double period_s = 0.0;
  std::size_t drives = 0;
  std::size_t encoders = 0;
  std::size_t master_rpdo_frames = 0;  ///< per cycle.
  std::size_t master_rpdo_bytes = 0;   ///< FD: the shared RPDO's length on the wire; classic 0.
  std::size_t tpdo_frames = 0;         ///< drives' TPDOs per cycle.
  std::size_t encoder_frames = 0;      ///< encoders' TPDOs per cycle.
  std::size_t frames_per_cycle = 0;    ///< SYNC + the three above.
  FrameBits bits_per_cycle;            ///< worst-case stuffing, those frames.
  FrameBits bits_per_cycle_best_case;  ///< no dynamic stuff bits.
  double heartbeats_per_s = 0.0;
  double load = 0.0;            ///< worst-case fraction of the bus time (cycle + heartbeats).
  double load_best_case = 0.0;  ///< same without dynamic stuff bits.
  double max_bus_load = 0.0;    ///< the bus's ceiling (CanBusConfig::max_bus_load).
};

/// The budget of `bus` with the master settings of `config` (mode, period_s, master node id,
/// heartbeats). Pure; the frame lengths come from pdo_layout(), so the budget is the layout's.
/// @throws std::invalid_argument as pdo_layout() (a master RPDO over 64 bytes).
[[nodiscard]] BusLoad bus_load(const CanBusConfig& bus, const CanopenBusConfig& config);
/// bus_load() of every bus of the layout (buses_of(config), bus_layout.hpp).
[[nodiscard]] std::vector<BusLoad> layout_loads(const CanopenBusConfig& config);
/// One line for the bus, e.g. "bus arm_a (can0, CAN FD 1/5 Mbit/s) at 1000 Hz: 4 drives, 0
/// encoders; 6 frames/cycle (SYNC, 1 master RPDO of 16 B, 4 TPDOs, 0 encoder PDOs), worst case
/// 225 nominal + 805 data bits per cycle; load 40.6 % (no stuffing 33.4 %), ceiling 60 %".
[[nodiscard]] std::string format_bus_load(const BusLoad& load);

}  // namespace trocar::canopen
