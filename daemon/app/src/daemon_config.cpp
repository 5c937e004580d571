#include "trocar/app/daemon_config.hpp"

#include <spdlog/spdlog.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "trocar/app/backends.hpp"
#include "trocar/base/config_error.hpp"
#include "trocar/config/yaml_reader.hpp"
#include "trocar/plant/model_adapter.hpp"
#include "trocar/plant/tool_tip.hpp"
#include "trocar_version.hpp"

namespace trocar::app {
namespace {

using config::YamlReader;

using runtime::ReferenceTiming;

bool parse_mode(const std::string& t, control::ControlMode& m) { return control::parse(t, m); }
bool parse_inputs(const std::string& t, control::NetworkInputs& m) { return control::parse(t, m); }
bool parse_timing(const std::string& t, ReferenceTiming& p) { return runtime::parse(t, p); }

void read_drnn(YamlReader r, control::DrnnConfig& d) {
  r.read("hidden", d.hidden);
  r.read_enum("inputs", d.inputs, &parse_inputs, "desired, measured");
  r.read("position_scale", d.position_scale);
  r.read("velocity_scale", d.velocity_scale);
  r.read("acceleration_scale", d.acceleration_scale);
  r.read("bias_input", d.bias_input);
  r.read("acceleration_filter_hz", d.acceleration_filter_hz);
  r.read("delta1", d.delta1);
  r.read("delta2", d.delta2);
  r.read("delta3", d.delta3);
  r.read("rate_safety", d.rate_safety);
  r.read("output_limit", d.output_limit);
  r.read("init_input_weight", d.init_input_weight);
  r.read("init_feedback_weight", d.init_feedback_weight);
  r.read("init_output_weight", d.init_output_weight);
  r.read("output_weight_limit", d.output_weight_limit);
  r.read("seed", d.seed);
  r.finish();
}

void read_joint(YamlReader r, DaemonConfig& c, std::size_t index) {
  r.require("name");
  control::JointControllerConfig jc;
  r.read("name", jc.name);
  r.read("kp", jc.kp);
  r.read("kd", jc.kd);
  r.read("kw", jc.kw);
  r.read("kv", jc.kv);
  jc.drnn.seed = index + 1;  // distinct initial weights per joint unless configured
  read_drnn(r.child("drnn"), jc.drnn);
  if (r.has("transmission")) {
    // A flexible joint (Spong): what deflection shaping needs. Validated with the controller.
    YamlReader t = r.child("transmission");
    t.require("stiffness");
    jc.transmission.flexible = true;
    t.read("stiffness", jc.transmission.stiffness);
    t.read("damping", jc.transmission.damping);
    t.read("compliance_rate", jc.transmission.compliance_rate);
    t.finish();
  }

  trajectory::JointLimits tl;
  tl.name = jc.name;
  safety::JointSafetyConfig sc;
  sc.name = jc.name;
  // What the supervisor checks against: the link-consistency check's K, and the |ω3| bound whose
  // reach it warns of (the box of drnn.output_weight_limit, or Theorem 1's own premise |ω3| < 1).
  sc.stiffness = jc.transmission.flexible ? jc.transmission.stiffness : 0.0;
  sc.output_weight_bound = jc.drnn.output_weight_limit > 0.0 ? jc.drnn.output_weight_limit : 1.0;
  {
    YamlReader l = r.child("limits");
    l.read("soft_min_position", tl.min_position);
    l.read("soft_max_position", tl.max_position);
    l.read("hard_min_position", sc.min_position);
    l.read("hard_max_position", sc.max_position);
    l.read("max_velocity", tl.max_velocity);
    l.read("max_acceleration", tl.max_acceleration);
    l.read("max_torque", sc.max_torque);
    l.finish();
    if (sc.min_position > tl.min_position || sc.max_position < tl.max_position) {
      throw base::ConfigError(
          l.path() + ": soft limits [" + base::format_value(tl.min_position) + ", " +
          base::format_value(tl.max_position) + "] must lie inside the hard limits [" +
          base::format_value(sc.min_position) + ", " + base::format_value(sc.max_position) + "]");
    }
  }
  jc.torque_limit = sc.max_torque;  // what anti-windup trains on
  r.read("path_tolerance", tl.path_tolerance);
  r.read("goal_tolerance", tl.goal_tolerance);
  r.read("following_error_window", sc.following_error_window);
  r.finish();
  c.controller.joints.push_back(jc);
  c.trajectory.joints.push_back(tl);
  c.safety.joints.push_back(sc);
}

DaemonConfig parse_root(const YAML::Node& root, const std::string& source) {
  DaemonConfig c;
  YamlReader r(root, "");
  r.read("arm_id", c.arm_id);
  r.read("period_s", c.period_s);
  r.read("log_level", c.log_level);
  r.read("state_directory", c.state_directory);
  r.read("telemetry_decimation", c.telemetry_decimation);
  r.read("telemetry_ring", c.telemetry_ring);
  r.read("learning", c.learning);
  r.read("deflection_compensation", c.controller.deflection_compensation);
  r.read("anti_windup", c.controller.anti_windup);
  r.read_enum("reference_timing", c.reference_timing, &parse_timing, "sampled, instant");
  control::ControlMode mode = control::ControlMode::kAdaptive;
  r.read_enum("mode", mode, &parse_mode, "pd, adaptive, computed_torque");
  {
    YamlReader rt = r.child("rt");
    rt.read("fifo", c.rt.fifo);
    rt.read("priority", c.rt.priority);
    std::vector<double> cpus;
    if (rt.has("cpus")) {
      rt.read("cpus", cpus);
      c.rt.cpus.clear();
      for (double v : cpus) {
        if (v != std::floor(v) || v < 0 || v > 1023) {
          rt.fail("cpus", base::format_value(v) + " is not a CPU index");
        }
        c.rt.cpus.push_back(static_cast<int>(v));
      }
    }
    rt.read("lock_memory", c.rt.lock_memory);
    rt.read("stack_prefault_bytes", c.rt.stack_prefault_bytes);
    rt.read("heap_prefault_bytes", c.rt.heap_prefault_bytes);
    rt.finish();
  }
  {
    YamlReader hal = r.child("hal");
    std::string choices = backend_choices();
    if (hal.has("backend")) {
      hal.read("backend", c.backend);
      if (find_backend(c.backend) == nullptr) {
        hal.fail("backend", "'" + c.backend + "' is not one of " + choices);
      }
    }
    for (const BackendEntry& b : backends()) b.read(hal.child(b.name), c);
    hal.finish();
  }
  bridge::read_config(r.child("dds"), c.dds);
  ros2::read_config(r.child("ros2"), c.ros2);
  {
    YamlReader m = r.child("model");
    m.read("file", c.model.file);
    m.finish();
    if (!c.model.file.empty()) c.model.plant = plant::load_plant_config(c.model.file);
  }
  {
    YamlReader t = r.child("trajectory");
    t.read("max_points", c.trajectory.max_points);
    t.read("goal_time_tolerance", c.trajectory.goal_time_tolerance);
    t.read("max_duration_s", c.trajectory.max_duration_s);
    t.read("submission_slots", c.trajectory.submission_slots);
    t.finish();
  }
  {
    YamlReader s = r.child("stream");
    s.read("deadline_s", c.stream.deadline_s);
    s.read("max_age_s", c.stream.max_age_s);
    s.read("max_lead_s", c.stream.max_lead_s);
    s.read("capture_tolerance", c.stream.capture_tolerance);
    s.read("interpolate_delay_s", c.stream.interpolate_delay_s);
    s.read("interpolate_bandwidth_hz", c.stream.interpolate_bandwidth_hz);
    s.read("ring", c.stream.ring);
    s.finish();
  }
  {
    YamlReader s = r.child("safety");
    s.read("following_error_timeout_cycles", c.safety.following_error_timeout_cycles);
    s.read("max_feedback_age_cycles", c.safety.max_feedback_age_cycles);
    s.read("max_consecutive_overruns", c.safety.max_consecutive_overruns);
    s.read("enable_timeout_cycles", c.safety.enable_timeout_cycles);
    s.read("quick_stop_cycles", c.safety.quick_stop_cycles);
    s.read("fault_reset_cycles", c.safety.fault_reset_cycles);
    s.read("mode_blend_cycles", c.safety.mode_blend_cycles);
    s.read("nn_guard_is_fault", c.safety.nn_guard_is_fault);
    s.read("link_consistency_tolerance", c.safety.link_consistency_tolerance);
    s.read("link_consistency_cycles", c.safety.link_consistency_cycles);
    s.finish();
  }
  r.require("joints");
  auto joints = r.sequence("joints");
  for (std::size_t i = 0; i < joints.size(); ++i) read_joint(joints[i], c, i);
  r.finish();

  c.controller.period_s = c.period_s;
  c.controller.mode = mode;
  c.controller.learning = c.learning;
  c.controller.sampled_reference = c.reference_timing == ReferenceTiming::kSampled;
  c.safety.initial_mode = mode;
  // The loop's ticks are the statistics windows the daemon publishes with each ArmStatus.
  c.stats_window_s = c.dds.status_period_s;
  c.sim.joint_names = c.joint_names();
  c.canopen.period_s = c.period_s;
  (void)source;
  return c;
}

// The model the config describes, mapped onto the loop's joints (see ModelConfig).
struct ResolvedModel {
  const plant::PlantConfig* plant = nullptr;  // nullptr: none
  std::string origin;                         // for messages: where the model comes from
  bool explicit_file = false;                 // model.file set (strict) or the sim's plant
  std::vector<int> tracked;                   // Table 1 number of each loop joint (loop order)
  std::string error;                          // why the joints do not map ("" when they do)
};

std::string model_joint_name(int n) { return "joint_" + std::to_string(n); }

std::string tracked_names(const plant::PlantConfig& p) {
  std::string s;
  for (int n : p.scenario.tracked) s += (s.empty() ? "" : ", ") + model_joint_name(n);
  return s;
}

ResolvedModel resolve_model(const DaemonConfig& c) {
  ResolvedModel m;
  if (!c.model.file.empty()) {
    m.plant = &c.model.plant;
    m.origin = "model.file '" + c.model.file + "'";
    m.explicit_file = true;
  } else if (c.backend == "sim") {
    m.plant = &c.sim.plant;
    m.origin = c.sim.plant_file.empty()
                   ? std::string("the sim plant (built-in default arm)")
                   : "the sim plant (hal.sim.plant_file '" + c.sim.plant_file + "')";
  } else {
    return m;
  }
  const plant::PlantConfig& p = *m.plant;
  const auto& joints = c.controller.joints;
  for (std::size_t i = 0; i < joints.size() && m.error.empty(); ++i) {
    const std::string key = "joints[" + std::to_string(i) + "].name";
    int found = 0;
    for (int n : p.scenario.tracked) {
      if (joints[i].name == model_joint_name(n)) found = n;
    }
    if (found == 0) {
      m.error = key + ": '" + joints[i].name + "' is not a joint of the model (" + m.origin +
                " tracks " + tracked_names(p) + ")";
    } else if (!m.explicit_file &&
               (i >= p.scenario.tracked.size() || p.scenario.tracked[i] != found)) {
      // The sim backend drives the plant's tracked joints in order whatever their names: a model
      // mapped by name would then describe another joint than the one the loop drives.
      m.error = key + ": '" + joints[i].name + "' is the loop's joint " + std::to_string(i) +
                " but " + m.origin + " drives " +
                (i < p.scenario.tracked.size() ? model_joint_name(p.scenario.tracked[i])
                                               : std::string("no joint")) +
                " there (hal.sim maps the loop's joints to the plant's tracked joints in order)";
    }
    m.tracked.push_back(found);
  }
  return m;
}

// What needs a model: computed torque as the initial law, or deflection shaping on a flexible
// joint. "" when nothing does, else the key and value that need it.
std::string model_need(const DaemonConfig& c) {
  if (c.controller.mode == control::ControlMode::kComputedTorque) return "mode: computed_torque";
  if (!c.controller.deflection_compensation) return "";
  for (std::size_t i = 0; i < c.controller.joints.size(); ++i) {
    if (c.controller.joints[i].transmission.flexible) {
      return "deflection_compensation: true (joints[" + std::to_string(i) + "] '" +
             c.controller.joints[i].name + "' has a transmission)";
    }
  }
  return "";
}

void validate_model(const DaemonConfig& c) {
  const ResolvedModel m = resolve_model(c);
  const std::string need = model_need(c);
  if (m.plant == nullptr) {
    if (!need.empty()) {
      throw base::ConfigError(need + " needs a dynamics model: set model.file (backend '" +
                              c.backend + "' has no default model)");
    }
    return;
  }
  if (!m.error.empty()) {
    // An explicit model must fit; the sim's own plant is only a default and applies where it fits.
    if (m.explicit_file) throw base::ConfigError(m.error);
    if (!need.empty()) throw base::ConfigError(need + " needs a dynamics model, but " + m.error);
    return;
  }
  for (std::size_t i = 0; i < c.controller.joints.size(); ++i) {
    const control::TransmissionConfig& t = c.controller.joints[i].transmission;
    const plant::TransmissionConfig& mt =
        m.plant->joints[static_cast<std::size_t>(m.tracked[i] - 1)].transmission;
    // Refused, not warned: shaping would put the motor τ/K off a link the model says the motor
    // holds rigidly (a link error of that size), and the link-consistency check would expect a
    // deflection that cannot be there. A config and a model that disagree on the joint's build
    // describe two different arms.
    if (t.flexible && !mt.flexible) {
      throw base::ConfigError("joints[" + std::to_string(i) + "].transmission: stiffness " +
                              base::format_value(t.stiffness) + " on '" +
                              c.controller.joints[i].name + "', which " + m.origin +
                              " says is rigid");
    }
  }
}

class ArmModels final : public runtime::LoopModels {
 public:
  explicit ArmModels(const plant::PlantConfig& p) : rigid_(p), link_(p, plant::link_side_model()) {
    model = &rigid_;
    link_model = &link_;
  }

