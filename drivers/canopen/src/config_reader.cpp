#include "trocar/canopen/config_reader.hpp"

#include <chrono>
#include <cstdint>
#include <string>

#include "trocar/canopen/bus_layout.hpp"

namespace trocar::canopen {
namespace {

using config::YamlReader;

bool parse_op_mode(const std::string& t, OperationMode& m) {
  if (t == "cst") {
    m = OperationMode::kCyclicSynchronousTorque;
  } else if (t == "csp") {
    m = OperationMode::kCyclicSynchronousPosition;
  } else {
    return false;
  }
  return true;
}

// Reads an unsigned value that must fit in T (uint8_t, uint16_t).
template <class T>
void read_small(YamlReader& r, const char* key, T& out, std::uint32_t max) {
  std::uint32_t v = out;
  r.read(key, v);
  if (v > max) r.fail(key, std::to_string(v) + " must be <= " + std::to_string(max));
  out = static_cast<T>(v);
}

// A 32-bit CANopen value as written in a device's documentation: 0x-prefixed hexadecimal (vendor
// ids are assigned that way) or decimal.
std::uint32_t read_u32_hex(YamlReader& r, const char* key) {
  std::string text;
  r.read(key, text);
  const bool hex = text.size() > 2 && text[0] == '0' && (text[1] == 'x' || text[1] == 'X');
  const std::string digits = hex ? text.substr(2) : text;
  const char* ok = hex ? "0123456789abcdefABCDEF" : "0123456789";
  if (digits.empty() || digits.find_first_not_of(ok) != std::string::npos ||
      digits.size() > (hex ? 8U : 10U)) {
    r.fail(key, "'" + text + "' is not a 32-bit value (0x0 to 0xFFFFFFFF, or decimal)");
  }
  const unsigned long long v = std::stoull(digits, nullptr, hex ? 16 : 10);
  if (v > 0xFFFFFFFFULL) r.fail(key, "'" + text + "' is more than 0xFFFFFFFF");
  return static_cast<std::uint32_t>(v);
}

// `identity: {vendor_id, product_code}`: what 0x1018 must answer (NodeIdentity).
void read_identity(YamlReader& node, NodeIdentity& out) {
  if (!node.has("identity")) return;
  YamlReader i = node.child("identity");
  if (!i.has("vendor_id") && !i.has("product_code")) {
    node.fail("identity", "names neither vendor_id nor product_code: nothing to check");
  }
  if (i.has("vendor_id")) out.vendor_id = read_u32_hex(i, "vendor_id");
  if (i.has("product_code")) out.product_code = read_u32_hex(i, "product_code");
  i.finish();
}

DriveConfig read_drive(YamlReader& d) {
  DriveConfig dc;
  d.require("joint");
  d.require("node_id");
  d.read("joint", dc.name);
  read_small(d, "node_id", dc.node_id, 127);
  d.read("counts_per_unit", dc.counts_per_unit);
  d.read("velocity_counts_per_unit", dc.velocity_counts_per_unit);
  d.read("rated_torque", dc.rated_torque);
  read_small(d, "max_torque_permille", dc.max_torque_permille, 65535);
  d.read("position_range", dc.position_range);
  d.read("max_velocity", dc.max_velocity);
  if (d.has("link_encoder")) {
    YamlReader l = d.child("link_encoder");
    l.require("counts_per_unit");
    dc.link_encoder.enabled = true;
    l.read("counts_per_unit", dc.link_encoder.counts_per_unit);
    l.read("offset", dc.link_encoder.offset);
    read_small(l, "subindex", dc.link_encoder.subindex, 255);
    read_small(l, "tpdo", dc.link_encoder.tpdo, 255);
    l.finish();
  }
  read_identity(d, dc.identity);
  d.finish();
  return dc;
}

EncoderNodeConfig read_encoder(YamlReader& e) {
  EncoderNodeConfig ec;
  e.require("joint");
  e.require("node_id");
  e.read("joint", ec.joint);
  read_small(e, "node_id", ec.node_id, 127);
  e.read("counts_per_unit", ec.counts_per_unit);
  e.read("offset", ec.offset);
  read_identity(e, ec.identity);
  e.finish();
  return ec;
}

CanBusConfig read_bus(YamlReader& r) {
  CanBusConfig bus;
  r.require("name");
  r.require("interface");
  r.read("name", bus.name);
  r.read("interface", bus.interface);
  r.read("fd", bus.fd);
  r.read("bit_rate", bus.bit_rate);
  r.read("data_bit_rate", bus.data_bit_rate);
  r.read("max_bus_load", bus.max_bus_load);
  for (YamlReader d : r.sequence("drives")) bus.drives.push_back(read_drive(d));
  for (YamlReader e : r.sequence("encoders")) bus.encoders.push_back(read_encoder(e));
  r.finish();
  return bus;
}

}  // namespace

void read_config(YamlReader c, CanopenBusConfig& b) {
  c.read_enum("mode", b.mode, &parse_op_mode, "cst, csp");
  read_small(c, "master_node_id", b.master_node_id, 127);
  read_small(c, "master_heartbeat_ms", b.master_heartbeat_ms, 65535);
  read_small(c, "drive_consumer_timeout_ms", b.drive_consumer_timeout_ms, 65535);
  read_small(c, "drive_heartbeat_ms", b.drive_heartbeat_ms, 65535);
  read_small(c, "heartbeat_timeout_ms", b.heartbeat_timeout_ms, 65535);
  int quick_stop = b.quick_stop_option, abort_connection = b.abort_connection_option;
  c.read("quick_stop_option", quick_stop);
  c.read("abort_connection_option", abort_connection);
  if (quick_stop < -32768 || quick_stop > 32767) c.fail("quick_stop_option", "out of range");
  if (abort_connection < -32768 || abort_connection > 32767) {
    c.fail("abort_connection_option", "out of range");
  }
  b.quick_stop_option = static_cast<std::int16_t>(quick_stop);
  b.abort_connection_option = static_cast<std::int16_t>(abort_connection);
  c.read("stale_fault_cycles", b.stale_fault_cycles);
  std::uint32_t sdo_ms = static_cast<std::uint32_t>(b.sdo_timeout.count());
  std::uint32_t boot_ms = static_cast<std::uint32_t>(b.boot_timeout.count());
  c.read("sdo_timeout_ms", sdo_ms);
  c.read("boot_timeout_ms", boot_ms);
  b.sdo_timeout = std::chrono::milliseconds(sdo_ms);
  b.boot_timeout = std::chrono::milliseconds(boot_ms);
  if (c.has("buses")) {
    // The multi-bus form: every bus carries its own interface, bit rates, ceiling and drives.
    for (const char* key : {"interface", "fd", "bit_rate", "max_bus_load"}) {
      if (!c.has(key)) continue;
      std::string value;
      c.read(key, value);
      c.fail(key, value + " belongs to the single-bus form: beside `buses` each bus sets its own");
    }
    if (c.has("drives")) {
      c.fail("drives",
             "(a list) belongs to the single-bus form: beside `buses` each bus lists its own");
    }
    std::vector<YamlReader> buses = c.sequence("buses");
    if (buses.empty()) c.fail("buses", "[] must list at least one bus");
    b.buses.clear();
    for (YamlReader bus : buses) b.buses.push_back(read_bus(bus));
  } else {
    c.read("interface", b.interface);
    c.read("fd", b.fd);
    c.read("bit_rate", b.bit_rate);
    c.read("max_bus_load", b.max_bus_load);
    for (YamlReader d : c.sequence("drives")) b.drives.push_back(read_drive(d));
  }
  c.finish();
}

CanopenBusConfig read_layout_file(const std::string& path) {
  const YAML::Node doc = config::load_file(path);
  CanopenBusConfig c;
  if (!doc.IsMap()) throw base::ConfigError(path + ": not a mapping");
  YamlReader top(doc, "");
  top.read("period_s", c.period_s);
  const YAML::Node hal = doc["hal"];
  read_config(YamlReader(hal && hal.IsMap() ? hal["canopen"] : YAML::Node(), "hal.canopen"), c);
  return c;
}

void validate_for_joints(const CanopenBusConfig& c, const std::vector<std::string>& joints) {
  if (!c.buses.empty()) {
    validate_layout(c);
    validate_layout_joints(c, joints);
    return;
  }
  if (c.drives.size() != joints.size()) {
    throw base::ConfigError("hal.canopen.drives: " + std::to_string(c.drives.size()) +
                            " drives for " + std::to_string(joints.size()) + " joints");
  }
  for (std::size_t i = 0; i < c.drives.size(); ++i) {
    if (c.drives[i].name != joints[i]) {
      throw base::ConfigError("hal.canopen.drives[" + std::to_string(i) + "].joint: '" +
                              c.drives[i].name + "' must be '" + joints[i] +
                              "' (drives in the order of joints)");
    }
  }
  try {
    validate(c);
  } catch (const std::exception& e) {
    // validate() names the key within the section ("canopen config: drives[1].node_id: ..."):
    // here it is the config file's key path.
    std::string what = e.what();
    const std::string own = "canopen config: ";
    if (what.rfind(own, 0) == 0) what.erase(0, own.size());
    throw base::ConfigError("hal.canopen." + what);
  }
}

void validate_link_encoders(const CanopenBusConfig& c, const std::vector<bool>& flexible,
                            const std::vector<std::string>& joints) {
  for (std::size_t b = 0; b < c.buses.size(); ++b) {
    const std::vector<DriveConfig>& drives = c.buses[b].drives;
    for (std::size_t i = 0; i < drives.size(); ++i) {
      if (!drives[i].link_encoder.enabled) continue;
      std::size_t k = 0;
      while (k < joints.size() && joints[k] != drives[i].name) ++k;
      if (k < flexible.size() && flexible[k]) continue;
      throw base::ConfigError("hal.canopen.buses[" + std::to_string(b) + "].drives[" +
                              std::to_string(i) + "].link_encoder: set on joint '" +
                              drives[i].name +
                              "', which has no transmission: behind a rigid joint a link encoder "
                              "reads what the motor encoder reads");
    }
  }
  for (std::size_t i = 0; i < c.drives.size(); ++i) {
    if (!c.drives[i].link_encoder.enabled) continue;
    if (i >= flexible.size() || !flexible[i]) {
      throw base::ConfigError("hal.canopen.drives[" + std::to_string(i) +
                              "].link_encoder: set on joint '" + c.drives[i].name +
                              "', which has no transmission (joints[" + std::to_string(i) +
                              "].transmission): behind a rigid joint a link encoder reads what the "
                              "motor encoder reads");
    }
  }
}

}  // namespace trocar::canopen
