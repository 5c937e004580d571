#include "trocar/canopen/fd_pdo.hpp"

#include <array>
#include <stdexcept>

namespace trocar::canopen {

namespace {

constexpr PdoEntry kControlwordEntry{od::kControlword, 0, 16};
constexpr PdoEntry kTargetTorqueEntry{od::kTargetTorque, 0, 16};
constexpr PdoEntry kTargetPositionEntry{od::kTargetPosition, 0, 32};

FdPdoMapping widen(const PdoMapping& m) {
  FdPdoMapping out;
  for (std::size_t i = 0; i < m.count(); ++i) static_cast<void>(out.add(m[i]));
  return out;
}

// Dummy entries over `bytes` bytes, the widest first: fewest entries, since drives bound the
// number of mapping entries more tightly than CiA 301's 64.
void add_dummies(FdPdoMapping& m, std::size_t bytes) {
  for (const std::uint8_t bits : {std::uint8_t{32}, std::uint8_t{16}, std::uint8_t{8}}) {
    while (bytes >= bits / 8U) {
      static_cast<void>(m.add(dummy_entry(bits)));
      bytes -= bits / 8U;
    }
  }
}

void add_slice(FdPdoMapping& m, OperationMode mode) {
  static_cast<void>(m.add(kControlwordEntry));
  static_cast<void>(m.add(mode == OperationMode::kCyclicSynchronousPosition ? kTargetPositionEntry
                                                                            : kTargetTorqueEntry));
}

void add_pdo_writes(std::vector<SdoWrite>& w, std::uint16_t comm, std::uint16_t map,
                    const PdoLayout& p) {
  // CiA 301 §7.4.8: invalidate the PDO, clear the mapping, write entries, set the count,
  // set synchronous transmission (type 1), re-validate.
  w.push_back({"PDO disable", comm, 1, p.cob_id | kPdoInvalid, 4});
  w.push_back({"PDO mapping clear", map, 0, 0, 1});
  for (std::size_t i = 0; i < p.mapping.count(); ++i) {
    w.push_back({"PDO mapping entry", map, static_cast<std::uint8_t>(i + 1),
                 encode_mapping_entry(p.mapping[i]), 4});
  }
  w.push_back({"PDO mapping count", map, 0, static_cast<std::uint32_t>(p.mapping.count()), 1});
  w.push_back({"PDO transmission type", comm, 2, 1, 1});
  w.push_back({"PDO enable", comm, 1, p.cob_id, 4});
}

bool plain_fd(const Frame& f) noexcept { return f.fd && !f.error && !f.remote && !f.extended; }

void put(Frame& f, std::size_t at, std::uint32_t v, std::size_t bytes) noexcept {
  for (std::size_t b = 0; b < bytes; ++b) f.data[at + b] = static_cast<std::uint8_t>(v >> (8 * b));
}

}  // namespace

std::size_t rpdo_slice_bytes(OperationMode mode) noexcept {
  return mode == OperationMode::kCyclicSynchronousPosition ? 6 : 4;
}

std::size_t master_rpdo_bytes(OperationMode mode, std::size_t drives) noexcept {
  return drives * rpdo_slice_bytes(mode);
}

BusPdoLayout pdo_layout(const CanBusConfig& bus, OperationMode mode, std::uint8_t master_node_id) {
  BusPdoLayout l;
  l.name = bus.name;
  l.fd = bus.fd;
  l.mode = mode;
  const std::size_t slice = rpdo_slice_bytes(mode);
  const std::size_t payload = master_rpdo_bytes(mode, bus.drives.size());
  if (bus.fd && payload > socketcan::kFdMaxLength) {
    throw std::invalid_argument("drives: " + std::to_string(bus.drives.size()) +
                                " drives need a master RPDO of " + std::to_string(payload) +
                                " bytes, more than a CAN FD frame's 64");
  }
  const std::size_t frame = bus.fd ? socketcan::fd_valid_length(payload) : 0;
  if (bus.fd && !bus.drives.empty()) {
    PdoLayout m{master_rpdo_cob_id(master_node_id), {}, true};
    for (std::size_t i = 0; i < bus.drives.size(); ++i) add_slice(m.mapping, mode);
    add_dummies(m.mapping, frame - payload);
    l.master_rpdos.push_back(m);
  }
  for (std::size_t i = 0; i < bus.drives.size(); ++i) {
    const DriveConfig& d = bus.drives[i];
    DrivePdos p;
    p.joint = d.name;
    p.node_id = d.node_id;
    p.link_subindex = d.link_encoder.enabled ? d.link_encoder.subindex : 0;
    if (bus.fd) {
      p.slice_offset = i * slice;
      p.rpdo = {master_rpdo_cob_id(master_node_id), {}, true};
      add_dummies(p.rpdo.mapping, p.slice_offset);
      add_slice(p.rpdo.mapping, mode);
      add_dummies(p.rpdo.mapping, frame - p.slice_offset - slice);
      p.tpdos.push_back({kTpdo1Base + d.node_id, fd_tpdo_mapping(p.link_subindex), true});
    } else {
      p.rpdo = {kRpdo1Base + d.node_id, widen(rpdo1_mapping(mode)), false};
      l.master_rpdos.push_back(p.rpdo);
      p.tpdos.push_back({kTpdo1Base + d.node_id, widen(tpdo1_mapping()), false});
      p.tpdos.push_back({kTpdo2Base + d.node_id, widen(tpdo2_mapping(p.link_subindex)), false});
    }
    l.drives.push_back(std::move(p));
  }
  for (const EncoderNodeConfig& e : bus.encoders) {
    EncoderPdos p;
    p.joint = e.joint;
    p.node_id = e.node_id;
    p.tpdo = {kTpdo1Base + e.node_id, {}, bus.fd};
    static_cast<void>(p.tpdo.mapping.add({od::kEncoderPositionValue, 0, 32}));
    l.encoders.push_back(std::move(p));
  }
  return l;
}

std::vector<SdoWrite> drive_pdo_writes(const BusPdoLayout& bus, std::size_t drive) {
  const DrivePdos& d = bus.drives.at(drive);
  std::vector<SdoWrite> w;
  add_pdo_writes(w, od::kRpdoCommunication, od::kRpdoMapping, d.rpdo);
  for (std::size_t i = 0; i < d.tpdos.size(); ++i) {
    add_pdo_writes(w, static_cast<std::uint16_t>(od::kTpdoCommunication + i),
                   static_cast<std::uint16_t>(od::kTpdoMapping + i), d.tpdos[i]);
  }
  if (bus.fd) {
    w.push_back(
        {"PDO disable", od::kTpdoCommunication + 1, 1, (kTpdo2Base + d.node_id) | kPdoInvalid, 4});
  }
  return w;
}

std::vector<SdoWrite> encoder_pdo_writes(const BusPdoLayout& bus, std::size_t encoder) {
  std::vector<SdoWrite> w;
  add_pdo_writes(w, od::kTpdoCommunication, od::kTpdoMapping, bus.encoders.at(encoder).tpdo);
  return w;
}

Frame encode_master_rpdo(std::uint32_t cob_id, OperationMode mode,
                         std::span<const DriveCommand> commands) noexcept {
  const bool csp = mode == OperationMode::kCyclicSynchronousPosition;
  const std::size_t slice = rpdo_slice_bytes(mode);
  Frame f;
  f.id = cob_id;
  f.fd = true;
  f.bit_rate_switch = true;
  std::size_t at = 0;
  for (const DriveCommand& c : commands) {
    if (at + slice > socketcan::kFdMaxLength) break;
    put(f, at, c.controlword, 2);
    if (csp) {
      put(f, at + 2, static_cast<std::uint32_t>(c.target_position), 4);
    } else {
      put(f, at + 2, static_cast<std::uint16_t>(c.target_torque), 2);
    }
    at += slice;
  }
  f.length = socketcan::fd_valid_length(at);  // the padding bytes stay 0
  return f;
}

std::optional<DriveCommand> decode_rpdo_slice(const Frame& f,
                                              const FdPdoMapping& mapping) noexcept {
  if (!plain_fd(f) || f.length != mapping.size_bytes()) return std::nullopt;
  std::array<std::uint32_t, FdPdoMapping::kMaxEntries> v{};
  if (!mapping.unpack(std::span<const std::uint8_t>(f.data.data(), f.length), v)) {
    return std::nullopt;
  }
  DriveCommand c;
  bool has_controlword = false;
  for (std::size_t i = 0; i < mapping.count(); ++i) {
    const PdoEntry e = mapping[i];
    if (e == kControlwordEntry) {
      c.controlword = static_cast<std::uint16_t>(v[i]);
      has_controlword = true;
    } else if (e == kTargetTorqueEntry) {
      c.target_torque = static_cast<std::int16_t>(sign_extend(v[i], 16));
    } else if (e == kTargetPositionEntry) {
      c.target_position = sign_extend(v[i], 32);
    }
  }
  if (!has_controlword) return std::nullopt;
  return c;
}

FdPdoMapping fd_tpdo_mapping(std::uint8_t link_subindex) noexcept {
  FdPdoMapping m;
  for (const PdoEntry e :
       {PdoEntry{od::kStatusword, 0, 16}, PdoEntry{od::kTorqueActual, 0, 16},
        PdoEntry{od::kPositionActual, 0, 32}, PdoEntry{od::kVelocityActual, 0, 32}}) {
    static_cast<void>(m.add(e));
  }
  if (link_subindex != 0) static_cast<void>(m.add(link_encoder_entry(link_subindex)));
  return m;
}

Frame encode_fd_tpdo(std::uint8_t node, const FdDriveFeedback& s,
                     std::uint8_t link_subindex) noexcept {
  const FdPdoMapping m = fd_tpdo_mapping(link_subindex);
  const std::array<std::uint32_t, 5> v = {s.statusword, static_cast<std::uint16_t>(s.torque_actual),
                                          static_cast<std::uint32_t>(s.position_actual),
                                          static_cast<std::uint32_t>(s.velocity_actual),
                                          static_cast<std::uint32_t>(s.link_position)};
  Frame f;
  f.id = kTpdo1Base + node;
  f.fd = true;
  f.bit_rate_switch = true;
  f.length = static_cast<std::uint8_t>(m.size_bytes());
  static_cast<void>(m.pack(std::span<const std::uint32_t>(v.data(), m.count()),
                           std::span<std::uint8_t>(f.data.data(), f.length)));
  return f;
}

std::optional<FdDriveFeedback> decode_fd_tpdo(const Frame& f, std::uint8_t link_subindex) noexcept {
  const FdPdoMapping m = fd_tpdo_mapping(link_subindex);
  std::array<std::uint32_t, 5> v{};
  if (!plain_fd(f) || f.id <= kTpdo1Base || f.id > kTpdo1Base + 127 || f.length != m.size_bytes() ||
      !m.unpack(std::span<const std::uint8_t>(f.data.data(), f.length), v)) {
    return std::nullopt;
  }
  return FdDriveFeedback{static_cast<std::uint16_t>(v[0]),
                         static_cast<std::int16_t>(sign_extend(v[1], 16)), sign_extend(v[2], 32),
                         sign_extend(v[3], 32), sign_extend(v[4], 32)};
}

Frame encode_encoder_tpdo(std::uint8_t node, std::uint32_t position, bool fd) noexcept {
  Frame f;
  f.id = kTpdo1Base + node;
  f.fd = fd;
  f.bit_rate_switch = fd;
  f.length = 4;
  put(f, 0, position, 4);
  return f;
}

std::optional<std::uint32_t> decode_encoder_tpdo(const Frame& f, bool fd) noexcept {
  if (f.fd != fd || f.error || f.remote || f.extended || f.id <= kTpdo1Base ||
      f.id > kTpdo1Base + 127 || f.length != 4) {
    return std::nullopt;
  }
  return std::uint32_t{f.data[0]} | (std::uint32_t{f.data[1]} << 8) |
         (std::uint32_t{f.data[2]} << 16) | (std::uint32_t{f.data[3]} << 24);
}

}  // namespace trocar::canopen
