#include "trocar/sim_bus/config_reader.hpp"

#include <cmath>
#include <string>

#include "trocar/base/config_error.hpp"

namespace trocar::sim_bus {

void read_config(config::YamlReader sim, SimBusConfig& c) {
  sim.read("plant_file", c.plant_file);
  sim.read("brake_stiffness", c.brake_stiffness);
  sim.read("brake_damping", c.brake_damping);
  sim.read("brake_torque_limit", c.brake_torque_limit);
  sim.read("initial_positions", c.initial_positions);
  sim.read("real_time", c.real_time);
  sim.read("link_encoder_resolution", c.link_encoder_resolution);
  if (!(c.link_encoder_resolution >= 0.0) || !std::isfinite(c.link_encoder_resolution)) {
    sim.fail("link_encoder_resolution", base::format_value(c.link_encoder_resolution) +
                                            " must be a finite number >= 0 (0: no link encoder)");
  }
  sim.finish();
  if (!c.plant_file.empty()) c.plant = plant::load_plant_config(c.plant_file);
}

void validate_for_loop(const SimBusConfig& c, std::size_t joints, double period_s) {
  if (c.plant.scenario.tracked.size() != joints) {
    throw base::ConfigError("joints: " + std::to_string(joints) +
                            " joints configured but the plant " + "tracks " +
                            std::to_string(c.plant.scenario.tracked.size()));
  }
  if (std::abs(c.plant.integration.control_period - period_s) > 1e-12) {
    throw base::ConfigError("period_s: " + base::format_value(period_s) +
                            " differs from the plant's control_period " +
                            base::format_value(c.plant.integration.control_period));
  }
  if (!c.initial_positions.empty() && c.initial_positions.size() != joints) {
    throw base::ConfigError(
        "hal.sim.initial_positions: " + std::to_string(c.initial_positions.size()) +
        " values for " + std::to_string(joints) + " joints");
  }
}

}  // namespace trocar::sim_bus
