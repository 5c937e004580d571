#pragma once
/// @file
/// The multi-bus layout of `hal.canopen`: which drives and encoder nodes are on which CAN bus,
/// each bus classic or FD with its bit rates and load ceiling (CanBusConfig), the PDOs of each
/// bus (fd_pdo.hpp) and its budget (bus_load.hpp). Non-RT.
///
/// The single-bus form (interface, fd, bit_rate, max_bus_load, drives) is one classic bus of the
/// layout, so the code that serves a layout serves both forms.

#include <string>
#include <vector>

#include "trocar/canopen/bus_load.hpp"
#include "trocar/canopen/canopen_bus.hpp"

namespace trocar::canopen {

/// The buses of `config`: config.buses, or the single-bus form as one classic bus named after its
/// interface, with its drives, bit rate and max_bus_load (0.8 by default, so a single-bus config
/// that loads today loads the same). The single form's `fd: true` only opens the channel with FD
/// frames enabled; its PDOs are classic frames.
[[nodiscard]] std::vector<CanBusConfig> buses_of(const CanopenBusConfig& config);

/// Checks the multi-bus form (config.buses non-empty; the single form is validate()'s): the
/// master settings (validate_master), each bus's name, interface and bit rates (FD-only settings
/// on a classic bus are refused), every drive's fields (validate_drive), node ids (1..127, not the
/// master's, one node per id on a bus), joint names (a drive on one bus only, no joint named
/// twice), the master RPDO of an FD bus within a 64-byte frame, and each bus's worst-case load
/// (bus_load) within its max_bus_load.
/// @throws base::ConfigError naming "hal.canopen.<key path>" and the value, e.g.
/// "hal.canopen.buses[1].drives[0].joint: 'joint_3' is also on bus 'arm_a' (buses[0].drives[2]):
/// a drive is on one bus".
void validate_layout(const CanopenBusConfig& config);

/// Every controller joint is a drive of the layout and every drive a controller joint (encoder
/// nodes are passive joints, outside the controller's list). Call after validate_layout().
/// @throws base::ConfigError naming the key path and the joint.
void validate_layout_joints(const CanopenBusConfig& config, const std::vector<std::string>& joints);

/// format_bus_load() of every bus of the layout, one line each (what the daemon prints before it
/// starts).
/// @throws std::invalid_argument as bus_load().
[[nodiscard]] std::string format_layout_loads(const CanopenBusConfig& config);

}  // namespace trocar::canopen
