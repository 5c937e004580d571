#include "trocar/app/backends.hpp"

#include <spdlog/spdlog.h>

#include <array>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "trocar/app/daemon_config.hpp"
#include "trocar/canopen/bus_layout.hpp"
#include "trocar/canopen/config_reader.hpp"
#include "trocar/canopen/layout_bus.hpp"
#include "trocar/sim_bus/config_reader.hpp"

namespace trocar::app {
namespace {

// Each backend's section is read and checked by its own folder; the entries only say which
// section of DaemonConfig is its.
const std::array<BackendEntry, 2> kBackends{{
    {"sim",
     [](config::YamlReader s, DaemonConfig& c) { sim_bus::read_config(std::move(s), c.sim); },
     [](const DaemonConfig& c) {
       sim_bus::validate_for_loop(c.sim, c.controller.joints.size(), c.period_s);
     },
     [](const DaemonConfig& c) -> std::unique_ptr<hal::JointBus> {
       sim_bus::SimBusConfig s = c.sim;
       s.joint_names = c.joint_names();
       return std::make_unique<sim_bus::SimBus>(std::move(s));
     }},
    {"canopen",
     [](config::YamlReader s, DaemonConfig& c) { canopen::read_config(std::move(s), c.canopen); },
     [](const DaemonConfig& c) {
       canopen::validate_for_joints(c.canopen, c.joint_names());
       std::vector<bool> flexible;
       for (const auto& j : c.controller.joints) flexible.push_back(j.transmission.flexible);
       canopen::validate_link_encoders(c.canopen, flexible, c.joint_names());
     },
     [](const DaemonConfig& c) -> std::unique_ptr<hal::JointBus> {
       canopen::CanopenBusConfig b = c.canopen;
       b.period_s = c.period_s;
       if (b.buses.empty()) return std::make_unique<canopen::CanopenBus>(std::move(b));
       // Each bus's load at the configured rate, before anything starts (validate_layout has
       // refused a bus above its ceiling, naming it and its load).
       std::istringstream loads(canopen::format_layout_loads(b));
       for (std::string line; std::getline(loads, line);) spdlog::info("canopen: {}", line);
       return std::make_unique<canopen::CanopenLayoutBus>(std::move(b), c.joint_names());
     }},
}};

}  // namespace

std::span<const BackendEntry> backends() { return kBackends; }

const BackendEntry* find_backend(const std::string& name) {
  for (const BackendEntry& b : kBackends) {
    if (name == b.name) return &b;
  }
  return nullptr;
}

std::string backend_choices() {
  std::string s;
  for (const BackendEntry& b : kBackends) s += (s.empty() ? "" : ", ") + std::string(b.name);
  return s;
}

std::unique_ptr<hal::JointBus> make_bus(const DaemonConfig& config) {
  const BackendEntry* b = find_backend(config.backend);
  if (b == nullptr) {
    throw std::runtime_error("hal.backend: '" + config.backend + "' is not one of " +
                             backend_choices());
  }
  return b->make(config);
}

}  // namespace trocar::app