 private:
  plant::RigidModelAdapter rigid_;
  plant::RigidModelAdapter link_;
};

}  // namespace

void validate(const DaemonConfig& c) {
  if (c.arm_id.empty() || c.arm_id.size() > 63) {
    throw base::ConfigError("arm_id: '" + c.arm_id + "' must have 1 to 63 characters");
  }
  static const char* kLevels[] = {"trace", "debug", "info", "warn", "error", "critical", "off"};
  bool level_ok = false;
  for (const char* l : kLevels) level_ok = level_ok || c.log_level == l;
  if (!level_ok) {
    throw base::ConfigError("log_level: '" + c.log_level +
                            "' is not one of trace, debug, info, warn, error, critical, off");
  }
  runtime::validate(static_cast<const runtime::LoopConfig&>(c));
  bridge::validate(c.dds);
  ros2::validate(c.ros2);  // with dds.enabled false the profile is off too (no participant)
  const BackendEntry* backend = find_backend(c.backend);
  if (backend == nullptr) {
    throw base::ConfigError("hal.backend: '" + c.backend + "' is not one of " + backend_choices());
  }
  backend->validate(c);
  validate_model(c);
}

DaemonConfig parse_daemon_config(const std::string& yaml_text, const std::string& source) {
  try {
    DaemonConfig c = parse_root(config::load_string(yaml_text, source), source);
    validate(c);
    return c;
  } catch (const base::ConfigError& e) {
    const std::string what = e.what();
    if (what.rfind(source + ":", 0) == 0) throw;
    throw base::ConfigError(source + ": " + what);
  } catch (const std::runtime_error& e) {  // the sections' own base::ConfigError types
    throw base::ConfigError(source + ": " + e.what());
  }
}

DaemonConfig load_daemon_config(const std::string& path) {
  return parse_daemon_config(read_config_text(path), path);
}

std::string read_config_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw base::ConfigError(path + ": cannot open");
  std::stringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw base::ConfigError(path + ": cannot read");
  return ss.str();
}

