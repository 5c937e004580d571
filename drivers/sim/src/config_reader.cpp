#include "trocar/sim_bus/config_reader.hpp"

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "trocar/base/config_error.hpp"

namespace trocar::sim_bus {

namespace {

void check_brake(config::YamlReader& r, const char* key, double v, bool zero_ok) {
  if (!std::isfinite(v) || v < 0.0 || (!zero_ok && v == 0.0)) {
    r.fail(key, base::format_value(v) +
                    (zero_ok ? " must be a finite number >= 0" : " must be a finite number > 0"));
  }
}

}  // namespace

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
  {
    auto brakes = sim.sequence("brakes");
    if (!brakes.empty()) c.brakes.clear();
    for (config::YamlReader& b : brakes) {
      BrakeModel m{c.brake_stiffness, c.brake_damping, c.brake_torque_limit};
      b.read("stiffness", m.stiffness);
      b.read("damping", m.damping);
      b.read("torque_limit", m.torque_limit);
      check_brake(b, "stiffness", m.stiffness, false);
      check_brake(b, "damping", m.damping, true);
      check_brake(b, "torque_limit", m.torque_limit, false);
      b.finish();
      c.brakes.push_back(m);
    }
  }
  std::vector<double> tracked;
  const bool has_tracked = sim.has("tracked");
  if (has_tracked) {
    sim.read("tracked", tracked);
    if (tracked.empty()) sim.fail("tracked", "[] must name at least one joint");
    for (std::size_t i = 0; i < tracked.size(); ++i) {
      const double v = tracked[i];
      if (v != std::floor(v) || v < 1 || v > plant::kTable1Joints) {
        sim.fail("tracked", base::format_value(v) + " (element " + std::to_string(i) +
                                ") is not a joint of Table 1 (1..11)");
      }
      if (!plant::kTable1[static_cast<std::size_t>(v) - 1].active) {
        sim.fail("tracked", base::format_value(v) + " (element " + std::to_string(i) +
                                ") is a passive joint (η = 0 in Table 1): it has no drive");
      }
      for (std::size_t k = 0; k < i; ++k) {
        if (tracked[k] == v) {
          sim.fail("tracked",
                   base::format_value(v) + " (element " + std::to_string(i) + ") is listed twice");
        }
      }
    }
  }
  std::string passive;
  plant::PassiveMode passive_mode = plant::PassiveMode::kLocked;
  const bool has_passive = sim.has("passive");
  if (has_passive) {
    sim.read("passive", passive);
    if (!plant::parse(passive, passive_mode)) {
      sim.fail("passive", "'" + passive + "' is not one of locked, braked");
    }
  }
  sim.finish();
  if (!c.plant_file.empty()) {
    std::ifstream in(c.plant_file);
    if (!in) throw plant::PlantConfigError(c.plant_file + ": cannot open the plant configuration");
    std::stringstream text;
    text << in.rdbuf();
    c.plant_yaml = text.str();
    c.plant = plant::parse_plant_config(c.plant_yaml, c.plant_file);
  }
  // The overrides apply to the plant file's (or the built-in arm's) scenario: the shipped
  // whole-arm config drives the built-in arm without a file path of its own.
  if (has_tracked) {
    c.plant.scenario.tracked.clear();
    for (double v : tracked) c.plant.scenario.tracked.push_back(static_cast<int>(v));
  }
  if (has_passive) c.plant.scenario.passive = passive_mode;
  if (has_tracked || has_passive) {
    try {
      plant::validate(c.plant);
    } catch (const plant::PlantConfigError& e) {
      throw base::ConfigError(sim.path() + ": the plant with tracked/passive refused: " + e.what());
    }
  }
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
  if (!c.brakes.empty() && c.brakes.size() != joints) {
    throw base::ConfigError("hal.sim.brakes: " + std::to_string(c.brakes.size()) + " brakes for " +
                            std::to_string(joints) + " joints");
  }
  if (!c.initial_positions.empty() && c.initial_positions.size() != joints) {
    throw base::ConfigError(
        "hal.sim.initial_positions: " + std::to_string(c.initial_positions.size()) +
        " values for " + std::to_string(joints) + " joints");
  }
}

}  // namespace trocar::sim_bus
