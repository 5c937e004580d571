#include "trocar/socketcan/frame.hpp"

#include <linux/can.h>
#include <linux/can/error.h>

#include <algorithm>

namespace trocar::socketcan {

Frame Frame::classic(std::uint32_t id, std::initializer_list<std::uint8_t> bytes) noexcept {
  Frame frame;
  frame.id = id;
  const std::size_t n = std::min(bytes.size(), kClassicMaxLength);
  std::copy_n(bytes.begin(), n, frame.data.begin());
  frame.length = static_cast<std::uint8_t>(n);
  return frame;
}

std::uint8_t fd_valid_length(std::size_t length) noexcept {
  constexpr std::array<std::uint8_t, 8> kSteps = {8, 12, 16, 20, 24, 32, 48, 64};
  if (length <= 8) return static_cast<std::uint8_t>(length);
  for (const std::uint8_t step : kSteps) {
    if (length <= step) return step;
  }
  return 0;
}

ErrorFrameInfo decode_error_frame(const Frame& frame) noexcept {
  ErrorFrameInfo info;
  if (!frame.error) return info;
  const std::uint32_t c = frame.id & CAN_ERR_MASK;
  info.classes = c;
  info.bus_off = (c & CAN_ERR_BUSOFF) != 0;
  info.tx_timeout = (c & CAN_ERR_TX_TIMEOUT) != 0;
  info.no_ack = (c & CAN_ERR_ACK) != 0;
  info.protocol_violation = (c & CAN_ERR_PROT) != 0;
  info.restarted = (c & CAN_ERR_RESTARTED) != 0;
  if ((c & CAN_ERR_LOSTARB) != 0) {
    info.lost_arbitration = true;
    info.lost_arbitration_bit = frame.data[0];
  }
  if ((c & CAN_ERR_CRTL) != 0) {
    const std::uint8_t d1 = frame.data[1];
    info.error_passive = (d1 & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE)) != 0;
    info.error_warning = (d1 & (CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING)) != 0;
    info.controller_overflow = (d1 & (CAN_ERR_CRTL_RX_OVERFLOW | CAN_ERR_CRTL_TX_OVERFLOW)) != 0;
  }
  if ((c & CAN_ERR_CNT) != 0) {
    info.tx_error_count = frame.data[6];
    info.rx_error_count = frame.data[7];
  }
  return info;
}

}  // namespace trocar::socketcan
