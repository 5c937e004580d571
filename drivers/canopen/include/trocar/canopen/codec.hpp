#pragma once
/// @file
/// CiA 301 frame codecs: NMT, SYNC, heartbeat, EMCY, expedited SDO and PDO mapping. Pure functions
/// on trocar::socketcan::Frame (no socket), all RT-safe (no allocation, no exception).

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>

#include "trocar/socketcan/frame.hpp"

namespace trocar::canopen {

using socketcan::Frame;

// --- Pre-defined connection set (CiA 301 §7.3.5): function code + node id ---
inline constexpr std::uint32_t kNmtCobId = 0x000;
inline constexpr std::uint32_t kSyncCobId = 0x080;
inline constexpr std::uint32_t kEmcyBase = 0x080;
inline constexpr std::uint32_t kTpdo1Base = 0x180;
inline constexpr std::uint32_t kRpdo1Base = 0x200;
inline constexpr std::uint32_t kTpdo2Base = 0x280;
inline constexpr std::uint32_t kRpdo2Base = 0x300;
inline constexpr std::uint32_t kSdoTxBase = 0x580;  ///< server → client (response).
inline constexpr std::uint32_t kSdoRxBase = 0x600;  ///< client → server (request).
inline constexpr std::uint32_t kHeartbeatBase = 0x700;
/// Bit 31 of a PDO COB-ID entry (0x1400/0x1800 sub 1): the PDO does not exist / is disabled.
inline constexpr std::uint32_t kPdoInvalid = 0x80000000U;

/// True for a valid CANopen node id (1..127).
[[nodiscard]] constexpr bool valid_node_id(unsigned node) noexcept {
  return node >= 1 && node <= 127;
}

// --- NMT ---
enum class NmtCommand : std::uint8_t {
  kStart = 0x01,
  kStop = 0x02,
  kEnterPreOperational = 0x80,
  kResetNode = 0x81,
  kResetCommunication = 0x82,
};
/// NMT node control; node 0 addresses every node.
[[nodiscard]] Frame encode_nmt(NmtCommand command, std::uint8_t node) noexcept;
struct NmtMessage {
  NmtCommand command;
  std::uint8_t node;
};
[[nodiscard]] std::optional<NmtMessage> decode_nmt(const Frame& frame) noexcept;

// --- SYNC ---
/// SYNC without counter (0 bytes) or with a counter 1..240 (1 byte) when counter != 0.
[[nodiscard]] Frame encode_sync(std::uint8_t counter = 0) noexcept;
[[nodiscard]] bool is_sync(const Frame& frame) noexcept;

// --- Heartbeat / NMT state ---
enum class NmtState : std::uint8_t {
  kBootUp = 0x00,
  kStopped = 0x04,
  kOperational = 0x05,
  kPreOperational = 0x7F,
};
[[nodiscard]] const char* to_string(NmtState state) noexcept;
[[nodiscard]] Frame encode_heartbeat(std::uint8_t node, NmtState state) noexcept;
struct Heartbeat {
  std::uint8_t node;
  NmtState state;
};
/// Decodes a heartbeat (0x700 + node, 1 byte, toggle bit ignored); nullopt for other frames or an
/// unknown state byte.
[[nodiscard]] std::optional<Heartbeat> decode_heartbeat(const Frame& frame) noexcept;

// --- EMCY ---
struct Emergency {
  std::uint16_t error_code = 0;     ///< CiA 301 / 402 error code; 0x0000: error reset / no error.
  std::uint8_t error_register = 0;  ///< object 0x1001.
  std::array<std::uint8_t, 5> vendor{};  ///< manufacturer-specific bytes.
};
[[nodiscard]] Frame encode_emcy(std::uint8_t node, const Emergency& emcy) noexcept;
/// Decodes an EMCY frame of any node (0x081..0x0FF, 8 bytes); *node receives the sender.
[[nodiscard]] std::optional<Emergency> decode_emcy(const Frame& frame, std::uint8_t* node) noexcept;
/// Text of the common CiA 301/402 error codes by class (e.g. 0x2310 "current, device output side").
[[nodiscard]] const char* emcy_text(std::uint16_t error_code) noexcept;

/// EMCY / fault codes the master reports for communication faults it detects itself.
inline constexpr std::uint16_t kEmcyHeartbeat = 0x8130;     ///< life guard / heartbeat error.
inline constexpr std::uint16_t kEmcyErrorPassive = 0x8120;  ///< CAN in error passive mode.
inline constexpr std::uint16_t kEmcyBusOff = 0x8140;        ///< recovered from bus off.
inline constexpr std::uint16_t kEmcyRpdoTimeout = 0x8250;   ///< (our RPDO = drive's TPDO) timeout.
/// A frame on a COB-ID only the master produces (SYNC, NMT, its RPDOs, its heartbeat) that the
/// master did not send: another master or SYNC producer on the bus. The code carries the COB-ID:
/// kEmcyForeignFrame | cob_id (0xF000..0xF7FF, manufacturer-specific range).
inline constexpr std::uint16_t kEmcyForeignFrame = 0xF000;
/// A drive's heartbeat reports an NMT state other than operational: kEmcyNmtState | state byte
/// (0xF800 boot-up: the node rebooted; 0xF804 stopped; 0xF87F pre-operational).
inline constexpr std::uint16_t kEmcyNmtState = 0xF800;
/// A drive sent more TPDOs than the master sent SYNCs (a second SYNC producer).
inline constexpr std::uint16_t kEmcyTpdoPerSync = 0xF900;
/// True for the foreign-frame codes; foreign_cob_id() is then the COB-ID.
[[nodiscard]] constexpr bool is_foreign_frame_code(std::uint16_t code) noexcept {
  return (code & 0xF800) == kEmcyForeignFrame;
}
[[nodiscard]] constexpr std::uint16_t foreign_cob_id(std::uint16_t code) noexcept {
  return code & 0x7FF;
}

// --- SDO (expedited only: objects of at most 4 bytes) ---
enum class SdoKind : std::uint8_t {
  kDownloadRequest,   ///< client: write index:sub = value.
  kDownloadResponse,  ///< server: write done.
  kUploadRequest,     ///< client: read index:sub.
  kUploadResponse,    ///< server: value (expedited).
  kAbort,             ///< either side: abort with a code.
  kUnsupported,       ///< segmented/block transfer or an unknown command specifier.
};
struct SdoMessage {
  SdoKind kind = SdoKind::kUnsupported;
  std::uint16_t index = 0;
  std::uint8_t subindex = 0;
  std::uint32_t value = 0;  ///< data (little endian, zero-extended) or the abort code.
  std::uint8_t size = 0;    ///< data bytes (1..4); 0 if not indicated.
};
/// Client request to write `size` (1..4) bytes of `value` to index:sub of `node`.
[[nodiscard]] Frame encode_sdo_download(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                                        std::uint32_t value, std::uint8_t size) noexcept;
[[nodiscard]] Frame encode_sdo_upload_request(std::uint8_t node, std::uint16_t index,
                                              std::uint8_t sub) noexcept;
/// Server responses (sent on 0x580 + node).
[[nodiscard]] Frame encode_sdo_download_response(std::uint8_t node, std::uint16_t index,
                                                 std::uint8_t sub) noexcept;
[[nodiscard]] Frame encode_sdo_upload_response(std::uint8_t node, std::uint16_t index,
                                               std::uint8_t sub, std::uint32_t value,
                                               std::uint8_t size) noexcept;
/// Abort; `to_server` selects the COB-ID (client → server 0x600+node, else 0x580+node).
[[nodiscard]] Frame encode_sdo_abort(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                                     std::uint32_t code, bool to_server) noexcept;
/// Decodes the 8 SDO bytes. `from_client` tells a request (0x600+n) from a response (0x580+n).
[[nodiscard]] SdoMessage decode_sdo(const Frame& frame, bool from_client) noexcept;
/// Text of a CiA 301 SDO abort code (Table 22), e.g. 0x06020000 "object does not exist in the
/// object dictionary"; "unknown abort code" otherwise.
[[nodiscard]] const char* sdo_abort_text(std::uint32_t code) noexcept;

namespace sdo_abort {
inline constexpr std::uint32_t kToggleBit = 0x05030000;
inline constexpr std::uint32_t kTimeout = 0x05040000;
inline constexpr std::uint32_t kInvalidCommand = 0x05040001;
inline constexpr std::uint32_t kUnsupportedAccess = 0x06010000;
inline constexpr std::uint32_t kWriteOnly = 0x06010001;
inline constexpr std::uint32_t kReadOnly = 0x06010002;
inline constexpr std::uint32_t kNoObject = 0x06020000;
inline constexpr std::uint32_t kNotMappable = 0x06040041;
inline constexpr std::uint32_t kPdoLengthExceeded = 0x06040042;
inline constexpr std::uint32_t kParameterIncompatible = 0x06040043;
inline constexpr std::uint32_t kLengthMismatch = 0x06070010;
inline constexpr std::uint32_t kNoSubindex = 0x06090011;
inline constexpr std::uint32_t kInvalidValue = 0x06090030;
inline constexpr std::uint32_t kValueTooHigh = 0x06090031;
inline constexpr std::uint32_t kValueTooLow = 0x06090032;
inline constexpr std::uint32_t kGeneral = 0x08000000;
inline constexpr std::uint32_t kDeviceState = 0x08000022;
}  // namespace sdo_abort

// --- PDO mapping (objects 0x1600.. / 0x1A00..) ---
/// One mapped object: the 32-bit mapping entry is index(16) | subindex(8) | length in bits(8).
struct PdoEntry {
  std::uint16_t index = 0;
  std::uint8_t subindex = 0;
  std::uint8_t bits = 0;
  friend constexpr bool operator==(const PdoEntry&, const PdoEntry&) = default;
};
[[nodiscard]] constexpr std::uint32_t encode_mapping_entry(PdoEntry e) noexcept {
  return (std::uint32_t{e.index} << 16) | (std::uint32_t{e.subindex} << 8) | e.bits;
}
[[nodiscard]] constexpr PdoEntry decode_mapping_entry(std::uint32_t raw) noexcept {
  return {static_cast<std::uint16_t>(raw >> 16), static_cast<std::uint8_t>(raw >> 8),
          static_cast<std::uint8_t>(raw)};
}

/// Dummy mapping (CiA 301 §7.4.7.1): an RPDO entry on a static data type's index reserves that
/// type's bits of the frame, which the device skips. trocar maps the unsigned ones.
inline constexpr std::uint16_t kDummyInteger8 = 0x0002;
inline constexpr std::uint16_t kDummyInteger16 = 0x0003;
inline constexpr std::uint16_t kDummyInteger32 = 0x0004;
inline constexpr std::uint16_t kDummyUnsigned8 = 0x0005;
inline constexpr std::uint16_t kDummyUnsigned16 = 0x0006;
inline constexpr std::uint16_t kDummyUnsigned32 = 0x0007;
/// True for an entry on a dummy object (0x0002..0x0007, sub 0).
[[nodiscard]] constexpr bool is_dummy_entry(PdoEntry e) noexcept {
  return e.index >= kDummyInteger8 && e.index <= kDummyUnsigned32 && e.subindex == 0;
}
/// The unsigned dummy entry of `bits` (8, 16 or 32).
[[nodiscard]] constexpr PdoEntry dummy_entry(std::uint8_t bits) noexcept {
  const std::uint16_t index = bits == 8    ? kDummyUnsigned8
                              : bits == 16 ? kDummyUnsigned16
                                           : kDummyUnsigned32;
  return {index, 0, bits};
}

/// A PDO layout of up to `MaxEntries` byte-aligned objects of 8, 16 or 32 bits, packed little
/// endian in mapping order (CiA 301 §7.4.7.1), at most `MaxBytes` long by default (8: a classic
/// CAN frame; 64: a CAN FD frame).
template <std::size_t MaxEntries, std::size_t MaxBytes>
class BasicPdoMapping {
 public:
  static constexpr std::size_t kMaxEntries = MaxEntries;
  static constexpr std::size_t kMaxBytes = MaxBytes;
  constexpr BasicPdoMapping() noexcept = default;
  /// Appends an entry; false (mapping unchanged) if bits is not 8/16/32 or the PDO would exceed
  /// `max_bytes` (8 classic, 64 FD).
  constexpr bool add(PdoEntry entry, std::size_t max_bytes = MaxBytes) noexcept {
    if (count_ == kMaxEntries) return false;
    if (entry.bits != 8 && entry.bits != 16 && entry.bits != 32) return false;
    if (size_bytes() + entry.bits / 8U > max_bytes) return false;
    entries_[count_++] = entry;
    return true;
  }
  constexpr void clear() noexcept { count_ = 0; }
  [[nodiscard]] constexpr std::size_t count() const noexcept { return count_; }
  [[nodiscard]] constexpr const PdoEntry& operator[](std::size_t i) const noexcept {
    return entries_[i];
  }
  [[nodiscard]] constexpr std::size_t size_bytes() const noexcept {
    std::size_t n = 0;
    for (std::size_t i = 0; i < count_; ++i) n += entries_[i].bits / 8U;
    return n;
  }
  /// Writes values[i] (raw, truncated to entry i's width) into out; false on size mismatch.
  constexpr bool pack(std::span<const std::uint32_t> values,
                      std::span<std::uint8_t> out) const noexcept {
    if (values.size() != count_ || out.size() < size_bytes()) return false;
    std::size_t at = 0;
    for (std::size_t i = 0; i < count_; ++i) {
      const std::size_t n = entries_[i].bits / 8U;
      for (std::size_t b = 0; b < n; ++b) {
        out[at + b] = static_cast<std::uint8_t>(values[i] >> (8 * b));
      }
      at += n;
    }
    return true;
  }
  /// Reads entry i into values[i] (zero-extended raw); false if `in` is shorter than the layout.
  constexpr bool unpack(std::span<const std::uint8_t> in,
                        std::span<std::uint32_t> values) const noexcept {
    if (values.size() < count_ || in.size() < size_bytes()) return false;
    std::size_t at = 0;
    for (std::size_t i = 0; i < count_; ++i) {
      const std::size_t n = entries_[i].bits / 8U;
      std::uint32_t v = 0;
      for (std::size_t b = 0; b < n; ++b) v |= std::uint32_t{in[at + b]} << (8 * b);
      values[i] = v;
      at += n;
    }
    return true;
  }

 private:
  std::array<PdoEntry, kMaxEntries> entries_{};
  std::size_t count_ = 0;
};

/// A classic CAN PDO: up to 8 entries in 8 bytes.
using PdoMapping = BasicPdoMapping<8, socketcan::kClassicMaxLength>;
/// A CAN FD PDO (CiA 1301): up to 64 entries in 64 bytes, e.g. a drive's slice of a shared
/// master RPDO behind the dummy entries that skip the other drives' slices.
using FdPdoMapping = BasicPdoMapping<64, socketcan::kFdMaxLength>;

/// Sign-extends the low `bits` of a raw PDO value.
[[nodiscard]] constexpr std::int32_t sign_extend(std::uint32_t raw, unsigned bits) noexcept {
  if (bits >= 32) return static_cast<std::int32_t>(raw);
  const std::uint32_t m = 1U << (bits - 1U);
  const std::uint32_t v = raw & ((1U << bits) - 1U);
  return static_cast<std::int32_t>(v ^ m) - static_cast<std::int32_t>(m);
}

}  // namespace trocar::canopen
