#include "trocar/ros2/ros2_config.hpp"

#include "trocar/base/config_error.hpp"

namespace trocar::ros2 {
namespace {

bool name_char(char c) noexcept {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_';
}
bool digit(char c) noexcept { return c >= '0' && c <= '9'; }

// A frame id is free text in ROS, but a NUL or a control character would be a sender's bug.
std::string frame_problem(std::string_view frame) {
  for (const char c : frame) {
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) return "holds a control character";
  }
  return "";
}

}  // namespace

void read_config(config::YamlReader r, Ros2Config& c) {
  r.read("enabled", c.enabled);
  r.read("namespace", c.ros_namespace);
  r.read("base_frame", c.base_frame);
  r.finish();
}

std::string namespace_problem(std::string_view ns) {
  if (ns.empty() || ns.front() != '/') return "must start with '/'";
  if (ns.size() == 1) return "must name a namespace below the root ('/' alone is the root)";
  if (ns.back() == '/') return "must not end with '/'";
  for (std::size_t i = 0; i < ns.size(); ++i) {
    const char c = ns[i];
    if (c == '/') {
      if (i + 1 < ns.size() && ns[i + 1] == '/') return "must not hold '//'";
      if (i + 1 < ns.size() && digit(ns[i + 1])) return "a token must not start with a digit";
      continue;
    }
    if (!name_char(c)) {
      return "holds '" + std::string(1, c) + "' at " + std::to_string(i) +
             " (only A-Z, a-z, 0-9, '_' and '/')";
    }
  }
  return "";
}

std::string default_namespace(std::string_view arm_id) {
  std::string ns = "/";
  if (arm_id.empty() || digit(arm_id.front())) ns += '_';
  for (const char c : arm_id) ns += name_char(c) ? c : '_';
  return ns;
}

std::string resolved_namespace(const Ros2Config& c, std::string_view arm_id) {
  return c.ros_namespace.empty() ? default_namespace(arm_id) : c.ros_namespace;
}

std::string resolved_base_frame(const Ros2Config& c, std::string_view arm_id) {
  return c.base_frame.empty() ? std::string(arm_id) + "_base" : c.base_frame;
}

std::string dds_topic_name(std::string_view ros_namespace, std::string_view name) {
  return "rt" + std::string(ros_namespace) + "/" + std::string(name);
}

void validate(const Ros2Config& c) {
  if (!c.ros_namespace.empty()) {
    const std::string why = namespace_problem(c.ros_namespace);
    if (!why.empty()) {
      throw base::ConfigError("ros2.namespace: '" + c.ros_namespace +
                              "' is not a ROS 2 namespace: it " + why);
    }
  }
  if (const std::string why = frame_problem(c.base_frame); !why.empty()) {
    throw base::ConfigError("ros2.base_frame: '" + c.base_frame + "' " + why);
  }
}

}  // namespace trocar::ros2
