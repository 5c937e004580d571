#include "trocar/record/schemas.hpp"

#include <array>
#include <set>
#include <stdexcept>
#include <vector>

#include "trocar_idl_text.inc"

namespace trocar::record {
namespace {

struct MsgText {
  std::string_view name;  // "<package>/<Name>"
  std::string_view text;  // the .msg file
};

constexpr MsgText kMsgTexts[] = {
#include "ros2_msg_text.inc"
};

// The .msg primitive types (ROS 2 interface definition): fields of these need no definition.
constexpr std::array<std::string_view, 17> kPrimitives{
    "bool",  "byte",   "char",  "float32", "float64", "int8",    "uint8", "int16",   "uint16",
    "int32", "uint32", "int64", "uint64",  "string",  "wstring", "time",  "duration"};

std::string_view msg_text(const std::string& name) {
  for (const MsgText& m : kMsgTexts) {
    if (m.name == name) return m.text;
  }
  throw std::invalid_argument("ROS 2 type '" + name + "': no .msg definition in the recorder");
}

// "pkg/msg/Name" → "pkg/Name"; a name without a package is `package`'s.
std::string resource_name(std::string_view type, std::string_view package) {
  const std::size_t slash = type.find('/');
  if (slash == std::string_view::npos) return std::string(package) + "/" + std::string(type);
  const std::size_t last = type.rfind('/');
  return std::string(type.substr(0, slash)) + "/" + std::string(type.substr(last + 1));
}

// The complex types the fields of `text` use, in field order.
std::vector<std::string> field_types(std::string_view text, std::string_view package) {
  std::vector<std::string> out;
  std::size_t pos = 0;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    line = line.substr(0, line.find('#'));
    const std::size_t first = line.find_first_not_of(" \t\r");
    if (first == std::string_view::npos) continue;
    line = line.substr(first);
    std::string_view type = line.substr(0, line.find_first_of(" \t"));
    type = type.substr(0, type.find('['));   // string[], float64[3], int8[<=4]
    type = type.substr(0, type.find("<="));  // string<=10
    bool primitive = false;
    for (const std::string_view p : kPrimitives) primitive = primitive || p == type;
    if (!primitive) out.push_back(resource_name(type, package));
  }
  return out;
}

void add_dependencies(const std::string& name, std::set<std::string>& seen, std::string& out) {
  const std::string_view package = std::string_view(name).substr(0, name.find('/'));
  for (const std::string& dep : field_types(msg_text(name), package)) {
    if (!seen.insert(dep).second) continue;
    const std::string_view text = msg_text(dep);
    out += std::string(80, '=');
    out += "\nMSG: " + dep + "\n";
    out += text;
    if (!text.empty() && text.back() != '\n') out += '\n';
    add_dependencies(dep, seen, out);
  }
}

}  // namespace

const std::string& trocar_idl_text() {
  static const std::string text(kTrocarIdlText);
  return text;
}

std::string ros2msg_schema(std::string_view type) {
  const std::string root = resource_name(type, "");
  if (root.front() == '/' || root.find('/') == std::string::npos) {
    throw std::invalid_argument("ROS 2 type '" + std::string(type) +
                                "': expected <package>/<Name> or <package>/msg/<Name>");
  }
  const std::string_view text = msg_text(root);
  std::string out(text);
  if (!out.empty() && out.back() != '\n') out += '\n';
  std::set<std::string> seen{root};
  add_dependencies(root, seen, out);
  return out;
}

}  // namespace trocar::record
