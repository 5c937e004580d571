#include "trocar/config/yaml_reader.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

namespace trocar::config {
namespace {

std::string show(const YAML::Node& n) {
  if (n.IsScalar()) return "'" + n.Scalar() + "'";
  if (n.IsSequence()) return "a sequence";
  if (n.IsMap()) return "a mapping";
  return "null";
}

bool to_double(const std::string& s, double& out) {
  if (s.empty()) return false;
  // YAML spellings of infinity/NaN are refused outright: no config value may be non-finite.
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(s.c_str(), &end);
  // The whole scalar must be the number: a NUL inside it must not end it early. ERANGE
  // refuses overflow only; an underflow reads as its rounded value, as a hex spelling does.
  if (end != s.c_str() + s.size()) return false;
  if (errno == ERANGE && std::isinf(v)) return false;
  out = v;
  return true;
}

bool to_int64(const std::string& s, long long& out) {
  if (s.empty()) return false;
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(s.c_str(), &end, 10);
  if (end != s.c_str() + s.size() || errno == ERANGE) return false;
  out = v;
  return true;
}

}  // namespace

YamlReader::YamlReader(YAML::Node node, std::string path)
    : node_(std::move(node)), path_(std::move(path)) {
  if (node_.IsDefined() && !node_.IsNull() && !node_.IsMap()) {
    throw base::ConfigError(path_ + ": " + show(node_) + " must be a mapping");
  }
}

std::string YamlReader::key_path(const char* key) const {
  return path_.empty() ? std::string(key) : path_ + "." + key;
}

void YamlReader::fail(const char* key, const std::string& why) const {
  throw base::ConfigError(key_path(key) + ": " + why);
}

bool YamlReader::has(const char* key) const {
  return node_.IsMap() && static_cast<bool>(node_[key]);
}

void YamlReader::require(const char* key) const {
  if (!has(key)) fail(key, "is required");
}

YAML::Node YamlReader::value(const char* key) {
  if (!node_.IsMap()) return YAML::Node(YAML::NodeType::Undefined);
  const YAML::Node v = node_[key];
  if (v) read_.emplace_back(key);
  return v;
}

void YamlReader::read(const char* key, double& out) {
  const YAML::Node v = value(key);
  if (!v) return;
  double d = 0.0;
  if (!v.IsScalar() || !to_double(v.Scalar(), d)) fail(key, show(v) + " is not a number");
  if (!std::isfinite(d)) fail(key, show(v) + " is not a finite number");
  out = d;
}

void YamlReader::read(const char* key, int& out) {
  const YAML::Node v = value(key);
  if (!v) return;
  long long i = 0;
  if (!v.IsScalar() || !to_int64(v.Scalar(), i)) fail(key, show(v) + " is not an integer");
  if (i < std::numeric_limits<int>::min() || i > std::numeric_limits<int>::max()) {
    fail(key, show(v) + " is out of range");
  }
  out = static_cast<int>(i);
}

void YamlReader::read(const char* key, std::uint64_t& out) {
  const YAML::Node v = value(key);
  if (!v) return;
  long long i = 0;
  if (!v.IsScalar() || !to_int64(v.Scalar(), i) || i < 0) {
    fail(key, show(v) + " is not a non-negative integer");
  }
  out = static_cast<std::uint64_t>(i);
}

void YamlReader::read(const char* key, std::uint32_t& out) {
  const YAML::Node v = value(key);
  if (!v) return;
  long long i = 0;
  if (!v.IsScalar() || !to_int64(v.Scalar(), i) || i < 0 ||
      i > static_cast<long long>(std::numeric_limits<std::uint32_t>::max())) {
    fail(key, show(v) + " is not an integer in [0, 4294967295]");
  }
  out = static_cast<std::uint32_t>(i);
}

void YamlReader::read(const char* key, bool& out) {
  const YAML::Node v = value(key);
  if (!v) return;
  if (v.IsScalar() && (v.Scalar() == "true" || v.Scalar() == "false")) {
    out = v.Scalar() == "true";
    return;
  }
  fail(key, show(v) + " is not true or false");
}

void YamlReader::read(const char* key, std::string& out) {
  const YAML::Node v = value(key);
  if (!v) return;
  if (!v.IsScalar()) fail(key, show(v) + " is not a string");
  out = v.Scalar();
}

void YamlReader::read(const char* key, std::vector<double>& out) {
  const YAML::Node v = value(key);
  if (!v) return;
  if (!v.IsSequence()) fail(key, show(v) + " is not a sequence of numbers");
  std::vector<double> result;
  for (std::size_t i = 0; i < v.size(); ++i) {
    double d = 0.0;
    if (!v[i].IsScalar() || !to_double(v[i].Scalar(), d) || !std::isfinite(d)) {
      throw base::ConfigError(key_path(key) + "[" + std::to_string(i) + "]: " + show(v[i]) +
                              " is not a finite number");
    }
    result.push_back(d);
  }
  out = std::move(result);
}

void YamlReader::read(const char* key, std::vector<std::string>& out) {
  const YAML::Node v = value(key);
  if (!v) return;
  if (!v.IsSequence()) fail(key, show(v) + " is not a sequence of strings");
  std::vector<std::string> result;
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (!v[i].IsScalar()) {
      throw base::ConfigError(key_path(key) + "[" + std::to_string(i) + "]: " + show(v[i]) +
                              " is not a string");
    }
    result.push_back(v[i].Scalar());
  }
  out = std::move(result);
}

YamlReader YamlReader::child(const char* key) { return YamlReader(value(key), key_path(key)); }

std::vector<YamlReader> YamlReader::sequence(const char* key) {
  const YAML::Node v = value(key);
  std::vector<YamlReader> result;
  if (!v || v.IsNull()) return result;
  if (!v.IsSequence()) fail(key, show(v) + " is not a sequence");
  for (std::size_t i = 0; i < v.size(); ++i) {
    const std::string p = key_path(key) + "[" + std::to_string(i) + "]";
    if (!v[i].IsMap()) throw base::ConfigError(p + ": " + show(v[i]) + " must be a mapping");
    result.emplace_back(v[i], p);
  }
  return result;
}

void YamlReader::finish() const {
  if (!node_.IsMap()) return;
  for (const auto& kv : node_) {
    const std::string k = kv.first.as<std::string>();
    if (std::find(read_.begin(), read_.end(), k) == read_.end()) {
      throw base::ConfigError(key_path(k.c_str()) + ": unknown key");
    }
  }
}

YAML::Node load_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw base::ConfigError(path + ": cannot open: " + std::strerror(errno));
  std::stringstream ss;
  ss << in.rdbuf();
  return load_string(ss.str(), path);
}

YAML::Node load_string(const std::string& text, const std::string& source) {
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw base::ConfigError(source + ": line " + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
}

}  // namespace trocar::config
