// Fuzz target: every CAN frame decoder (CANopen NMT, SYNC, heartbeat, EMCY, SDO incl. abort and
// the segmented/block specifiers it must refuse, RPDO1/TPDO1/TPDO2, PDO mappings, CiA 402
// statusword/controlword) and SocketCAN error frames.
//
// Input: one frame per 80 bytes or less (id, length, flags, payload), then mapping entries.
//
// Invariants (abort on violation):
// 1. No decoder reads payload bytes beyond frame.length: decoding the same frame with the unused
//    bytes all 0x00 and all 0xFF gives identical results.
// 2. Round trip: whatever a decoder accepts re-encodes to the same frame (id, length and the
//    meaningful payload bits); decoders accept only their own COB-ID range and frame kind.
// 3. SDO: the kind follows the command specifier (abort for ccs/scs 4 from either side,
//    segmented or block transfers kUnsupported), sizes are 0 or 1..4 and values fit in them.
// 4. PDO mappings: add() refuses entries that are not 8/16/32 bits or overflow the PDO;
//    unpack(pack(v)) == v truncated to each entry's width; a short buffer is refused.
// 5. CiA 402: decode_statusword(state_bits(s)) == s for every state; a decoded statusword's
//    canonical bits decode to the same state.

#include <array>
#include <cstdint>
#include <string>

#include "fuzz_common.hpp"
#include "trocar/canopen/cia402.hpp"
#include "trocar/canopen/codec.hpp"
#include "trocar/canopen/drive_pdo.hpp"
#include "trocar/socketcan/frame.hpp"

