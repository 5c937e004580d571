#pragma once
/// @file
/// Section `hal.canopen` of the daemon's config: read and checked here, with the backend.

#include <string>
#include <vector>

#include "trocar/canopen/canopen_bus.hpp"
#include "trocar/config/yaml_reader.hpp"

namespace trocar::canopen {

/// Reads the section into `out` (absent keys keep their values): the single-bus form
/// (interface, fd, bit_rate, max_bus_load, drives) or the multi-bus form (`buses`, each with
/// name, interface, fd, bit_rate, data_bit_rate, max_bus_load, drives, encoders; see
/// bus_layout.hpp), never both. @throws base::ConfigError naming the key path and the value.
void read_config(config::YamlReader section, CanopenBusConfig& out);

/// The `period_s` and `hal.canopen` of a trocard config file (the rest is not read), e.g. for
/// printing a layout's bus loads. @throws base::ConfigError naming the file or the key path.
[[nodiscard]] CanopenBusConfig read_layout_file(const std::string& path);

/// validate() of the bus, plus one drive per joint in the order of `joints` (drives[i].joint =
/// joints[i]); the multi-bus form: validate_layout() (every bus's load within its ceiling) and
/// validate_layout_joints() (drives matched to joints by name, in any order). @throws
/// base::ConfigError naming "hal.canopen.<key>" and the value.
void validate_for_joints(const CanopenBusConfig& config, const std::vector<std::string>& joints);

/// A link encoder (drives[i].link_encoder, buses[b].drives[i].link_encoder) only on a joint with
/// a flexible transmission: `flexible[k]` says whether joint k (the controller's joints: in drive
/// order for the single-bus form, named by `joints` for the multi-bus form) has one.
/// @throws base::ConfigError naming the link_encoder key path and the joint.
void validate_link_encoders(const CanopenBusConfig& config, const std::vector<bool>& flexible,
                            const std::vector<std::string>& joints = {});

}  // namespace trocar::canopen
