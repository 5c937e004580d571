#pragma once
/// @file
/// What trocard runs, for topic trocar/v1/daemon_info (idl/trocar.idl, DaemonInfo): its build,
/// its config and plant files as read, what the command line changed, and the weights it starts
/// from. A recording that holds it says what produced it.

#include <cstdint>
#include <string>

#include "trocar/dds/topics.hpp"

namespace trocar::bridge {

/// The daemon's identity (plain data, filled by the composition root at start).
struct DaemonInfo {
  std::int64_t started_realtime_ns = 0;  ///< CLOCK_REALTIME when the daemon started
  std::string version;                   ///< trocard's version (TROCAR_VERSION)
  std::string config_source;             ///< the config file's path, or "<default config>"
  std::string config_yaml;               ///< that file's text, whole, as read
  /// One "key.path: value" line per command-line override, in the order main applies them.
  std::string overrides;
  std::string plant_source;    ///< the sim plant's file, "<built-in default arm>", or "" (hardware)
  std::string plant_yaml;      ///< that file's text, whole; "" for the built-in arm and hardware
  std::string weights_status;  ///< runtime::Service::weights_status()
  std::uint64_t weights_hash_start = 0;  ///< control::weights_digest() before the loop started
  std::uint32_t weight_count = 0;        ///< weights that digest covers
};

/// Source of DaemonInfo::config_source without a --config file.
inline constexpr const char* kDefaultConfigSource = "<default config>";
/// DaemonInfo::plant_source of the sim backend without hal.sim.plant_file.
inline constexpr const char* kBuiltInPlantSource = "<built-in default arm>";

/// Every field fits its IDL bound and holds no NUL (a sample carries the texts whole or not at
/// all: a cut config could not be replayed). weights_status is exempt: it is ours, and cut to fit.
/// @throws base::ConfigError naming the field (and the file), the length and the bound.
void validate(const DaemonInfo& info);

/// Fills a sample (all fields). @throws base::ConfigError as validate() does.
void to_sample(const std::string& arm_id, const DaemonInfo& info, dds::DaemonInfoSample& out);

}  // namespace trocar::bridge
