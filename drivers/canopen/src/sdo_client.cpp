#include "trocar/canopen/sdo_client.hpp"

#include <cstdio>

namespace trocar::canopen {

namespace {
std::string hex(std::uint32_t v, int width) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%0*x", width, v);
  return buf;
}
}  // namespace

std::string object_name(std::uint16_t index, std::uint8_t sub) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%04X:%02X", index, sub);
  return buf;
}

void SdoClient::download(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                         std::uint32_t value, std::uint8_t size) {
  const std::string what =
      "node " + std::to_string(node) + ": write " + object_name(index, sub) + " = " + hex(value, 1);
  const SdoMessage m = transfer(node, encode_sdo_download(node, index, sub, value, size), what);
  if (m.kind != SdoKind::kDownloadResponse) {
    throw SdoError(what + ": unexpected SDO response", node, index, sub,
                   sdo_abort::kInvalidCommand);
  }
}

std::uint32_t SdoClient::upload(std::uint8_t node, std::uint16_t index, std::uint8_t sub) {
  const std::string what = "node " + std::to_string(node) + ": read " + object_name(index, sub);
  const SdoMessage m = transfer(node, encode_sdo_upload_request(node, index, sub), what);
  if (m.kind != SdoKind::kUploadResponse) {
    throw SdoError(what + ": not an expedited upload response (segmented transfer unsupported)",
                   node, index, sub, sdo_abort::kInvalidCommand);
  }
  return m.value;
}

SdoMessage SdoClient::transfer(std::uint8_t node, const Frame& request, const std::string& what) {
  const std::uint16_t index = static_cast<std::uint16_t>(request.data[1] | (request.data[2] << 8));
  const std::uint8_t sub = request.data[3];
  if (transport_.send(request) != IoStatus::kOk) {
    throw SdoError(what + ": cannot send the SDO request", node, index, sub, sdo_abort::kGeneral);
  }
  const auto deadline = std::chrono::steady_clock::now() + timeout_;
  for (;;) {
    Frame f;
    const IoStatus s = transport_.receive(f);
    if (s == IoStatus::kOk && f.id == kSdoTxBase + node) {
      const SdoMessage m = decode_sdo(f, false);
      if (m.index == index && m.subindex == sub) {
        if (m.kind == SdoKind::kAbort) {
          throw SdoError(
              what + ": SDO abort " + hex(m.value, 8) + " (" + sdo_abort_text(m.value) + ")", node,
              index, sub, m.value);
        }
        return m;
      }
      continue;
    }
    if (s == IoStatus::kOk || s == IoStatus::kErrorFrame) continue;
    const auto now = std::chrono::steady_clock::now();
    if (now >= deadline) {
      throw SdoError(what + ": no SDO response within " + std::to_string(timeout_.count()) + " ms",
                     node, index, sub, 0);
    }
    static_cast<void>(transport_.wait_readable(
        std::chrono::duration_cast<std::chrono::microseconds>(deadline - now)));
  }
}

}  // namespace trocar::canopen
