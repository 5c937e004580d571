#pragma once
/// @file
/// Strict YAML reading for trocar's configuration files (in the spirit of Drake's YAML loading):
/// every value is read into a plain struct field that already holds its default; a key that no
/// field reads is refused; every message names the key path and the value.

#include <yaml-cpp/yaml.h>

#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include "trocar/base/config_error.hpp"

namespace trocar::config {

/// trocar's one configuration error; what() starts with the source and key path.

/// Reads one YAML mapping. Non-RT (allocates, throws).
class YamlReader {
 public:
  /// @param node a mapping (or null: an absent section reads as all defaults).
  /// @param path the key path of node, e.g. "daemon.rt".
  /// @throws base::ConfigError if node is neither a mapping nor null.
  YamlReader(YAML::Node node, std::string path);

  /// Reads key into out if present (out keeps its default otherwise).
  void read(const char* key, double& out);
  void read(const char* key, int& out);
  void read(const char* key, std::uint64_t& out);
  void read(const char* key, std::uint32_t& out);
  void read(const char* key, bool& out);
  void read(const char* key, std::string& out);
  void read(const char* key, std::vector<double>& out);
  void read(const char* key, std::vector<std::string>& out);
  /// Reads a string and maps it through parse (false: unknown value, listing `choices`).
  template <class E>
  void read_enum(const char* key, E& out, bool (*parse)(const std::string&, E&),
                 const char* choices) {
    std::string text;
    if (!has(key)) return;
    read(key, text);
    if (!parse(text, out)) fail(key, "'" + text + "' is not one of " + choices);
  }

  /// True if the mapping has key (does not mark it read).
  [[nodiscard]] bool has(const char* key) const;
  /// Fails unless key is present.
  void require(const char* key) const;

  /// A sub-mapping (absent: a reader over null, i.e. all defaults). Marks key read.
  YamlReader child(const char* key);
  /// Each element of a sequence of mappings (absent: empty). Marks key read.
  std::vector<YamlReader> sequence(const char* key);

  /// Refuses every key that was not read. Call after reading all fields.
  void finish() const;

  /// Throws base::ConfigError "<path>.<key>: <why>".
  [[noreturn]] void fail(const char* key, const std::string& why) const;
  [[nodiscard]] const std::string& path() const noexcept { return path_; }
  /// The key path of key under this mapping.
  [[nodiscard]] std::string key_path(const char* key) const;

 private:
  YAML::Node value(const char* key);

  YAML::Node node_;
  std::string path_;
  std::vector<std::string> read_;
};

/// Loads a YAML document from a file. @throws base::ConfigError naming the file and the parse
/// error.
YAML::Node load_file(const std::string& path);
/// Parses a YAML document from text. @throws base::ConfigError naming `source` and the parse error.
YAML::Node load_string(const std::string& text, const std::string& source = "<string>");

}  // namespace trocar::config
