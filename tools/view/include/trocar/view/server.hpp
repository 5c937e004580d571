#pragma once
/// @file
/// The WebSocket and HTTP server of trocar-view (websocketpp over standalone asio, one I/O
/// thread). HTTP GET serves the page's files; a WebSocket upgrade asking for
/// `foxglove.websocket.v1` gets serverInfo and advertise, then the frames of its subscriptions.

#include <cstdint>
#include <memory>
#include <string>

#include "trocar/view/channels.hpp"
#include "trocar/view/view_config.hpp"

namespace trocar::view {

/// Totals over every client since start, for the log and the tests.
struct ServerTotals {
  std::uint64_t clients = 0;           ///< WebSocket clients accepted
  std::uint64_t refused_requests = 0;  ///< client publish / service / parameter requests
  std::uint64_t decimated = 0;         ///< high-rate frames skipped by decimation (closed ones)
  std::uint64_t dropped = 0;           ///< high-rate frames dropped (closed clients)
};

/// The server. Construction binds the port (throws std::runtime_error naming the address and
/// the system's reason); run() serves until stop().
class ViewServer {
 public:
  explicit ViewServer(const ViewConfig& config);
  ~ViewServer();
  ViewServer(const ViewServer&) = delete;
  ViewServer& operator=(const ViewServer&) = delete;

  /// The port actually bound (the configured one, or the system's choice for port 0).
  [[nodiscard]] std::uint16_t port() const noexcept;
  /// Serves on the calling thread until stop().
  void run();
  /// Stops run() (any thread).
  void stop();
  /// Hands a message to every client subscribed to `channel` (any thread: posted to the I/O
  /// thread). The link channel is per client and made by the server itself.
  void publish(ChannelId channel, std::uint64_t timestamp_ns, std::string payload);
  /// Totals so far (any thread).
  [[nodiscard]] ServerTotals totals() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace trocar::view
