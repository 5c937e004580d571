#include "trocar/view/view_config.hpp"

#include <arpa/inet.h>

#include <cstring>

#include "trocar/base/config_error.hpp"
#include "trocar/dds/domain.hpp"
#include "trocar/dds/topics.hpp"

namespace trocar::view {

namespace {

bool is_ipv4(const std::string& a, in_addr* out) { return inet_pton(AF_INET, a.c_str(), out) == 1; }
bool is_ipv6(const std::string& a, in6_addr* out) {
  return inet_pton(AF_INET6, a.c_str(), out) == 1;
}

}  // namespace

bool is_loopback_address(const std::string& address) {
  in_addr v4{};
  if (is_ipv4(address, &v4)) return (ntohl(v4.s_addr) >> 24) == 127U;
  in6_addr v6{};
  if (is_ipv6(address, &v6)) return std::memcmp(&v6, &in6addr_loopback, sizeof v6) == 0;
  return false;
}

void validate(const ViewConfig& c) {
  using base::ConfigError;
  if (c.arm_id.empty() || c.arm_id.size() > dds::kMaxArmIdLength) {
    throw ConfigError("arm_id: '" + c.arm_id + "': must be 1 to " +
                      std::to_string(dds::kMaxArmIdLength) + " characters (the DDS partition)");
  }
  if (c.arm_id.find_first_of("*?[]\\") != std::string::npos) {
    throw ConfigError(
        "arm_id: '" + c.arm_id +
        "': must not hold a partition wildcard (* ? [ ] \\): the view watches one arm");
  }
  if (c.domain_id < 0 || c.domain_id > dds::kMaxDomainId) {
    throw ConfigError("domain_id: " + std::to_string(c.domain_id) + ": must be 0 to " +
                      std::to_string(dds::kMaxDomainId));
  }
  in_addr v4{};
  in6_addr v6{};
  if (!is_ipv4(c.address, &v4) && !is_ipv6(c.address, &v6)) {
    throw ConfigError("address: '" + c.address +
                      "': not an IPv4 or IPv6 address literal (e.g. 127.0.0.1, ::1)");
  }
  if (!c.allow_remote && !is_loopback_address(c.address)) {
    throw ConfigError("address: '" + c.address +
                      "': not a loopback address; the view has no authentication and shows the "
                      "arm's whole state, so serving another interface needs allow_remote");
  }
  if (c.port < 0 || c.port > 65535) {
    throw ConfigError("port: " + std::to_string(c.port) + ": must be 0 (any free) to 65535");
  }
  if (c.stream_queue < 1 || c.stream_queue > 100000) {
    throw ConfigError("stream_queue: " + std::to_string(c.stream_queue) +
                      ": must be 1 to 100000 frames");
  }
  if (c.send_buffer_bytes < 4096 || c.send_buffer_bytes > (std::size_t{256} << 20)) {
    throw ConfigError("send_buffer_bytes: " + std::to_string(c.send_buffer_bytes) +
                      ": must be 4096 to 268435456");
  }
  if (c.socket_send_buffer < 4096 || c.socket_send_buffer > (std::size_t{64} << 20)) {
    throw ConfigError("socket_send_buffer: " + std::to_string(c.socket_send_buffer) +
                      ": must be 4096 to 67108864");
  }
  if (c.max_state_backlog < 16) {
    throw ConfigError("max_state_backlog: " + std::to_string(c.max_state_backlog) +
                      ": must be at least 16");
  }
}

}  // namespace trocar::view
