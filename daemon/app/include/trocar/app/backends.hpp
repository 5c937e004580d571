#pragma once
/// @file
/// The registry of HAL backends: one entry per backend, naming it, reading and checking its
/// section `hal.<name>` and making its bus. Adding a backend means its folder under drivers/, its
/// section in DaemonConfig, and one entry in backends.cpp.

#include <memory>
#include <span>
#include <string>

#include "trocar/config/yaml_reader.hpp"
#include "trocar/hal/joint_bus.hpp"

namespace trocar::app {

struct DaemonConfig;

/// One HAL backend.
struct BackendEntry {
  const char* name;  ///< `hal.backend` value and section key under `hal:`
  /// Reads section `hal.<name>` into the config (also when another backend is selected: every
  /// section is checked for unknown keys).
  void (*read)(config::YamlReader section, DaemonConfig& config);
  /// Checks the section against the loop (joints, period); only for the selected backend.
  void (*validate)(const DaemonConfig& config);
  /// Makes the bus. @throws on a bad section.
  std::unique_ptr<hal::JointBus> (*make)(const DaemonConfig& config);
};

/// Every backend, in the order of `hal.backend`'s documented choices.
std::span<const BackendEntry> backends();
/// The entry named `name`, or nullptr.
const BackendEntry* find_backend(const std::string& name);
/// "sim, canopen": the choices, for messages.
std::string backend_choices();
/// Makes the bus of the config's backend. @throws std::runtime_error naming an unknown backend.
std::unique_ptr<hal::JointBus> make_bus(const DaemonConfig& config);

}  // namespace trocar::app
