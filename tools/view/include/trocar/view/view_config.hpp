#pragma once
/// @file
/// trocar-view's settings: which arm to watch over DDS, where to serve the Foxglove WebSocket
/// protocol and the page, and how much a slow client may queue.

#include <cstddef>
#include <cstdint>
#include <string>

namespace trocar::view {

/// Every setting of trocar-view, with its default. Checked by validate().
struct ViewConfig {
  std::string arm_id = "arm0";  ///< the arm to watch (its DDS partition).
  int domain_id = 0;            ///< DDS domain, 0 … dds::kMaxDomainId.
  /// Cyclone config (path, URI or inline XML); empty: the project's built-in loopback config.
  std::string dds_config;
  /// Address to listen on (IPv4 or IPv6 literal). Only a loopback address unless allow_remote:
  /// the view carries the arm's whole state, and it has no authentication.
  std::string address = "127.0.0.1";
  int port = 8765;            ///< TCP port (HTTP and WebSocket); 0: any free port (printed).
  bool allow_remote = false;  ///< accept a non-loopback address.
  /// Folder of the page (index.html, view.js, uPlot); empty: <executable>/../share/trocar-view.
  std::string web_dir;
  /// High-rate frames (telemetry) one client may have queued; beyond, the oldest is dropped and
  /// the client's decimation doubles.
  std::size_t stream_queue = 256;
  /// Bytes the WebSocket may hold unsent for one client before the view stops handing it frames
  /// (they wait in its queues: state frames all, high-rate ones up to stream_queue).
  std::size_t send_buffer_bytes = std::size_t{1} << 20;
  /// Kernel send buffer of each client's socket [bytes] (SO_SNDBUF; the kernel doubles it): small,
  /// so a slow client's backlog shows in the view's queues within ~0.2 s of a 1 kHz stream.
  std::size_t socket_send_buffer = std::size_t{64} << 10;
  /// State frames (status, faults) one client may have waiting before it is disconnected as dead:
  /// state frames are never dropped, so a client that takes none for this long is closed instead.
  std::size_t max_state_backlog = 100000;
};

/// Largest decimation of a slow client's high-rate streams (one frame in kMaxDecimation).
inline constexpr std::uint32_t kMaxDecimation = 1024;

/// Checks every field. @throws base::ConfigError naming the field, its value and why.
void validate(const ViewConfig& config);

/// True when `address` is an IP literal of the loopback (127.0.0.0/8 or ::1).
[[nodiscard]] bool is_loopback_address(const std::string& address);

}  // namespace trocar::view
