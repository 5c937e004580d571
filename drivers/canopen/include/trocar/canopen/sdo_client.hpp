#pragma once
/// @file
/// Blocking expedited SDO client for configuration at boot (lifecycle only: it waits and throws).

#include <chrono>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "trocar/canopen/transport.hpp"

namespace trocar::canopen {

/// An SDO transfer failed: aborted by the server (abort_code != 0) or timed out (abort_code 0).
/// what(): "node 3: write 0x6060:00 = 0xa: SDO abort 0x06090030 (invalid value for parameter)".
class SdoError : public std::runtime_error {
 public:
  SdoError(const std::string& what, std::uint8_t node, std::uint16_t index, std::uint8_t sub,
           std::uint32_t abort_code)
      : std::runtime_error(what), node_(node), index_(index), sub_(sub), abort_code_(abort_code) {}
  [[nodiscard]] std::uint8_t node() const noexcept { return node_; }
  [[nodiscard]] std::uint16_t index() const noexcept { return index_; }
  [[nodiscard]] std::uint8_t subindex() const noexcept { return sub_; }
  [[nodiscard]] std::uint32_t abort_code() const noexcept { return abort_code_; }
  [[nodiscard]] bool timed_out() const noexcept { return abort_code_ == 0; }

 private:
  std::uint8_t node_;
  std::uint16_t index_;
  std::uint8_t sub_;
  std::uint32_t abort_code_;
};

/// One request at a time; frames other than the awaited response are dropped while waiting.
class SdoClient {
 public:
  SdoClient(Transport& transport, std::chrono::milliseconds timeout) noexcept
      : transport_(transport), timeout_(timeout) {}
  /// Writes `size` (1..4) bytes. Throws SdoError.
  void download(std::uint8_t node, std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                std::uint8_t size);
  /// Reads an object of at most 4 bytes (zero-extended). Throws SdoError.
  std::uint32_t upload(std::uint8_t node, std::uint16_t index, std::uint8_t sub);

 private:
  SdoMessage transfer(std::uint8_t node, const Frame& request, const std::string& what);

  Transport& transport_;
  std::chrono::milliseconds timeout_;
};

/// "0x6060:00".
[[nodiscard]] std::string object_name(std::uint16_t index, std::uint8_t sub);

}  // namespace trocar::canopen
