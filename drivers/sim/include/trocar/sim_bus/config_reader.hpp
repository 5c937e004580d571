#pragma once
/// @file
/// Section `hal.sim` of the daemon's config: read and checked here, with the backend.

#include <cstddef>

#include "trocar/config/yaml_reader.hpp"
#include "trocar/sim_bus/sim_bus.hpp"

namespace trocar::sim_bus {

/// Reads the section into `out` (absent keys keep their values) and, when it names a
/// plant_file, reads that file into out.plant: the only time the file is read (SimBus uses
/// out.plant). @throws base::ConfigError naming the key path and the value, or the plant
/// file's own error.
void read_config(config::YamlReader section, SimBusConfig& out);

/// The plant fits the loop: it tracks `joints` joints and was built for `period_s`.
/// @throws base::ConfigError naming the key and both values.
void validate_for_loop(const SimBusConfig& config, std::size_t joints, double period_s);

}  // namespace trocar::sim_bus
