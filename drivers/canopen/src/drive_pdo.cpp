#include "trocar/canopen/drive_pdo.hpp"

#include <array>

namespace trocar::canopen {

namespace {

PdoMapping make(std::initializer_list<PdoEntry> entries) noexcept {
  PdoMapping m;
  for (const PdoEntry& e : entries) static_cast<void>(m.add(e));
  return m;
}

Frame pack(std::uint32_t cob, const PdoMapping& mapping,
           std::span<const std::uint32_t> v) noexcept {
  Frame f;
  f.id = cob;
  f.length = static_cast<std::uint8_t>(mapping.size_bytes());
  static_cast<void>(mapping.pack(v, std::span<std::uint8_t>(f.data.data(), f.length)));
  return f;
}

bool unpack(const Frame& f, const PdoMapping& mapping, std::span<std::uint32_t> v) noexcept {
  if (f.error || f.remote || f.extended || f.length != mapping.size_bytes()) return false;
  return mapping.unpack(std::span<const std::uint8_t>(f.data.data(), f.length), v);
}

}  // namespace

PdoMapping rpdo1_mapping(OperationMode mode) noexcept {
  if (mode == OperationMode::kCyclicSynchronousPosition) {
    return make({{od::kControlword, 0, 16}, {od::kTargetPosition, 0, 32}});
  }
  return make({{od::kControlword, 0, 16}, {od::kTargetTorque, 0, 16}});
}
PdoMapping tpdo1_mapping() noexcept {
  return make({{od::kStatusword, 0, 16}, {od::kTorqueActual, 0, 16}, {od::kPositionActual, 0, 32}});
}
PdoMapping tpdo2_mapping(std::uint8_t link_subindex) noexcept {
  PdoMapping m = make({{od::kVelocityActual, 0, 32}});
  if (link_subindex != 0) static_cast<void>(m.add(link_encoder_entry(link_subindex)));
  return m;
}

Frame encode_rpdo1(std::uint8_t node, OperationMode mode, const DriveCommand& c) noexcept {
  const bool csp = mode == OperationMode::kCyclicSynchronousPosition;
  const std::array<std::uint32_t, 2> v = {
      c.controlword, csp ? static_cast<std::uint32_t>(c.target_position)
                         : static_cast<std::uint32_t>(static_cast<std::uint16_t>(c.target_torque))};
  return pack(kRpdo1Base + node, rpdo1_mapping(mode), v);
}

std::optional<DriveCommand> decode_rpdo1(const Frame& f, OperationMode mode) noexcept {
  std::array<std::uint32_t, 2> v{};
  if (f.id <= kRpdo1Base || f.id > kRpdo1Base + 127 || !unpack(f, rpdo1_mapping(mode), v)) {
    return std::nullopt;
  }
  DriveCommand c;
  c.controlword = static_cast<std::uint16_t>(v[0]);
  if (mode == OperationMode::kCyclicSynchronousPosition) {
    c.target_position = sign_extend(v[1], 32);
  } else {
    c.target_torque = static_cast<std::int16_t>(sign_extend(v[1], 16));
  }
  return c;
}

Frame encode_tpdo1(std::uint8_t node, const DriveFeedback1& s) noexcept {
  const std::array<std::uint32_t, 3> v = {s.statusword, static_cast<std::uint16_t>(s.torque_actual),
                                          static_cast<std::uint32_t>(s.position_actual)};
  return pack(kTpdo1Base + node, tpdo1_mapping(), v);
}

std::optional<DriveFeedback1> decode_tpdo1(const Frame& f) noexcept {
  std::array<std::uint32_t, 3> v{};
  if (f.id <= kTpdo1Base || f.id > kTpdo1Base + 127 || !unpack(f, tpdo1_mapping(), v))
    return std::nullopt;
  return DriveFeedback1{static_cast<std::uint16_t>(v[0]),
                        static_cast<std::int16_t>(sign_extend(v[1], 16)), sign_extend(v[2], 32)};
}

Frame encode_tpdo2(std::uint8_t node, const DriveFeedback2& s,
                   std::uint8_t link_subindex) noexcept {
  const PdoMapping mapping = tpdo2_mapping(link_subindex);
  const std::array<std::uint32_t, 2> v = {static_cast<std::uint32_t>(s.velocity_actual),
                                          static_cast<std::uint32_t>(s.link_position)};
  return pack(kTpdo2Base + node, mapping,
              std::span<const std::uint32_t>(v.data(), mapping.count()));
}

std::optional<DriveFeedback2> decode_tpdo2(const Frame& f, std::uint8_t link_subindex) noexcept {
  const PdoMapping mapping = tpdo2_mapping(link_subindex);
  std::array<std::uint32_t, 2> v{};
  if (f.id <= kTpdo2Base || f.id > kTpdo2Base + 127 ||
      !unpack(f, mapping, std::span<std::uint32_t>(v.data(), mapping.count()))) {
    return std::nullopt;
  }
  return DriveFeedback2{sign_extend(v[0], 32), sign_extend(v[1], 32)};
}

}  // namespace trocar::canopen
