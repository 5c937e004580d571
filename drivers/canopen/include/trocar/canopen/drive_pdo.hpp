#pragma once
/// @file
/// The PDO layout trocar configures on every CiA 402 drive (by SDO at configure()), and its
/// codecs. One RPDO and two TPDOs per drive, all synchronous (transmission type 1), kept short
/// because bus time is the budget (see bus_load.hpp):
///   RPDO1 0x200+n, CST: controlword 0x6040 (u16), target torque 0x6071 (i16)          4 bytes
///   RPDO1 0x200+n, CSP: controlword 0x6040 (u16), target position 0x607A (i32)        6 bytes
///   TPDO1 0x180+n: statusword 0x6041 (u16), torque actual 0x6077 (i16),
///                  position actual 0x6064 (i32)                                        8 bytes
///   TPDO2 0x280+n: velocity actual 0x606C (i32)                                        4 bytes
///                  with a link-side encoder: + additional position actual 0x60E4:s (i32) 8 bytes
/// The drive's error code travels by EMCY (and 0x603F by SDO), not by PDO.

#include <cstdint>
#include <optional>

#include "trocar/canopen/cia402.hpp"
#include "trocar/canopen/codec.hpp"

namespace trocar::canopen {

struct DriveCommand {
  std::uint16_t controlword = 0;
  std::int16_t target_torque = 0;    ///< per mille of rated torque (0x6076); CST only.
  std::int32_t target_position = 0;  ///< counts; CSP only.
};
struct DriveFeedback1 {
  std::uint16_t statusword = 0;
  std::int16_t torque_actual = 0;    ///< per mille of rated torque.
  std::int32_t position_actual = 0;  ///< counts.
};
struct DriveFeedback2 {
  std::int32_t velocity_actual = 0;  ///< counts/s.
  std::int32_t link_position = 0;    ///< 0x60E4 counts (with a link-side encoder only).
};

/// The link-side encoder's PDO entry: 0x60E4 sub `subindex`, 32 bits.
[[nodiscard]] constexpr PdoEntry link_encoder_entry(std::uint8_t subindex) noexcept {
  return {od::kAdditionalPositionActual, subindex, 32};
}

[[nodiscard]] PdoMapping rpdo1_mapping(OperationMode mode) noexcept;
[[nodiscard]] PdoMapping tpdo1_mapping() noexcept;
/// `link_subindex`: 0 without a link-side encoder, else the 0x60E4 sub-index appended to TPDO2.
[[nodiscard]] PdoMapping tpdo2_mapping(std::uint8_t link_subindex = 0) noexcept;

[[nodiscard]] Frame encode_rpdo1(std::uint8_t node, OperationMode mode,
                                 const DriveCommand& command) noexcept;
[[nodiscard]] std::optional<DriveCommand> decode_rpdo1(const Frame& frame,
                                                       OperationMode mode) noexcept;
[[nodiscard]] Frame encode_tpdo1(std::uint8_t node, const DriveFeedback1& feedback) noexcept;
[[nodiscard]] std::optional<DriveFeedback1> decode_tpdo1(const Frame& frame) noexcept;
/// TPDO2 in the layout of tpdo2_mapping(link_subindex): the frame's length says which.
[[nodiscard]] Frame encode_tpdo2(std::uint8_t node, const DriveFeedback2& feedback,
                                 std::uint8_t link_subindex = 0) noexcept;
[[nodiscard]] std::optional<DriveFeedback2> decode_tpdo2(const Frame& frame,
                                                         std::uint8_t link_subindex = 0) noexcept;

}  // namespace trocar::canopen
