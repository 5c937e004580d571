#include "trocar/canopen/bus_layout.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "trocar/base/config_error.hpp"
#include "trocar/canopen/fd_pdo.hpp"
#include "trocar/socketcan/frame.hpp"

namespace trocar::canopen {

namespace {

using base::format_value;

[[noreturn]] void refuse(const std::string& key, const std::string& value, const std::string& why) {
  throw base::ConfigError("hal.canopen." + key + ": " + value + " " + why);
}

std::string quoted(const std::string& s) { return "'" + s + "'"; }

// validate_master() and validate_drive() name the key within one bus's config ("canopen config:
// drives[1].node_id: ..."); here it is the config file's key path under `prefix`.
template <class F>
void with_key_path(const std::string& prefix, F&& check) {
  try {
    check();
  } catch (const std::invalid_argument& e) {
    std::string what = e.what();
    const std::string own = "canopen config: ";
    if (what.rfind(own, 0) == 0) what.erase(0, own.size());
    throw base::ConfigError("hal.canopen." + prefix + what);
  }
}

/// Where a joint or a node id was first seen.
struct Seen {
  std::string key;  ///< e.g. "buses[0].drives[2]".
  std::size_t bus = 0;
  bool drive = false;
};

void check_bus_settings(const CanBusConfig& b, const std::string& k) {
  if (b.name.empty()) refuse(k + "name", "''", "must name the bus");
  if (b.interface.empty()) refuse(k + "interface", "''", "must name a CAN interface");
  if (b.bit_rate == 0) refuse(k + "bit_rate", "0", "must be positive");
  if (b.fd) {
    if (b.data_bit_rate == 0) {
      refuse(k + "data_bit_rate", "0", "must be set on a CAN FD bus (the data phase's bit rate)");
    }
    if (b.data_bit_rate < b.bit_rate) {
      refuse(k + "data_bit_rate", std::to_string(b.data_bit_rate),
             "is below bit_rate " + std::to_string(b.bit_rate) +
                 " (the data phase runs at least as fast as the arbitration)");
    }
  } else if (b.data_bit_rate != 0) {
    refuse(k + "data_bit_rate", std::to_string(b.data_bit_rate),
           "is a CAN FD setting on a classic bus (fd: false): set fd: true or drop it");
  }
  if (!(b.max_bus_load > 0.0 && b.max_bus_load <= 1.0)) {
    refuse(k + "max_bus_load", format_value(b.max_bus_load), "is outside (0, 1]");
  }
  if (b.drives.empty() && b.encoders.empty()) {
    refuse(k + "drives", "[]", "a bus must carry at least one drive or encoder");
  }
}

void check_encoder(const EncoderNodeConfig& e, const std::string& k) {
  if (!(e.counts_per_unit > 0.0) || !std::isfinite(e.counts_per_unit)) {
    refuse(k + "counts_per_unit", format_value(e.counts_per_unit), "must be positive");
  }
  if (!std::isfinite(e.offset)) refuse(k + "offset", format_value(e.offset), "must be finite");
}

}  // namespace

std::vector<CanBusConfig> buses_of(const CanopenBusConfig& c) {
  if (!c.buses.empty()) return c.buses;
  CanBusConfig b;
  b.name = c.interface;
  b.interface = c.interface;
  b.fd = false;
  b.bit_rate = c.bit_rate;
  b.max_bus_load = c.max_bus_load;
  b.drives = c.drives;
  return {b};
}

void validate_layout(const CanopenBusConfig& c) {
  if (c.buses.empty()) return;
  with_key_path("", [&] { validate_master(c); });
  std::vector<std::pair<std::string, Seen>> joints;  // every joint of the layout
  for (std::size_t bi = 0; bi < c.buses.size(); ++bi) {
    const CanBusConfig& b = c.buses[bi];
    const std::string bk = "buses[" + std::to_string(bi) + "].";
    check_bus_settings(b, bk);
    for (std::size_t j = 0; j < bi; ++j) {
      const std::string jk = "buses[" + std::to_string(j) + "]";
      if (c.buses[j].name == b.name) {
        refuse(bk + "name", quoted(b.name), "is also " + jk + "'s");
      }
      if (c.buses[j].interface == b.interface) {
        refuse(bk + "interface", quoted(b.interface),
               "is also " + jk + "'s (bus " + quoted(c.buses[j].name) + "): one bus per interface");
      }
    }
    std::vector<std::pair<unsigned, std::string>> nodes;  // node id → key, on this bus
    const auto node = [&](unsigned id, const std::string& k) {
      if (!valid_node_id(id)) refuse(k + "node_id", std::to_string(id), "is outside 1..127");
      if (id == c.master_node_id) {
        refuse(k + "node_id", std::to_string(id),
               "is the master's node id (hal.canopen.master_node_id)");
      }
      for (const auto& [other, key] : nodes) {
        if (other == id) {
          refuse(k + "node_id", std::to_string(id),
                 "is also " + key + "'s on bus " + quoted(b.name) + ": one node per id on a bus");
        }
      }
      nodes.emplace_back(id, k.substr(0, k.size() - 1));
    };
    const auto joint = [&](const std::string& name, const std::string& k, bool drive) {
      if (name.empty()) refuse(k + "joint", "''", "must not be empty");
      for (const auto& [other, seen] : joints) {
        if (other != name) continue;
        if (drive && seen.drive && seen.bus != bi) {
          refuse(k + "joint", quoted(name),
                 "is also on bus " + quoted(c.buses[seen.bus].name) + " (" + seen.key +
                     "): a drive is on one bus");
        }
        refuse(k + "joint", quoted(name), "is named twice (also " + seen.key + ")");
      }
      joints.emplace_back(name, Seen{k.substr(0, k.size() - 1), bi, drive});
    };
    for (std::size_t i = 0; i < b.drives.size(); ++i) {
      const DriveConfig& d = b.drives[i];
      const std::string k = bk + "drives[" + std::to_string(i) + "].";
      joint(d.name, k, true);
      node(d.node_id, k);
      if (b.fd && d.link_encoder.enabled && d.link_encoder.tpdo != 2) {
        refuse(k + "link_encoder.tpdo", std::to_string(d.link_encoder.tpdo),
               "is a classic-bus setting: on a CAN FD bus the drive's one FD TPDO carries the "
               "link position");
      }
      with_key_path(k, [&] { validate_drive(d, ""); });
    }
    for (std::size_t i = 0; i < b.encoders.size(); ++i) {
      const EncoderNodeConfig& e = b.encoders[i];
      const std::string k = bk + "encoders[" + std::to_string(i) + "].";
      joint(e.joint, k, false);
      node(e.node_id, k);
      check_encoder(e, k);
    }
    if (b.fd) {
      const std::size_t bytes = master_rpdo_bytes(c.mode, b.drives.size());
      if (bytes > socketcan::kFdMaxLength) {
        refuse(bk + "drives", std::to_string(b.drives.size()) + " drives",
               "need a master RPDO of " + std::to_string(bytes) + " bytes (" +
                   std::to_string(rpdo_slice_bytes(c.mode)) +
                   " per drive), longer than a CAN FD frame (64 bytes): move drives to "
                   "another bus");
      }
    }
    const BusLoad load = bus_load(b, c);
    if (load.load > b.max_bus_load) {
      char why[256];
      std::snprintf(why, sizeof why,
                    "(bus %s) needs %.1f %% of the bus in the worst case at %g Hz (%zu frames "
                    "per cycle), above max_bus_load %.0f %%: move nodes to another bus or lower "
                    "the rate",
                    b.name.c_str(), load.load * 100.0, 1.0 / c.period_s, load.frames_per_cycle,
                    b.max_bus_load * 100.0);
      refuse(bk + "max_bus_load", format_value(b.max_bus_load), why);
    }
  }
}

void validate_layout_joints(const CanopenBusConfig& c, const std::vector<std::string>& joints) {
  const std::vector<CanBusConfig> buses = buses_of(c);
  for (std::size_t bi = 0; bi < buses.size(); ++bi) {
    for (std::size_t i = 0; i < buses[bi].drives.size(); ++i) {
      const std::string& name = buses[bi].drives[i].name;
      bool known = false;
      for (const std::string& j : joints) known = known || j == name;
      if (!known) {
        refuse("buses[" + std::to_string(bi) + "].drives[" + std::to_string(i) + "].joint",
               quoted(name), "is not a joint of the controller (joints[].name)");
      }
    }
  }
  for (const std::string& j : joints) {
    bool driven = false;
    for (const CanBusConfig& b : buses) {
      for (const DriveConfig& d : b.drives) driven = driven || d.name == j;
    }
    if (!driven) refuse("buses", quoted(j), "has no drive on any bus (a joint of joints[])");
  }
}

std::string format_layout_loads(const CanopenBusConfig& c) {
  std::string out;
  for (const BusLoad& l : layout_loads(c)) out += format_bus_load(l) + "\n";
  return out;
}

}  // namespace trocar::canopen
