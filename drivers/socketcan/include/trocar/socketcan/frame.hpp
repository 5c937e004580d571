#pragma once
/// @file
/// A CAN frame as the rest of trocar sees it (classic CAN or CAN FD), independent of the kernel
/// structures so that frame codecs can be unit-tested without a socket; and the decoded content
/// of a SocketCAN error frame (linux/can/error.h).

#include <array>
#include <cstddef>
#include <cstdint>
#include <initializer_list>

namespace trocar::socketcan {

inline constexpr std::size_t kClassicMaxLength = 8;
inline constexpr std::size_t kFdMaxLength = 64;

/// One CAN frame. Plain data, trivially copyable, 88 bytes: fine to keep in preallocated rings.
struct Frame {
  std::uint32_t id = 0;          ///< 11-bit (standard) or 29-bit (extended) identifier.
  std::uint8_t length = 0;       ///< payload bytes (0..8 classic, 0..64 FD with the DLC steps).
  bool extended = false;         ///< 29-bit identifier.
  bool remote = false;           ///< remote transmission request (classic only).
  bool fd = false;               ///< CAN FD frame.
  bool bit_rate_switch = false;  ///< CAN FD: data phase at the higher bit rate.
  bool error = false;            ///< error frame: `id` holds the CAN_ERR_* class bits.
  /// Received: this socket sent it (CAN_RAW_RECV_OWN_MSGS echo, MSG_CONFIRM), not another node.
  bool own = false;
  std::array<std::uint8_t, kFdMaxLength> data{};
  std::int64_t timestamp_ns = 0;  ///< kernel receive time (CLOCK_REALTIME) [ns], 0 if unknown.

  /// A classic data frame with a standard identifier and the given payload (at most 8 bytes;
  /// extra bytes are ignored).
  static Frame classic(std::uint32_t id, std::initializer_list<std::uint8_t> bytes) noexcept;
};

/// Rounds a payload length up to the next valid CAN FD length (0..8, 12, 16, 20, 24, 32, 48, 64);
/// returns 0 for lengths above 64.
[[nodiscard]] std::uint8_t fd_valid_length(std::size_t length) noexcept;

/// Bus conditions reported by an error frame (CAN_RAW_ERR_FILTER).
struct ErrorFrameInfo {
  std::uint32_t classes = 0;              ///< raw CAN_ERR_* class bits of the identifier.
  bool bus_off = false;                   ///< CAN_ERR_BUSOFF.
  bool error_passive = false;             ///< controller problem: rx or tx error passive.
  bool error_warning = false;             ///< controller problem: rx or tx error warning.
  bool controller_overflow = false;       ///< controller problem: rx or tx buffer overflow.
  bool lost_arbitration = false;          ///< CAN_ERR_LOSTARB.
  std::uint8_t lost_arbitration_bit = 0;  ///< bit number where arbitration was lost (0: unknown).
  bool protocol_violation = false;        ///< CAN_ERR_PROT.
  bool no_ack = false;                    ///< CAN_ERR_ACK.
  bool tx_timeout = false;                ///< CAN_ERR_TX_TIMEOUT.
  bool restarted = false;                 ///< CAN_ERR_RESTARTED: controller left bus-off.
  std::uint8_t tx_error_count = 0;        ///< data[6] when CAN_ERR_CNT is set.
  std::uint8_t rx_error_count = 0;        ///< data[7] when CAN_ERR_CNT is set.
};

/// Decodes an error frame (frame.error must be set; other frames decode to all-false). RT-safe.
[[nodiscard]] ErrorFrameInfo decode_error_frame(const Frame& frame) noexcept;

}  // namespace trocar::socketcan
