#include "trocar/canopen/codec.hpp"

namespace trocar::canopen {

namespace {

void put_u16(Frame& f, std::size_t at, std::uint16_t v) noexcept {
  f.data[at] = static_cast<std::uint8_t>(v);
  f.data[at + 1] = static_cast<std::uint8_t>(v >> 8);
}
void put_u32(Frame& f, std::size_t at, std::uint32_t v) noexcept {
  for (std::size_t i = 0; i < 4; ++i) f.data[at + i] = static_cast<std::uint8_t>(v >> (8 * i));
}
std::uint16_t get_u16(const Frame& f, std::size_t at) noexcept {
  return static_cast<std::uint16_t>(f.data[at] | (f.data[at + 1] << 8));
}
std::uint32_t get_u32(const Frame& f, std::size_t at) noexcept {
  std::uint32_t v = 0;
  for (std::size_t i = 0; i < 4; ++i) v |= std::uint32_t{f.data[at + i]} << (8 * i);
  return v;
}
bool is_data(const Frame& f) noexcept { return !f.error && !f.extended && !f.remote; }

Frame sdo_frame(std::uint32_t cob, std::uint8_t command, std::uint16_t index,
                std::uint8_t sub) noexcept {
  Frame f;
  f.id = cob;
  f.length = 8;
  f.data[0] = command;
  put_u16(f, 1, index);
  f.data[3] = sub;
  return f;
}

std::uint32_t masked(std::uint32_t value, std::uint8_t size) noexcept {
  return size >= 4 ? value : value & ((1U << (8U * size)) - 1U);
}

}  // namespace

Frame encode_nmt(NmtCommand command, std::uint8_t node) noexcept {
  return Frame::classic(kNmtCobId, {static_cast<std::uint8_t>(command), node});
}

std::optional<NmtMessage> decode_nmt(const Frame& frame) noexcept {
  if (!is_data(frame) || frame.id != kNmtCobId || frame.length != 2) return std::nullopt;
  const auto c = static_cast<NmtCommand>(frame.data[0]);
  switch (c) {
    case NmtCommand::kStart:
    case NmtCommand::kStop:
    case NmtCommand::kEnterPreOperational:
    case NmtCommand::kResetNode:
    case NmtCommand::kResetCommunication:
      return NmtMessage{c, frame.data[1]};
  }
  return std::nullopt;
}

Frame encode_sync(std::uint8_t counter) noexcept {
  if (counter == 0) return Frame::classic(kSyncCobId, {});
  return Frame::classic(kSyncCobId, {counter});
}

bool is_sync(const Frame& frame) noexcept {
  return is_data(frame) && frame.id == kSyncCobId && frame.length <= 1;
}

const char* to_string(NmtState state) noexcept {
  switch (state) {
    case NmtState::kBootUp:
      return "boot-up";
    case NmtState::kStopped:
      return "stopped";
    case NmtState::kOperational:
      return "operational";
    case NmtState::kPreOperational:
      return "pre-operational";
  }
  return "invalid";
}

Frame encode_heartbeat(std::uint8_t node, NmtState state) noexcept {
  return Frame::classic(kHeartbeatBase + node, {static_cast<std::uint8_t>(state)});
}

std::optional<Heartbeat> decode_heartbeat(const Frame& frame) noexcept {
  if (!is_data(frame) || frame.length != 1) return std::nullopt;
  if (frame.id <= kHeartbeatBase || frame.id > kHeartbeatBase + 127) return std::nullopt;
  const auto state = static_cast<NmtState>(frame.data[0] & 0x7F);
  switch (state) {
    case NmtState::kBootUp:
    case NmtState::kStopped:
    case NmtState::kOperational:
    case NmtState::kPreOperational:
      return Heartbeat{static_cast<std::uint8_t>(frame.id - kHeartbeatBase), state};
  }
  return std::nullopt;
}

Frame encode_emcy(std::uint8_t node, const Emergency& emcy) noexcept {
  Frame f;
  f.id = kEmcyBase + node;
  f.length = 8;
  put_u16(f, 0, emcy.error_code);
  f.data[2] = emcy.error_register;
  for (std::size_t i = 0; i < emcy.vendor.size(); ++i) f.data[3 + i] = emcy.vendor[i];
  return f;
}

std::optional<Emergency> decode_emcy(const Frame& frame, std::uint8_t* node) noexcept {
  if (!is_data(frame) || frame.length != 8) return std::nullopt;
  if (frame.id <= kEmcyBase || frame.id > kEmcyBase + 127) return std::nullopt;
  Emergency e;
  e.error_code = get_u16(frame, 0);
  e.error_register = frame.data[2];
  for (std::size_t i = 0; i < e.vendor.size(); ++i) e.vendor[i] = frame.data[3 + i];
  if (node != nullptr) *node = static_cast<std::uint8_t>(frame.id - kEmcyBase);
  return e;
}

const char* emcy_text(std::uint16_t code) noexcept {
  if (is_foreign_frame_code(code)) {
    return "a frame on a COB-ID only the master produces, not sent by the master (another "
           "master or SYNC producer on the bus)";
  }
  switch (code) {
    case kEmcyNmtState | 0x00:
      return "node reports NMT state boot-up (it rebooted)";
    case kEmcyNmtState | 0x04:
      return "node reports NMT state stopped";
    case kEmcyNmtState | 0x7F:
      return "node reports NMT state pre-operational";
    case kEmcyTpdoPerSync:
      return "TPDOs more than once per SYNC (another SYNC producer on the bus)";
    case 0x0000:
      return "error reset or no error";
    case 0x1000:
      return "generic error";
    case 0x2310:
      return "continuous over-current, device output side";
    case 0x3210:
      return "DC link over-voltage";
    case 0x3220:
      return "DC link under-voltage";
    case 0x4310:
      return "drive temperature too high";
    case 0x5530:
      return "EEPROM error";
    case 0x7305:
      return "incremental sensor 1 fault";
    case 0x8110:
      return "CAN overrun (objects lost)";
    case 0x8120:
      return "CAN in error passive mode";
    case 0x8130:
      return "life guard error or heartbeat error";
    case 0x8140:
      return "recovered from bus off";
    case 0x8210:
      return "PDO not processed due to length error";
    case 0x8250:
      return "RPDO timeout";
    case 0x8611:
      return "following error";
    default:
      break;
  }
  switch (code & 0xF000) {
    case 0x1000:
      return "generic error";
    case 0x2000:
      return "current";
    case 0x3000:
      return "voltage";
    case 0x4000:
      return "temperature";
    case 0x5000:
      return "device hardware";
    case 0x6000:
      return "device software";
    case 0x7000:
      return "additional modules";
    case 0x8000:
      return "monitoring / communication";
    case 0x9000:
      return "external error";
    case 0xF000:
      return "additional functions";
    default:
      return "unknown error code";
  }
}

Frame encode_sdo_download(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                          std::uint32_t value, std::uint8_t size) noexcept {
  const std::uint8_t n = size < 1 ? 1 : (size > 4 ? 4 : size);
  // ccs = 1, e = 1 (expedited), s = 1 (size indicated), n = 4 - size (unused bytes).
  const auto command = static_cast<std::uint8_t>(0x23U | ((4U - n) << 2));
  Frame f = sdo_frame(kSdoRxBase + node, command, index, sub);
  put_u32(f, 4, masked(value, n));
  return f;
}

Frame encode_sdo_upload_request(std::uint8_t node, std::uint16_t index, std::uint8_t sub) noexcept {
  return sdo_frame(kSdoRxBase + node, 0x40, index, sub);
}

Frame encode_sdo_download_response(std::uint8_t node, std::uint16_t index,
                                   std::uint8_t sub) noexcept {
  return sdo_frame(kSdoTxBase + node, 0x60, index, sub);
}

Frame encode_sdo_upload_response(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                                 std::uint32_t value, std::uint8_t size) noexcept {
  const std::uint8_t n = size < 1 ? 1 : (size > 4 ? 4 : size);
  const auto command = static_cast<std::uint8_t>(0x43U | ((4U - n) << 2));
  Frame f = sdo_frame(kSdoTxBase + node, command, index, sub);
  put_u32(f, 4, masked(value, n));
  return f;
}

Frame encode_sdo_abort(std::uint8_t node, std::uint16_t index, std::uint8_t sub, std::uint32_t code,
                       bool to_server) noexcept {
  Frame f = sdo_frame((to_server ? kSdoRxBase : kSdoTxBase) + node, 0x80, index, sub);
  put_u32(f, 4, code);
  return f;
}

SdoMessage decode_sdo(const Frame& frame, bool from_client) noexcept {
  SdoMessage m;
  if (!is_data(frame) || frame.length != 8) return m;
  const std::uint8_t c = frame.data[0];
  m.index = get_u16(frame, 1);
  m.subindex = frame.data[3];
  const std::uint32_t raw = get_u32(frame, 4);
  const unsigned cs = c >> 5;
  if (cs == 4) {
    m.kind = SdoKind::kAbort;
    m.value = raw;
    return m;
  }
  const bool expedited = (c & 0x02) != 0;
  const bool size_indicated = (c & 0x01) != 0;
  const auto size = static_cast<std::uint8_t>(size_indicated ? 4U - ((c >> 2) & 0x03U) : 4U);
  if (from_client) {
    if (cs == 1 && expedited) {
      m.kind = SdoKind::kDownloadRequest;
      m.size = size_indicated ? size : 0;
      m.value = masked(raw, size);
    } else if (cs == 2) {
      m.kind = SdoKind::kUploadRequest;
    }
  } else {
    if (cs == 3) {
      m.kind = SdoKind::kDownloadResponse;
    } else if (cs == 2 && expedited) {
      m.kind = SdoKind::kUploadResponse;
      m.size = size_indicated ? size : 0;
      m.value = masked(raw, size);
    }
  }
  return m;
}

const char* sdo_abort_text(std::uint32_t code) noexcept {
  switch (code) {
    case 0x05030000:
      return "toggle bit not alternated";
    case 0x05040000:
      return "SDO protocol timed out";
    case 0x05040001:
      return "client/server command specifier not valid or unknown";
    case 0x05040002:
      return "invalid block size";
    case 0x05040003:
      return "invalid sequence number";
    case 0x05040004:
      return "CRC error";
    case 0x05040005:
      return "out of memory";
    case 0x06010000:
      return "unsupported access to an object";
    case 0x06010001:
      return "attempt to read a write only object";
    case 0x06010002:
      return "attempt to write a read only object";
    case 0x06020000:
      return "object does not exist in the object dictionary";
    case 0x06040041:
      return "object cannot be mapped to the PDO";
    case 0x06040042:
      return "the number and length of the objects to be mapped would exceed PDO length";
    case 0x06040043:
      return "general parameter incompatibility reason";
    case 0x06040047:
      return "general internal incompatibility in the device";
    case 0x06060000:
      return "access failed due to a hardware error";
    case 0x06070010:
      return "data type does not match, length of service parameter does not match";
    case 0x06070012:
      return "data type does not match, length of service parameter too high";
    case 0x06070013:
      return "data type does not match, length of service parameter too low";
    case 0x06090011:
      return "sub-index does not exist";
    case 0x06090030:
      return "invalid value for parameter";
    case 0x06090031:
      return "value of parameter written too high";
    case 0x06090032:
      return "value of parameter written too low";
    case 0x06090036:
      return "maximum value is less than minimum value";
    case 0x060A0023:
      return "resource not available: SDO connection";
    case 0x08000000:
      return "general error";
    case 0x08000020:
      return "data cannot be transferred or stored to the application";
    case 0x08000021:
      return "data cannot be transferred or stored to the application because of local control";
    case 0x08000022:
      return "data cannot be transferred or stored to the application because of the present "
             "device state";
    case 0x08000023:
      return "object dictionary dynamic generation fails or no object dictionary is present";
    case 0x08000024:
      return "no data available";
    default:
      return "unknown abort code";
  }
}

}  // namespace trocar::canopen
