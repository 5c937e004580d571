#pragma once
/// @file
/// Section `hal.canopen` of the daemon's config: read and checked here, with the backend.

#include <string>
#include <vector>

#include "trocar/canopen/canopen_bus.hpp"
#include "trocar/config/yaml_reader.hpp"

namespace trocar::canopen {

/// Reads the section into `out` (absent keys keep their values). @throws base::ConfigError
/// naming the key path and the value.
void read_config(config::YamlReader section, CanopenBusConfig& out);

/// validate() of the bus, plus one drive per joint in the order of `joints` (drives[i].joint =
/// joints[i]). @throws base::ConfigError naming "hal.canopen.<key>" and the value.
void validate_for_joints(const CanopenBusConfig& config, const std::vector<std::string>& joints);

/// A link encoder (drives[i].link_encoder) only on a joint with a flexible transmission:
/// `flexible[i]` says whether joint i (the controller's joints, in drive order) has one.
/// @throws base::ConfigError naming "hal.canopen.drives[i].link_encoder" and the joint.
void validate_link_encoders(const CanopenBusConfig& config, const std::vector<bool>& flexible);

}  // namespace trocar::canopen