namespace trocar::fuzz {
namespace {

using canopen::Frame;

Frame decode_frame(FuzzedDataProvider& in) {
  Frame f;
  const std::uint8_t flags = in.ConsumeIntegral<std::uint8_t>();
  f.extended = (flags & 0x01) != 0;
  f.remote = (flags & 0x02) != 0;
  f.fd = (flags & 0x04) != 0;
  f.bit_rate_switch = (flags & 0x08) != 0;
  f.error = (flags & 0x10) != 0;
  // Mostly CANopen's 11-bit range, sometimes anything.
  f.id = (flags & 0x20) ? in.ConsumeIntegral<std::uint32_t>()
                        : in.ConsumeIntegralInRange<std::uint32_t>(0, 0x7FF);
  f.length = (flags & 0x40) ? in.ConsumeIntegral<std::uint8_t>()
                            : in.ConsumeIntegralInRange<std::uint8_t>(0, 8);
  const std::size_t used = std::min<std::size_t>(f.length, f.data.size());
  for (std::size_t i = 0; i < used; ++i) f.data[i] = in.ConsumeIntegral<std::uint8_t>();
  return f;
}

Frame with_tail(const Frame& f, std::uint8_t fill) {
  Frame g = f;
  for (std::size_t i = std::min<std::size_t>(f.length, g.data.size()); i < g.data.size(); ++i) {
    g.data[i] = fill;
  }
  return g;
}

bool same_payload(const Frame& a, const Frame& b, std::size_t bytes) {
  for (std::size_t i = 0; i < bytes; ++i) {
    if (a.data[i] != b.data[i]) return false;
  }
  return true;
}

bool is_data(const Frame& f) { return !f.error && !f.extended && !f.remote; }

// ---- one frame through every decoder, with a given tail -------------------------------------

struct Decoded {
  std::optional<canopen::NmtMessage> nmt;
  bool sync = false;
  std::optional<canopen::Heartbeat> heartbeat;
  std::optional<canopen::Emergency> emcy;
  std::uint8_t emcy_node = 0;
  canopen::SdoMessage sdo_request;
  canopen::SdoMessage sdo_response;
  std::optional<canopen::DriveCommand> rpdo_cst;
  std::optional<canopen::DriveCommand> rpdo_csp;
  std::optional<canopen::DriveFeedback1> tpdo1;
  std::optional<canopen::DriveFeedback2> tpdo2;
};

Decoded decode_all(const Frame& f) {
  Decoded d;
  d.nmt = canopen::decode_nmt(f);
  d.sync = canopen::is_sync(f);
  d.heartbeat = canopen::decode_heartbeat(f);
  d.emcy = canopen::decode_emcy(f, &d.emcy_node);
  d.sdo_request = canopen::decode_sdo(f, true);
  d.sdo_response = canopen::decode_sdo(f, false);
  d.rpdo_cst = canopen::decode_rpdo1(f, canopen::OperationMode::kCyclicSynchronousTorque);
  d.rpdo_csp = canopen::decode_rpdo1(f, canopen::OperationMode::kCyclicSynchronousPosition);
  d.tpdo1 = canopen::decode_tpdo1(f);
  d.tpdo2 = canopen::decode_tpdo2(f);
  return d;
}

bool same_sdo(const canopen::SdoMessage& a, const canopen::SdoMessage& b) {
  return a.kind == b.kind && a.index == b.index && a.subindex == b.subindex && a.value == b.value &&
         a.size == b.size;
}

template <class T, class Eq>
bool same_opt(const std::optional<T>& a, const std::optional<T>& b, Eq eq) {
  if (a.has_value() != b.has_value()) return false;
  return !a.has_value() || eq(*a, *b);
}

bool same_decoded(const Decoded& a, const Decoded& b) {
  return same_opt(a.nmt, b.nmt,
                  [](auto& x, auto& y) { return x.command == y.command && x.node == y.node; }) &&
         a.sync == b.sync &&
         same_opt(a.heartbeat, b.heartbeat,
                  [](auto& x, auto& y) { return x.node == y.node && x.state == y.state; }) &&
         same_opt(a.emcy, b.emcy,
                  [](auto& x, auto& y) {
                    return x.error_code == y.error_code && x.error_register == y.error_register &&
                           x.vendor == y.vendor;
                  }) &&
         (!a.emcy || a.emcy_node == b.emcy_node) && same_sdo(a.sdo_request, b.sdo_request) &&
         same_sdo(a.sdo_response, b.sdo_response) &&
         same_opt(a.rpdo_cst, b.rpdo_cst,
                  [](auto& x, auto& y) {
                    return x.controlword == y.controlword && x.target_torque == y.target_torque &&
                           x.target_position == y.target_position;
                  }) &&
         same_opt(a.rpdo_csp, b.rpdo_csp,
                  [](auto& x, auto& y) {
                    return x.controlword == y.controlword && x.target_torque == y.target_torque &&
                           x.target_position == y.target_position;
                  }) &&
         same_opt(a.tpdo1, b.tpdo1,
                  [](auto& x, auto& y) {
                    return x.statusword == y.statusword && x.torque_actual == y.torque_actual &&
                           x.position_actual == y.position_actual;
                  }) &&
         same_opt(a.tpdo2, b.tpdo2,
                  [](auto& x, auto& y) { return x.velocity_actual == y.velocity_actual; });
}

void check_sdo(const Frame& f, const canopen::SdoMessage& m, bool from_client) {
  using canopen::SdoKind;
  const std::string side = from_client ? "request" : "response";
  if (!is_data(f) || f.length != 8) {
    TROCAR_FUZZ_CHECK(m.kind == SdoKind::kUnsupported, "SDO " + side + " from a non-SDO frame");
    return;
  }
  const unsigned cs = f.data[0] >> 5;
  if (cs == 4) {
    TROCAR_FUZZ_CHECK(m.kind == SdoKind::kAbort, "SDO abort not recognised");
    const Frame re = canopen::encode_sdo_abort(1, m.index, m.subindex, m.value, from_client);
    TROCAR_FUZZ_CHECK(same_sdo(canopen::decode_sdo(re, from_client), m),
                      "SDO abort does not round-trip");
    return;
  }
  TROCAR_FUZZ_CHECK(m.kind != SdoKind::kAbort, "SDO abort from cs " + std::to_string(cs));
  TROCAR_FUZZ_CHECK(m.size <= 4, "SDO size " + std::to_string(m.size));
  if (m.size > 0 && m.size < 4) {
    TROCAR_FUZZ_CHECK(m.value < (1U << (8U * m.size)), "SDO value wider than its size");
  }
  const bool expedited = (f.data[0] & 0x02) != 0;
  switch (m.kind) {
    case SdoKind::kDownloadRequest:
      TROCAR_FUZZ_CHECK(from_client && cs == 1 && expedited, "download request misread");
      if (m.size > 0) {
        const Frame re = canopen::encode_sdo_download(1, m.index, m.subindex, m.value, m.size);
        TROCAR_FUZZ_CHECK(same_sdo(canopen::decode_sdo(re, true), m),
                          "download request does not round-trip");
      }
      break;
    case SdoKind::kUploadRequest:
      TROCAR_FUZZ_CHECK(from_client && cs == 2, "upload request misread");
      break;
    case SdoKind::kDownloadResponse:
      TROCAR_FUZZ_CHECK(!from_client && cs == 3, "download response misread");
      break;
    case SdoKind::kUploadResponse:
      TROCAR_FUZZ_CHECK(!from_client && cs == 2 && expedited, "upload response misread");
      if (m.size > 0) {
        const Frame re =
            canopen::encode_sdo_upload_response(1, m.index, m.subindex, m.value, m.size);
        TROCAR_FUZZ_CHECK(same_sdo(canopen::decode_sdo(re, false), m),
                          "upload response does not round-trip");
      }
      break;
    case SdoKind::kUnsupported:
      // Segmented (e = 0) download/upload, block transfers (cs 5, 6) and unknown specifiers.
      TROCAR_FUZZ_CHECK(!((from_client && cs == 1 && expedited) || (from_client && cs == 2) ||
                          (!from_client && cs == 3) || (!from_client && cs == 2 && expedited)),
                        "a supported SDO " + side + " decoded as unsupported");
      break;
    case SdoKind::kAbort:
      break;
  }
}

void check_frame(const Frame& f0) {
  const Frame zeros = with_tail(f0, 0x00);
  const Frame ones = with_tail(f0, 0xFF);
  const Decoded d = decode_all(zeros);
  TROCAR_FUZZ_CHECK(
      same_decoded(d, decode_all(ones)),
      "a decoder reads payload bytes beyond frame.length " + std::to_string(f0.length));
  const Frame& f = zeros;
  const std::size_t len = std::min<std::size_t>(f.length, 8);

  if (d.nmt) {
    const Frame re = canopen::encode_nmt(d.nmt->command, d.nmt->node);
    TROCAR_FUZZ_CHECK(
        is_data(f) && re.id == f.id && re.length == f.length && same_payload(re, f, 2),
        "NMT does not re-encode");
  }
  if (d.sync) TROCAR_FUZZ_CHECK(is_data(f) && f.id == canopen::kSyncCobId && f.length <= 1, "SYNC");
  if (d.heartbeat) {
    const Frame re = canopen::encode_heartbeat(d.heartbeat->node, d.heartbeat->state);
    TROCAR_FUZZ_CHECK(canopen::valid_node_id(d.heartbeat->node) && is_data(f) && re.id == f.id &&
                          re.length == f.length && re.data[0] == (f.data[0] & 0x7F),
                      "heartbeat does not re-encode");
  }
  if (d.emcy) {
    const Frame re = canopen::encode_emcy(d.emcy_node, *d.emcy);
    TROCAR_FUZZ_CHECK(canopen::valid_node_id(d.emcy_node) && is_data(f) && re.id == f.id &&
                          re.length == f.length && same_payload(re, f, 8),
                      "EMCY does not re-encode");
    TROCAR_FUZZ_CHECK(canopen::emcy_text(d.emcy->error_code) != nullptr, "EMCY text");
  }
  check_sdo(f, d.sdo_request, true);
  check_sdo(f, d.sdo_response, false);
  if (d.sdo_request.kind == canopen::SdoKind::kAbort) {
    TROCAR_FUZZ_CHECK(canopen::sdo_abort_text(d.sdo_request.value) != nullptr, "abort text");
  }
  const auto node_of = [](const Frame& g, std::uint32_t base) {
    return static_cast<std::uint8_t>(g.id - base);
  };
  if (d.rpdo_cst) {
    const Frame re =
        canopen::encode_rpdo1(node_of(f, canopen::kRpdo1Base),
                              canopen::OperationMode::kCyclicSynchronousTorque, *d.rpdo_cst);
    TROCAR_FUZZ_CHECK(re.id == f.id && re.length == f.length && same_payload(re, f, len),
                      "RPDO1 (CST) does not re-encode");
  }
  if (d.rpdo_csp) {
    const Frame re =
        canopen::encode_rpdo1(node_of(f, canopen::kRpdo1Base),
                              canopen::OperationMode::kCyclicSynchronousPosition, *d.rpdo_csp);
    TROCAR_FUZZ_CHECK(re.id == f.id && re.length == f.length && same_payload(re, f, len),
                      "RPDO1 (CSP) does not re-encode");
  }
  if (d.tpdo1) {
    const Frame re = canopen::encode_tpdo1(node_of(f, canopen::kTpdo1Base), *d.tpdo1);
    TROCAR_FUZZ_CHECK(re.id == f.id && re.length == f.length && same_payload(re, f, len),
                      "TPDO1 does not re-encode");
    const canopen::State s = canopen::decode_statusword(d.tpdo1->statusword);
    if (s != canopen::State::kInvalid) {
      TROCAR_FUZZ_CHECK(canopen::decode_statusword(canopen::state_bits(s)) == s,
                        "statusword state does not round-trip");
    }
    static_cast<void>(canopen::to_drive_state(s));
  }
  if (d.tpdo2) {
    const Frame re = canopen::encode_tpdo2(node_of(f, canopen::kTpdo2Base), *d.tpdo2);
    TROCAR_FUZZ_CHECK(re.id == f.id && re.length == f.length && same_payload(re, f, len),
                      "TPDO2 does not re-encode");
  }
  // Error frames (SocketCAN): only frames flagged as errors decode to anything.
  const socketcan::ErrorFrameInfo e = socketcan::decode_error_frame(f);
  if (!f.error) {
    TROCAR_FUZZ_CHECK(e.classes == 0 && !e.bus_off && !e.error_passive && !e.error_warning &&
                          !e.controller_overflow && !e.lost_arbitration && !e.protocol_violation &&
                          !e.no_ack && !e.tx_timeout && !e.restarted,
                      "a data frame decoded as an error frame");
  } else {
    TROCAR_FUZZ_CHECK((e.classes & ~0x1FFFFFFFU) == 0, "error classes beyond CAN_ERR_MASK");
  }
  // Only one of the CANopen function codes can claim a frame (they partition the id space).
  const int claims = (d.nmt ? 1 : 0) + (d.sync ? 1 : 0) + (d.heartbeat ? 1 : 0) + (d.emcy ? 1 : 0) +
                     ((d.rpdo_cst || d.rpdo_csp) ? 1 : 0) + (d.tpdo1 ? 1 : 0) + (d.tpdo2 ? 1 : 0);
  TROCAR_FUZZ_CHECK(claims <= 1, "frame 0x" + std::to_string(f.id) + " claimed by " +
                                     std::to_string(claims) + " decoders");
}

void check_mapping(FuzzedDataProvider& in) {
  canopen::PdoMapping m;
  const std::size_t max_bytes = in.ConsumeBool() ? 8 : 64;
  const int entries = in.ConsumeIntegralInRange<int>(0, 12);
  for (int i = 0; i < entries; ++i) {
    const canopen::PdoEntry e = canopen::decode_mapping_entry(in.ConsumeIntegral<std::uint32_t>());
    TROCAR_FUZZ_CHECK(canopen::decode_mapping_entry(canopen::encode_mapping_entry(e)) == e,
                      "mapping entry does not round-trip");
    const std::size_t before = m.count();
    const std::size_t bytes_before = m.size_bytes();
    const bool ok = m.add(e, max_bytes);
    const bool valid_bits = e.bits == 8 || e.bits == 16 || e.bits == 32;
    const bool fits =
        before < canopen::PdoMapping::kMaxEntries && bytes_before + e.bits / 8U <= max_bytes;
    TROCAR_FUZZ_CHECK(ok == (valid_bits && fits),
                      "PdoMapping::add() accepted " + std::to_string(e.bits) + " bits wrongly");
    TROCAR_FUZZ_CHECK(m.count() == before + (ok ? 1 : 0), "add() changed a refused mapping");
  }
  std::array<std::uint32_t, canopen::PdoMapping::kMaxEntries> values{};
  for (std::size_t i = 0; i < m.count(); ++i) values[i] = in.ConsumeIntegral<std::uint32_t>();
  std::array<std::uint8_t, 64> buf{};
  const std::span<const std::uint32_t> v(values.data(), m.count());
  TROCAR_FUZZ_CHECK(m.pack(v, std::span<std::uint8_t>(buf.data(), m.size_bytes())),
                    "pack() refused a buffer of exactly size_bytes()");
  std::array<std::uint32_t, canopen::PdoMapping::kMaxEntries> back{};
  TROCAR_FUZZ_CHECK(m.unpack(std::span<const std::uint8_t>(buf.data(), m.size_bytes()),
                             std::span<std::uint32_t>(back.data(), m.count())),
                    "unpack() refused its own pack()");
  for (std::size_t i = 0; i < m.count(); ++i) {
    const unsigned bits = m[i].bits;
    const std::uint32_t mask = bits >= 32 ? 0xFFFFFFFFU : ((1U << bits) - 1U);
    TROCAR_FUZZ_CHECK(back[i] == (values[i] & mask), "unpack(pack(v)) != v");
    const std::int32_t se = canopen::sign_extend(back[i], bits);
    TROCAR_FUZZ_CHECK((static_cast<std::uint32_t>(se) & mask) == back[i], "sign_extend");
  }
  if (m.size_bytes() > 0) {
    TROCAR_FUZZ_CHECK(!m.unpack(std::span<const std::uint8_t>(buf.data(), m.size_bytes() - 1),
                                std::span<std::uint32_t>(back.data(), m.count())),
                      "unpack() accepted a short buffer");
  }
}

}  // namespace
}  // namespace trocar::fuzz

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace trocar::fuzz;
  FuzzedDataProvider in(data, size);
  int frames = 0;
  while (in.remaining_bytes() > 0 && frames++ < 32) {
    if (in.ConsumeIntegralInRange<int>(0, 7) == 0) {
      check_mapping(in);
    } else {
      check_frame(decode_frame(in));
    }
  }
  // Every statusword and controlword value (cheap: 2 × 65536 per input would be too slow, so
  // the ones this input names).
  const auto sw = in.ConsumeIntegral<std::uint16_t>();
  const trocar::canopen::State s = trocar::canopen::decode_statusword(sw);
  if (s != trocar::canopen::State::kInvalid) {
    TROCAR_FUZZ_CHECK(trocar::canopen::decode_statusword(trocar::canopen::state_bits(s)) == s,
                      "state_bits/decode_statusword disagree");
  }
  static_cast<void>(trocar::canopen::decode_controlword(in.ConsumeIntegral<std::uint16_t>()));
  return 0;
}