std::string version() { return TROCAR_VERSION; }

bridge::DaemonInfo daemon_info(const DaemonConfig& config, std::string config_source,
                               std::string config_yaml, std::string overrides) {
  bridge::DaemonInfo info;
  info.version = version();
  info.config_source = std::move(config_source);
  info.config_yaml = std::move(config_yaml);
  info.overrides = std::move(overrides);
  if (config.backend == "sim") {
    info.plant_source =
        config.sim.plant_file.empty() ? bridge::kBuiltInPlantSource : config.sim.plant_file;
    info.plant_yaml = config.sim.plant_yaml;
  }
  return info;
}

std::string weights_path(const DaemonConfig& config) {
  if (config.state_directory.empty()) return "";
  return (std::filesystem::path(config.state_directory) / (config.arm_id + ".weights")).string();
}

std::vector<std::string> passive_joint_names(const DaemonConfig& config) {
  std::vector<std::string> names;
  if (config.backend == "sim") {
    // As plant::Plant finds them: the passive rows of Table 1, free bodies only when braked.
    if (config.sim.plant.scenario.passive != plant::PassiveMode::kBraked) return names;
    for (int n = 1; n <= plant::kTable1Joints; ++n) {
      if (!plant::kTable1[static_cast<std::size_t>(n - 1)].active) {
        names.push_back(model_joint_name(n));
      }
    }
  } else if (config.backend == "canopen") {
    for (const canopen::CanBusConfig& bus : config.canopen.buses) {
      for (const canopen::EncoderNodeConfig& e : bus.encoders) names.push_back(e.joint);
    }
  }
  return names;
}

