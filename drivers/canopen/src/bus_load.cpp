#include "trocar/canopen/bus_load.hpp"

#include <cstdio>

#include "trocar/canopen/bus_layout.hpp"
#include "trocar/canopen/canopen_bus.hpp"
#include "trocar/canopen/drive_pdo.hpp"
#include "trocar/canopen/fd_pdo.hpp"
#include "trocar/socketcan/frame.hpp"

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

FrameBits fd_frame_bits(std::size_t data_bytes, bool worst_case_stuffing) noexcept {
  const std::uint32_t n =
      data_bytes > socketcan::kFdMaxLength ? 64U : socketcan::fd_valid_length(data_bytes);
  const std::uint32_t crc = n <= 16 ? 17 : 21;
  const std::uint32_t fixed_stuff = n <= 16 ? 6 : 7;
  FrameBits b{17 + 13, 1 + 4 + 8 * n + 4 + crc + fixed_stuff};
  if (worst_case_stuffing) {
    b.nominal += (17 - 1) / 4;  // 4: the arbitration phase's share of ⌊(22 + 8n − 1) / 4⌋
    b.data += 1 + 2 * n;        // the rest, ESI..data
  }
  return b;
}

namespace {

FrameBits pdo_bits(const PdoLayout& p, bool worst) noexcept {
  const std::size_t bytes = p.mapping.size_bytes();
  return p.fd ? fd_frame_bits(bytes, worst) : FrameBits{classic_frame_bits(bytes, worst), 0};
}

void add(FrameBits& sum, FrameBits f) noexcept {
  sum.nominal += f.nominal;
  sum.data += f.data;
}

}  // namespace

BusLoad bus_load(const CanBusConfig& bus, const CanopenBusConfig& c) {
  const BusPdoLayout layout = pdo_layout(bus, c.mode, c.master_node_id);
  BusLoad b;
  b.name = bus.name;
  b.interface = bus.interface;
  b.fd = bus.fd;
  b.bit_rate = bus.bit_rate;
  b.data_bit_rate = bus.data_bit_rate;
  b.period_s = c.period_s;
  b.drives = bus.drives.size();
  b.encoders = bus.encoders.size();
  b.max_bus_load = bus.max_bus_load;
  const auto count = [&](FrameBits worst, FrameBits best) {
    add(b.bits_per_cycle, worst);
    add(b.bits_per_cycle_best_case, best);
    ++b.frames_per_cycle;
  };
  count({classic_frame_bits(0, true), 0}, {classic_frame_bits(0, false), 0});  // SYNC
  for (const PdoLayout& p : layout.master_rpdos) {
    count(pdo_bits(p, true), pdo_bits(p, false));
    ++b.master_rpdo_frames;
    if (p.fd) b.master_rpdo_bytes = p.mapping.size_bytes();
  }
  for (const DrivePdos& d : layout.drives) {
    for (const PdoLayout& p : d.tpdos) {
      count(pdo_bits(p, true), pdo_bits(p, false));
      ++b.tpdo_frames;
    }
  }
  for (const EncoderPdos& e : layout.encoders) {
    count(pdo_bits(e.tpdo, true), pdo_bits(e.tpdo, false));
    ++b.encoder_frames;
  }
  const double nodes = static_cast<double>(b.drives + b.encoders);
  b.heartbeats_per_s = (c.master_heartbeat_ms > 0 ? 1000.0 / c.master_heartbeat_ms : 0.0) +
                       (c.drive_heartbeat_ms > 0 ? nodes * 1000.0 / c.drive_heartbeat_ms : 0.0);
  if (c.period_s > 0.0 && bus.bit_rate > 0) {
    const double rate = bus.bit_rate;
    const double data_rate = bus.data_bit_rate > 0 ? bus.data_bit_rate : rate;
    b.load = frame_seconds(b.bits_per_cycle, rate, data_rate) / c.period_s +
             b.heartbeats_per_s * classic_frame_bits(1, true) / rate;
    b.load_best_case = frame_seconds(b.bits_per_cycle_best_case, rate, data_rate) / c.period_s +
                       b.heartbeats_per_s * classic_frame_bits(1, false) / rate;
  }
  return b;
}

std::vector<BusLoad> layout_loads(const CanopenBusConfig& config) {
  std::vector<BusLoad> loads;
  for (const CanBusConfig& bus : buses_of(config)) loads.push_back(bus_load(bus, config));
  return loads;
}

std::string format_bus_load(const BusLoad& b) {
  char rates[64];
  if (b.fd) {
    std::snprintf(rates, sizeof rates, "CAN FD %g/%g Mbit/s", b.bit_rate * 1e-6,
                  b.data_bit_rate * 1e-6);
  } else {
    std::snprintf(rates, sizeof rates, "classic CAN %g Mbit/s", b.bit_rate * 1e-6);
  }
  char rpdo[48];
  if (b.fd) {
    std::snprintf(rpdo, sizeof rpdo, "%zu master RPDO of %zu B", b.master_rpdo_frames,
                  b.master_rpdo_bytes);
  } else {
    std::snprintf(rpdo, sizeof rpdo, "%zu RPDOs", b.master_rpdo_frames);
  }
  char bits[64];
  if (b.fd) {
    std::snprintf(bits, sizeof bits, "%u nominal + %u data bits", b.bits_per_cycle.nominal,
                  b.bits_per_cycle.data);
  } else {
    std::snprintf(bits, sizeof bits, "%u bits", b.bits_per_cycle.nominal);
  }
  char line[384];
  std::snprintf(line, sizeof line,
                "bus %s (%s, %s) at %g Hz: %zu drives, %zu encoders; %zu frames/cycle (SYNC, %s, "
                "%zu TPDOs, %zu encoder PDOs), worst case %s per cycle; load %.1f %% (no "
                "stuffing %.1f %%), ceiling %.0f %%",
                b.name.c_str(), b.interface.c_str(), rates, b.period_s > 0 ? 1.0 / b.period_s : 0.0,
                b.drives, b.encoders, b.frames_per_cycle, rpdo, b.tpdo_frames, b.encoder_frames,
                bits, b.load * 100.0, b.load_best_case * 100.0, b.max_bus_load * 100.0);
  return line;
}

}  // namespace trocar::canopen
