#include "trocar/view/protocol.hpp"

#include <nlohmann/json.hpp>

namespace trocar::view {

namespace {

using nlohmann::json;

void put_le(std::string& out, std::uint64_t value, int bytes) {
  for (int i = 0; i < bytes; ++i) out.push_back(static_cast<char>((value >> (8 * i)) & 0xFFU));
}

// A protocol id: a non-negative integer that fits 32 bits.
bool read_id(const json& j, const char* key, std::uint32_t& out) {
  const auto it = j.find(key);
  if (it == j.end() || !it->is_number_integer()) return false;
  const auto v = it->get<std::int64_t>();
  if (v < 0 || v > 0xFFFFFFFFLL) return false;
  out = static_cast<std::uint32_t>(v);
  return true;
}

}  // namespace

std::string server_info_json(const std::string& arm_id, const std::string& session) {
  json j = {{"op", "serverInfo"},
            {"name", "trocar-view"},
            // Read-only by construction: no clientPublish, services, parameters or assets.
            {"capabilities", json::array()},
            {"supportedEncodings", json::array()},
            {"metadata", {{"arm_id", arm_id}, {"read_only", "true"}}},
            {"sessionId", session}};
  return j.dump();
}

std::string advertise_json() {
  json list = json::array();
  for (std::size_t i = 0; i < channel_count(); ++i) {
    const ChannelInfo& c = channel_table()[i];
    list.push_back({{"id", static_cast<std::uint32_t>(c.id)},
                    {"topic", c.topic},
                    {"encoding", "json"},
                    {"schemaName", c.schema_name},
                    {"schema", c.schema},
                    {"schemaEncoding", "jsonschema"}});
  }
  return json{{"op", "advertise"}, {"channels", std::move(list)}}.dump();
}

std::string status_json(StatusLevel level, const std::string& message, const std::string& id) {
  json j = {{"op", "status"}, {"level", static_cast<int>(level)}, {"message", message}};
  if (!id.empty()) j["id"] = id;
  return j.dump(-1, ' ', false, json::error_handler_t::replace);
}

std::string message_frame(std::uint32_t subscription_id, std::uint64_t timestamp_ns,
                          std::string_view payload) {
  std::string out;
  out.reserve(1 + 4 + 8 + payload.size());
  out.push_back(static_cast<char>(0x01));
  put_le(out, subscription_id, 4);
  put_le(out, timestamp_ns, 8);
  out.append(payload);
  return out;
}

ClientRequest parse_client_text(std::string_view text) {
  ClientRequest r;
  const json j = json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) {
    r.reason = "not a JSON object";
    return r;
  }
  const auto op_it = j.find("op");
  if (op_it == j.end() || !op_it->is_string()) {
    r.reason = "no string field 'op'";
    return r;
  }
  const std::string op = op_it->get<std::string>();
  if (op == "subscribe") {
    const auto subs = j.find("subscriptions");
    if (subs == j.end() || !subs->is_array()) {
      r.reason = "subscribe: 'subscriptions' is not an array";
      return r;
    }
    for (const json& s : *subs) {
      std::uint32_t id = 0, channel = 0;
      if (!s.is_object() || !read_id(s, "id", id) || !read_id(s, "channelId", channel)) {
        r.reason = "subscribe: an entry without integer 'id' and 'channelId': " + s.dump();
        r.subscriptions.clear();
        return r;
      }
      r.subscriptions.emplace_back(id, channel);
    }
    r.kind = ClientRequest::Kind::kSubscribe;
    return r;
  }
  if (op == "unsubscribe") {
    const auto ids = j.find("subscriptionIds");
    if (ids == j.end() || !ids->is_array()) {
      r.reason = "unsubscribe: 'subscriptionIds' is not an array";
      return r;
    }
    for (const json& v : *ids) {
      if (!v.is_number_integer() || v.get<std::int64_t>() < 0 ||
          v.get<std::int64_t>() > 0xFFFFFFFFLL) {
        r.reason = "unsubscribe: not a subscription id: " + v.dump();
        r.subscription_ids.clear();
        return r;
      }
      r.subscription_ids.push_back(static_cast<std::uint32_t>(v.get<std::int64_t>()));
    }
    r.kind = ClientRequest::Kind::kUnsubscribe;
    return r;
  }
  r.kind = ClientRequest::Kind::kRefused;
  if (op == "advertise" || op == "unadvertise") {
    r.reason = "'" + op + "' refused: trocar-view is read-only (no clientPublish capability)";
  } else if (op == "getParameters" || op == "setParameters" || op == "subscribeParameterUpdates" ||
             op == "unsubscribeParameterUpdates") {
    r.reason = "'" + op + "' refused: trocar-view has no parameters (read-only)";
  } else {
    r.reason =
        "'" + op + "' refused: not served by trocar-view (read-only; it offers no capability)";
  }
  return r;
}

std::string refusal_of_binary(std::string_view data) {
  if (data.empty()) return "empty binary message refused";
  const auto opcode = static_cast<unsigned char>(data[0]);
  switch (opcode) {
    case 0x01:
      return "client message data refused: trocar-view is read-only (no clientPublish capability)";
    case 0x02:
      return "service call refused: trocar-view is read-only (no services capability)";
    default:
      return "binary message with opcode " + std::to_string(opcode) + " refused";
  }
}

}  // namespace trocar::view