bridge::BridgeConfig bridge_config(const DaemonConfig& config) {
  bridge::BridgeConfig b;
  b.arm_id = config.arm_id;
  b.joint_names = config.joint_names();
  b.passive_joint_names = passive_joint_names(config);
  b.max_passive_age_cycles = config.safety.max_feedback_age_cycles;
  b.dds = config.dds;
  b.ros2 = config.ros2;
  return b;
}

ros2::ToolPoseFn make_tool_pose(const DaemonConfig& config) {
  const ResolvedModel m = resolve_model(config);
  if (m.plant == nullptr || !m.error.empty()) return {};
  // The chain's free joints: the loop's, in the loop's order, then each passive joint of the
  // model the bus reads (q's entry `from[i]` feeds the chain's joint i).
  std::vector<int> joints = m.tracked;
  std::vector<std::size_t> from(m.tracked.size());
  for (std::size_t i = 0; i < from.size(); ++i) from[i] = i;
  const std::vector<std::string> passive = passive_joint_names(config);
  for (std::size_t k = 0; k < passive.size(); ++k) {
    int found = 0;
    for (int n = 1; n <= plant::kTable1Joints; ++n) {
      if (!plant::kTable1[static_cast<std::size_t>(n - 1)].active &&
          passive[k] == model_joint_name(n)) {
        found = n;
      }
    }
    if (found == 0 || std::find(joints.begin(), joints.end(), found) != joints.end()) {
      spdlog::warn(
          "measured_cp: passive joint '{}' is not a passive joint of {} (or twice): the "
          "tool pose holds it at the model's hold position",
          passive[k], m.origin);
      continue;
    }
    joints.push_back(found);
    from.push_back(m.tracked.size() + k);
  }
  const std::size_t expected = m.tracked.size() + passive.size();
  auto tip = std::make_shared<plant::ToolTip>(*m.plant, std::move(joints));
  std::vector<double> chain(tip->tracked_joints().size(), 0.0);  // preallocated
  return [tip, from = std::move(from), chain = std::move(chain), expected](
             std::span<const double> q, ros2::Pose& out) mutable {
    if (q.size() != expected) return false;
    for (std::size_t i = 0; i < chain.size(); ++i) chain[i] = q[from[i]];
    const Eigen::Isometry3d t = tip->pose(chain);
    if (!t.translation().allFinite()) return false;
    const Eigen::Quaterniond r = Eigen::Quaterniond(t.rotation()).normalized();
    out = ros2::Pose{
        t.translation().x(), t.translation().y(), t.translation().z(), r.x(), r.y(), r.z(), r.w()};
    return true;
  };
}

