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
};

[[nodiscard]] PdoMapping rpdo1_mapping(OperationMode mode) noexcept;
[[nodiscard]] PdoMapping tpdo1_mapping() noexcept;
[[nodiscard]] PdoMapping tpdo2_mapping() noexcept;

[[nodiscard]] Frame encode_rpdo1(std::uint8_t node, OperationMode mode,
                                 const DriveCommand& command) noexcept;
[[nodiscard]] std::optional<DriveCommand> decode_rpdo1(const Frame& frame,
                                                       OperationMode mode) noexcept;
[[nodiscard]] Frame encode_tpdo1(std::uint8_t node, const DriveFeedback1& feedback) noexcept;
[[nodiscard]] std::optional<DriveFeedback1> decode_tpdo1(const Frame& frame) noexcept;
[[nodiscard]] Frame encode_tpdo2(std::uint8_t node, const DriveFeedback2& feedback) noexcept;
[[nodiscard]] std::optional<DriveFeedback2> decode_tpdo2(const Frame& frame) noexcept;

}  // namespace trocar::canopen
