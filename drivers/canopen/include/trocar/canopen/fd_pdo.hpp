#pragma once
/// @file
/// The PDO layout of one bus of the multi-bus configuration (bus_layout.hpp), the mapping objects
/// each node is given by SDO, and the codecs of the CAN FD PDOs.
///
/// Classic bus: the per-drive layout of drive_pdo.hpp (RPDO1, TPDO1, TPDO2 per drive).
/// CAN FD bus (FD frames with bit rate switch):
///   master RPDO 0x200 + master node id: every drive's command in one frame, drive i's slice at
///     byte offset i · slice, a slice being controlword 0x6040 (u16) + target torque 0x6071 (i16)
///     in CST (4 bytes) or + target position 0x607A (i32) in CSP (6 bytes); zero padding up to
///     the next valid FD length. Each drive's RPDO1 listens on that COB-ID and maps the whole
///     frame: unsigned dummy entries (CiA 301 0x0005..0x0007) over the other slices and the
///     padding, its own slice's objects at its offset, so a drive never sees a PDO longer or
///     shorter than its mapping.
///   drive TPDO1 0x180 + n: statusword 0x6041 (u16), torque actual 0x6077 (i16), position actual
///     0x6064 (i32), velocity actual 0x606C (i32)                                        12 bytes
///     with a link-side encoder: + additional position actual 0x60E4:s (i32)             16 bytes
///     (both valid FD lengths: no padding); the classic layout's TPDO2 is disabled.
/// Either bus: a CiA 406 encoder node's TPDO1 0x180 + n carries its position value 0x6004 (u32),
///   4 bytes (an FD frame on an FD bus).
/// Every PDO is synchronous (transmission type 1). NMT, SYNC, heartbeat, EMCY and SDO stay
/// classic frames on both kinds of bus.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "trocar/canopen/canopen_bus.hpp"
#include "trocar/canopen/codec.hpp"
#include "trocar/canopen/drive_pdo.hpp"

