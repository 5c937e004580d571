#include "trocar/bridge/daemon_info.hpp"

#include <cstring>
#include <string_view>

#include "trocar/base/config_error.hpp"
#include "trocar/dds/convert.hpp"
#include "trocar/dds/endpoint.hpp"
#include "trocar/text/printable.hpp"

namespace trocar::bridge {
namespace {

// `what` names the field and, for a file's text, the file.
void check(std::string_view text, std::size_t bound, const std::string& what) {
  if (text.size() > bound) {
    throw base::ConfigError(what + " is " + std::to_string(text.size()) +
                            " bytes, longer than the " + std::to_string(bound) +
                            " a DaemonInfo sample carries");
  }
  if (text.find('\0') != std::string_view::npos) {
    throw base::ConfigError(what + " holds a NUL byte (at " + std::to_string(text.find('\0')) +
                            "), which a DaemonInfo cannot carry");
  }
}

std::string file_text(const std::string& source, const char* key) {
  return std::string(key) + " (the text of " + text::quoted(source) + ")";
}

template <std::size_t N>
void set_checked(char (&dst)[N], std::string_view text, const std::string& what) {
  check(text, N - 1, what);
  (void)dds::set_string(dst, text);
}

// Cut at a UTF-8 character boundary, with a marker that says so.
template <std::size_t N>
void set_cut(char (&dst)[N], std::string_view text) {
  if (dds::set_string(dst, text)) return;
  static constexpr std::string_view kMarker = " [...]";
  std::size_t n = N - 1 - kMarker.size();
  while (n > 0 && (static_cast<unsigned char>(text[n]) & 0xC0) == 0x80) --n;
  std::string cut(text.substr(0, n));
  for (char& c : cut) {
    if (c == '\0') c = '?';
  }
  (void)dds::set_string(dst, cut + std::string(kMarker));
}

}  // namespace

void validate(const DaemonInfo& info) {
  using S = dds::DaemonInfoSample;
  check(info.version, sizeof(S::version) - 1, "DaemonInfo.version");
  check(info.config_source, sizeof(S::config_source) - 1, "DaemonInfo.config_source");
  check(info.config_yaml, dds::kMaxConfigTextLength,
        file_text(info.config_source, "DaemonInfo.config_yaml"));
  check(info.overrides, sizeof(S::overrides) - 1, "DaemonInfo.overrides (the command line's)");
  check(info.plant_source, sizeof(S::plant_source) - 1, "DaemonInfo.plant_source");
  check(info.plant_yaml, dds::kMaxConfigTextLength,
        file_text(info.plant_source, "DaemonInfo.plant_yaml"));
}

void to_sample(const std::string& arm_id, const DaemonInfo& info, dds::DaemonInfoSample& out) {
  validate(info);
  set_checked(out.arm_id, arm_id, "DaemonInfo.arm_id");
  out.stamp = dds::to_time(info.started_realtime_ns);
  (void)dds::set_string(out.version, info.version);
  out.interface_version = dds::kInterfaceVersion;
  (void)dds::set_string(out.config_source, info.config_source);
  (void)dds::set_string(out.config_yaml, info.config_yaml);
  (void)dds::set_string(out.overrides, info.overrides);
  (void)dds::set_string(out.plant_source, info.plant_source);
  (void)dds::set_string(out.plant_yaml, info.plant_yaml);
  set_cut(out.weights_status, info.weights_status);
  out.weights_hash_start = info.weights_hash_start;
  out.weight_count = info.weight_count;
}

}  // namespace trocar::bridge
