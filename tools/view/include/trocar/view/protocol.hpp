#pragma once
/// @file
/// The Foxglove WebSocket protocol (`foxglove.websocket.v1`) as trocar-view speaks it: what the
/// server sends (serverInfo, advertise, status, binary message frames) and how it reads a
/// client's messages. trocar-view is read-only: it offers no capability (no clientPublish, no
/// services, no parameters), and every client message other than subscribe and unsubscribe is
/// answered with an error status and otherwise ignored.

#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "trocar/view/channels.hpp"

// C++17: the server's translation unit includes it (websocketpp 0.8 does not build as C++20).

namespace trocar::view {

/// The WebSocket subprotocol a client must ask for.
inline constexpr const char* kSubprotocol = "foxglove.websocket.v1";

/// Status levels of the protocol's status message.
enum class StatusLevel : int { kInfo = 0, kWarning = 1, kError = 2 };

/// serverInfo: the server's name, no capabilities, the arm in the metadata.
[[nodiscard]] std::string server_info_json(const std::string& arm_id, const std::string& session);
/// advertise of every channel (channels()), encoding json, jsonschema schemas.
[[nodiscard]] std::string advertise_json();
/// status with a level, a text and (non-empty) an id.
[[nodiscard]] std::string status_json(StatusLevel level, const std::string& message,
                                      const std::string& id = {});
/// A binary message-data frame: opcode 0x01, subscription id (u32 LE), timestamp (u64 LE, ns),
/// payload.
[[nodiscard]] std::string message_frame(std::uint32_t subscription_id, std::uint64_t timestamp_ns,
                                        std::string_view payload);

/// What a client's text message asks for.
struct ClientRequest {
  enum class Kind {
    kSubscribe,    ///< subscriptions holds (subscription id, channel id) pairs
    kUnsubscribe,  ///< subscription_ids holds the ids
    kRefused,      ///< a valid protocol message the view does not serve (read-only); reason says
    kInvalid       ///< not a protocol message; reason says why
  };
  Kind kind = Kind::kInvalid;
  std::vector<std::pair<std::uint32_t, std::uint32_t>> subscriptions;
  std::vector<std::uint32_t> subscription_ids;
  std::string reason;
};

/// Reads one text message of a client. Never throws.
[[nodiscard]] ClientRequest parse_client_text(std::string_view text);
/// Why a binary client message (client publish 0x01, service call 0x02, …) is refused.
[[nodiscard]] std::string refusal_of_binary(std::string_view data);

}  // namespace trocar::view
