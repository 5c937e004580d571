#include "trocar/app/daemon_config.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "trocar/app/backends.hpp"
#include "trocar/base/config_error.hpp"
#include "trocar/config/yaml_reader.hpp"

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
  {
    YamlReader t = r.child("trajectory");
    t.read("max_points", c.trajectory.max_points);
    t.read("goal_time_tolerance", c.trajectory.goal_time_tolerance);
    t.read("max_duration_s", c.trajectory.max_duration_s);
    t.read("submission_slots", c.trajectory.submission_slots);
    t.finish();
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
  const BackendEntry* backend = find_backend(c.backend);
  if (backend == nullptr) {
    throw base::ConfigError("hal.backend: '" + c.backend + "' is not one of " + backend_choices());
  }
  backend->validate(c);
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
  std::ifstream in(path);
  if (!in) throw base::ConfigError(path + ": cannot open");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_daemon_config(ss.str(), path);
}

std::string weights_path(const DaemonConfig& config) {
  if (config.state_directory.empty()) return "";
  return (std::filesystem::path(config.state_directory) / (config.arm_id + ".weights")).string();
}

bridge::BridgeConfig bridge_config(const DaemonConfig& config) {
  bridge::BridgeConfig b;
  b.arm_id = config.arm_id;
  b.joint_names = config.joint_names();
  b.dds = config.dds;
  return b;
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
  return std::make_unique<runtime::Service>(loop, s, [&config] { return make_bus(config); });
}

}  // namespace trocar::app