std::unique_ptr<runtime::LoopModels> make_models(const DaemonConfig& config) {
  const ResolvedModel m = resolve_model(config);
  if (m.plant == nullptr || !m.error.empty()) return nullptr;
  // The model's free joints are the loop's, in the loop's order (Controller: joint i ↔ dof i).
  plant::PlantConfig p = *m.plant;
  p.scenario.tracked = m.tracked;
  return std::make_unique<ArmModels>(p);
}

std::string describe_models(const DaemonConfig& config) {
  const ResolvedModel m = resolve_model(config);
  if (m.plant == nullptr) return "none (no model.file, backend '" + config.backend + "')";
  if (!m.error.empty()) return "none (" + m.error + ")";
  std::string names;
  for (int n : m.tracked) names += (names.empty() ? "" : ", ") + model_joint_name(n);
  return "rigid + link-side model of " + names + " from " + m.origin;
}

std::unique_ptr<runtime::Service> make_service(const DaemonConfig& config) {
  validate(config);
  runtime::ServiceConfig s;
  s.arm_id = config.arm_id;
  s.backend = config.backend;
  s.weights_path = weights_path(config);
  runtime::LoopConfig loop = config;
  // The statistics windows follow the status period even when a caller changed it after parsing.
  loop.stats_window_s = config.dds.status_period_s;
  return std::make_unique<runtime::Service>(
      loop, s, [&config] { return make_bus(config); }, make_models(config));
}

}  // namespace trocar::app
