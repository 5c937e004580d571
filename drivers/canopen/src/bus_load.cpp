#include "trocar/canopen/bus_load.hpp"

#include "trocar/canopen/canopen_bus.hpp"
#include "trocar/canopen/drive_pdo.hpp"

namespace trocar::canopen {

BusBudget bus_budget(const CanopenBusConfig& c) noexcept {
  BusBudget b;
  const std::size_t rpdo = rpdo1_mapping(c.mode).size_bytes();
  const std::size_t tpdo1 = tpdo1_mapping().size_bytes();
  const std::size_t n = c.drives.size();
  b.frames_per_cycle = 1 + 3 * n;
  b.bits_per_cycle = classic_frame_bits(0, true);
  std::uint32_t best_per_cycle = classic_frame_bits(0, false);
  for (const DriveConfig& d : c.drives) {
    // TPDO2 grows by the link encoder's 4 bytes where there is one.
    const std::size_t tpdo2 =
        tpdo2_mapping(d.link_encoder.enabled ? d.link_encoder.subindex : 0).size_bytes();
    b.bits_per_cycle += classic_frame_bits(rpdo, true) + classic_frame_bits(tpdo1, true) +
                        classic_frame_bits(tpdo2, true);
    best_per_cycle += classic_frame_bits(rpdo, false) + classic_frame_bits(tpdo1, false) +
                      classic_frame_bits(tpdo2, false);
  }
  const double heartbeats_per_s =
      (c.master_heartbeat_ms > 0 ? 1000.0 / c.master_heartbeat_ms : 0.0) +
      (c.drive_heartbeat_ms > 0 ? static_cast<double>(n) * 1000.0 / c.drive_heartbeat_ms : 0.0);
  b.heartbeat_bits_per_s = heartbeats_per_s * classic_frame_bits(1, true);
  if (c.period_s > 0.0 && c.bit_rate > 0) {
    b.load = (b.bits_per_cycle / c.period_s + b.heartbeat_bits_per_s) / c.bit_rate;
    b.load_best_case =
        (best_per_cycle / c.period_s + heartbeats_per_s * classic_frame_bits(1, false)) /
        c.bit_rate;
  }
  return b;
}

}  // namespace trocar::canopen
