#include "trocar/bridge/dds_config.hpp"

#include <array>

#include "trocar/base/config_error.hpp"
#include "trocar/base/enum_table.hpp"
#include "trocar/dds/domain.hpp"

namespace trocar::bridge {
namespace {

constexpr std::array<base::EnumName<ClientLostPolicy>, 2> kClientLostPolicyNames{{
    {ClientLostPolicy::kHold, "hold"},
    {ClientLostPolicy::kContinue, "continue"},
}};

bool parse_policy(const std::string& t, ClientLostPolicy& p) { return parse(t, p); }

}  // namespace

const char* to_string(ClientLostPolicy policy) noexcept {
  return base::enum_name(kClientLostPolicyNames, policy, "continue");
}

bool parse(const std::string& text, ClientLostPolicy& out) noexcept {
  return base::enum_parse(kClientLostPolicyNames, text, out);
}

void read_config(config::YamlReader d, DdsConfig& c) {
  d.read("enabled", c.enabled);
  d.read("domain_id", c.domain_id);
  d.read("config", c.config);
  d.read("telemetry_decimation", c.telemetry_decimation);
  d.read("status_period_s", c.status_period_s);
  d.read("stream_deadline_s", c.stream_deadline_s);
  d.read("client_lease_s", c.client_lease_s);
  d.read_enum("on_client_lost", c.on_client_lost, &parse_policy, "hold, continue");
  d.finish();
}

void validate(const DdsConfig& c) {
  if (c.domain_id < 0 || c.domain_id > dds::kMaxDomainId) {
    throw base::ConfigError("dds.domain_id: " + std::to_string(c.domain_id) + " must be in [0, " +
                            std::to_string(dds::kMaxDomainId) + "]");
  }
  if (c.telemetry_decimation < 1)
    throw base::ConfigError("dds.telemetry_decimation: 0 must be >= 1");
  if (!(c.status_period_s >= 0.001 && c.status_period_s <= 10.0)) {
    throw base::ConfigError("dds.status_period_s: " + base::format_value(c.status_period_s) +
                            " must be in [0.001, 10] s");
  }
  if (!(c.stream_deadline_s > 0.0 && c.stream_deadline_s <= 60.0)) {
    throw base::ConfigError("dds.stream_deadline_s: " + base::format_value(c.stream_deadline_s) +
                            " must be in (0, 60] s");
  }
  if (!(c.client_lease_s > 0.0 && c.client_lease_s <= 60.0)) {
    throw base::ConfigError("dds.client_lease_s: " + base::format_value(c.client_lease_s) +
                            " must be in (0, 60] s");
  }
}

}  // namespace trocar::bridge