namespace trocar::canopen {

namespace od {
/// CiA 406 encoder: position value (UNSIGNED32, counts), TPDO-mappable.
inline constexpr std::uint16_t kEncoderPositionValue = 0x6004;
/// CiA 406 (encoders) in the low 16 bits of 0x1000 device type.
inline constexpr std::uint32_t kDeviceProfile406 = 406;
}  // namespace od

/// COB-ID of an FD bus's master RPDO: 0x200 + the master's node id, which no node has (validate
/// and validate_layout refuse it), so no drive's pre-defined RPDO1 COB-ID collides with it.
[[nodiscard]] constexpr std::uint32_t master_rpdo_cob_id(std::uint8_t master_node_id) noexcept {
  return kRpdo1Base + master_node_id;
}

/// Bytes of one drive's slice of the master RPDO: 4 in CST, 6 in CSP.
[[nodiscard]] std::size_t rpdo_slice_bytes(OperationMode mode) noexcept;
/// Bytes of the master RPDO's payload for `drives` drives, before padding to a valid FD length.
[[nodiscard]] std::size_t master_rpdo_bytes(OperationMode mode, std::size_t drives) noexcept;

/// One PDO as one node sees it: its COB-ID and its mapping (dummy entries included); the frame
/// on the wire is mapping.size_bytes() long.
struct PdoLayout {
  std::uint32_t cob_id = 0;
  FdPdoMapping mapping;
  bool fd = false;  ///< sent as a CAN FD frame with bit rate switch.
};

/// The PDOs of one drive.
struct DrivePdos {
  std::string joint;
  std::uint8_t node_id = 0;
  std::uint8_t link_subindex = 0;  ///< 0x60E4 sub in its TPDO; 0: no link encoder.
  /// Its RPDO1: on an FD bus its view of the master RPDO (dummies around its slice), on a classic
  /// bus its own RPDO1 (0x200 + node id).
  PdoLayout rpdo;
  std::size_t slice_offset = 0;  ///< FD: byte offset of its slice in the master RPDO; else 0.
  std::vector<PdoLayout> tpdos;  ///< TPDO1 (+ TPDO2 on a classic bus), in PDO-number order.
};

/// The PDO of one encoder node.
struct EncoderPdos {
  std::string joint;
  std::uint8_t node_id = 0;
  PdoLayout tpdo;  ///< TPDO1, 0x6004.
};

/// The PDO layout of one bus.
struct BusPdoLayout {
  std::string name;
  bool fd = false;
  OperationMode mode = OperationMode::kCyclicSynchronousTorque;
  /// The frames the master sends each cycle besides SYNC: on an FD bus the one master RPDO (its
  /// mapping is every slice in drive order, then a dummy over the padding), on a classic bus each
  /// drive's RPDO1.
  std::vector<PdoLayout> master_rpdos;
  std::vector<DrivePdos> drives;
  std::vector<EncoderPdos> encoders;
};

/// The layout of `bus` in `mode` with the master's node id (non-RT: allocates).
/// @throws std::invalid_argument naming "drives" if the master RPDO would exceed 64 bytes (the
/// layout's validation refuses that first, with the config's key path).
[[nodiscard]] BusPdoLayout pdo_layout(const CanBusConfig& bus, OperationMode mode,
                                      std::uint8_t master_node_id);

// --- SDO configuration of the layout ---

/// One expedited SDO write of a node's PDO configuration.
struct SdoWrite {
  const char* step = "";
  std::uint16_t index = 0;
  std::uint8_t subindex = 0;
  std::uint32_t value = 0;
  std::uint8_t size = 0;  ///< bytes (1, 2 or 4).
  /// The same transfer (object, value, size); `step` is only its label.
  friend bool operator==(const SdoWrite& a, const SdoWrite& b) noexcept {
    return a.index == b.index && a.subindex == b.subindex && a.value == b.value && a.size == b.size;
  }
};

/// The writes that give drive `drive` of `bus` its PDOs, in CiA 301 §7.4.8 order per PDO
/// (disable, clear the mapping, the entries, the count, transmission type 1, enable): RPDO1
/// (0x1400 / 0x1600), TPDO1 (0x1800 / 0x1A00), and TPDO2 (0x1801 / 0x1A01) on a classic bus; on
/// an FD bus TPDO2 is only disabled (0x1801 sub 1 = 0x280 + n | 0x80000000), since the drive may
/// still have it from the classic layout.
[[nodiscard]] std::vector<SdoWrite> drive_pdo_writes(const BusPdoLayout& bus, std::size_t drive);
/// The writes that give encoder `encoder` of `bus` its TPDO1 (0x1800 / 0x1A00).
[[nodiscard]] std::vector<SdoWrite> encoder_pdo_writes(const BusPdoLayout& bus,
                                                       std::size_t encoder);

// --- Codecs (RT-safe: no allocation, no exception) ---

/// Every drive's feedback in one FD TPDO.
struct FdDriveFeedback {
  std::uint16_t statusword = 0;
  std::int16_t torque_actual = 0;    ///< per mille of rated torque.
  std::int32_t position_actual = 0;  ///< counts.
  std::int32_t velocity_actual = 0;  ///< 0x606C units.
  std::int32_t link_position = 0;    ///< 0x60E4 counts (with a link-side encoder only).
};

/// The master RPDO of an FD bus: commands[i] in drive i's slice, zero padding up to the next
/// valid FD length; an FD frame with bit rate switch on `cob_id`. At most 64 bytes of slices
/// (more commands than fit are left out: the layout's validation refuses such a bus).
[[nodiscard]] Frame encode_master_rpdo(std::uint32_t cob_id, OperationMode mode,
                                       std::span<const DriveCommand> commands) noexcept;
/// What a drive whose RPDO1 mapping is `mapping` takes from `frame`: its objects (controlword,
/// target torque, target position) at their places, dummies skipped. nullopt unless the frame is
/// an FD data frame exactly as long as the mapping.
[[nodiscard]] std::optional<DriveCommand> decode_rpdo_slice(const Frame& frame,
                                                            const FdPdoMapping& mapping) noexcept;

/// The FD TPDO1 mapping: statusword, torque, position, velocity, and 0x60E4 `link_subindex`
/// where it is non-zero.
[[nodiscard]] FdPdoMapping fd_tpdo_mapping(std::uint8_t link_subindex = 0) noexcept;
[[nodiscard]] Frame encode_fd_tpdo(std::uint8_t node, const FdDriveFeedback& feedback,
                                   std::uint8_t link_subindex = 0) noexcept;
/// nullopt unless the frame is an FD TPDO1 (0x181..0x1FF) of the length of
/// fd_tpdo_mapping(link_subindex).
[[nodiscard]] std::optional<FdDriveFeedback> decode_fd_tpdo(
    const Frame& frame, std::uint8_t link_subindex = 0) noexcept;

/// A CiA 406 encoder's TPDO1: 0x6004, 4 bytes, as an FD frame (with bit rate switch) if `fd`.
[[nodiscard]] Frame encode_encoder_tpdo(std::uint8_t node, std::uint32_t position,
                                        bool fd) noexcept;
/// nullopt unless the frame is a 4-byte TPDO1 (0x181..0x1FF) in the format `fd` says.
[[nodiscard]] std::optional<std::uint32_t> decode_encoder_tpdo(const Frame& frame,
                                                               bool fd) noexcept;

}  // namespace trocar::canopen
