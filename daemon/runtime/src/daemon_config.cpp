#include "trocar/runtime/daemon_config.hpp"

#include <cmath>
#include <fstream>
#include <sstream>

#include "trocar/config/yaml_reader.hpp"
#include "trocar/dds/domain.hpp"
#include "trocar/plant/config.hpp"

namespace trocar::runtime {
namespace {

using config::ConfigError;
using config::YamlReader;

std::string fmt(double v) {
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

bool parse_mode(const std::string& t, control::ControlMode& m) { return control::parse(t, m); }
bool parse_inputs(const std::string& t, control::NetworkInputs& m) { return control::parse(t, m); }
bool parse_backend(const std::string& t, Backend& b) { return parse(t, b); }
bool parse_policy(const std::string& t, ClientLostPolicy& p) { return parse(t, p); }
bool parse_timing(const std::string& t, ReferenceTiming& p) { return parse(t, p); }
bool parse_op_mode(const std::string& t, canopen::OperationMode& m) {
  if (t == "cst") {
    m = canopen::OperationMode::kCyclicSynchronousTorque;
  } else if (t == "csp") {
    m = canopen::OperationMode::kCyclicSynchronousPosition;
  } else {
    return false;
  }
  return true;
}

// Reads an unsigned value that must fit in T (uint8_t, uint16_t).
template <class T>
void read_small(YamlReader& r, const char* key, T& out, std::uint32_t max) {
  std::uint32_t v = out;
  r.read(key, v);
  if (v > max) r.fail(key, std::to_string(v) + " must be <= " + std::to_string(max));
  out = static_cast<T>(v);
}

void read_canopen(YamlReader c, canopen::CanopenBusConfig& b) {
  c.read("interface", b.interface);
  c.read("fd", b.fd);
  c.read("bit_rate", b.bit_rate);
  c.read("max_bus_load", b.max_bus_load);
  c.read_enum("mode", b.mode, &parse_op_mode, "cst, csp");
  read_small(c, "master_node_id", b.master_node_id, 127);
  read_small(c, "master_heartbeat_ms", b.master_heartbeat_ms, 65535);
  read_small(c, "drive_consumer_timeout_ms", b.drive_consumer_timeout_ms, 65535);
  read_small(c, "drive_heartbeat_ms", b.drive_heartbeat_ms, 65535);
  read_small(c, "heartbeat_timeout_ms", b.heartbeat_timeout_ms, 65535);
  int quick_stop = b.quick_stop_option, abort_connection = b.abort_connection_option;
  c.read("quick_stop_option", quick_stop);
  c.read("abort_connection_option", abort_connection);
  if (quick_stop < -32768 || quick_stop > 32767) c.fail("quick_stop_option", "out of range");
  if (abort_connection < -32768 || abort_connection > 32767) {
    c.fail("abort_connection_option", "out of range");
  }
  b.quick_stop_option = static_cast<std::int16_t>(quick_stop);
  b.abort_connection_option = static_cast<std::int16_t>(abort_connection);
  c.read("stale_fault_cycles", b.stale_fault_cycles);
  std::uint32_t sdo_ms = static_cast<std::uint32_t>(b.sdo_timeout.count());
  std::uint32_t boot_ms = static_cast<std::uint32_t>(b.boot_timeout.count());
  c.read("sdo_timeout_ms", sdo_ms);
  c.read("boot_timeout_ms", boot_ms);
  b.sdo_timeout = std::chrono::milliseconds(sdo_ms);
  b.boot_timeout = std::chrono::milliseconds(boot_ms);
  for (YamlReader d : c.sequence("drives")) {
    canopen::DriveConfig dc;
    d.require("joint");
    d.require("node_id");
    d.read("joint", dc.name);
    read_small(d, "node_id", dc.node_id, 127);
    d.read("counts_per_unit", dc.counts_per_unit);
    d.read("velocity_counts_per_unit", dc.velocity_counts_per_unit);
    d.read("rated_torque", dc.rated_torque);
    read_small(d, "max_torque_permille", dc.max_torque_permille, 65535);
    d.read("position_range", dc.position_range);
    d.read("max_velocity", dc.max_velocity);
    d.finish();
    b.drives.push_back(dc);
  }
  c.finish();
}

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
      throw ConfigError(l.path() + ": soft limits [" + fmt(tl.min_position) + ", " +
                        fmt(tl.max_position) + "] must lie inside the hard limits [" +
                        fmt(sc.min_position) + ", " + fmt(sc.max_position) + "]");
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
          rt.fail("cpus", fmt(v) + " is not a CPU index");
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
    hal.read_enum("backend", c.backend, &parse_backend, "sim, canopen");
    YamlReader sim = hal.child("sim");
    sim.read("plant_file", c.sim.plant_file);
    sim.read("brake_stiffness", c.sim.brake_stiffness);
    sim.read("brake_damping", c.sim.brake_damping);
    sim.read("brake_torque_limit", c.sim.brake_torque_limit);
    sim.read("initial_positions", c.sim.initial_positions);
    sim.read("real_time", c.sim.real_time);
    sim.read("link_encoder_resolution", c.sim.link_encoder_resolution);
    if (c.sim.link_encoder_resolution < 0.0) {
      throw ConfigError(sim.path() +
                        ".link_encoder_resolution: " + fmt(c.sim.link_encoder_resolution) +
                        " must be a finite number >= 0 (0: no link encoder)");
    }
    sim.finish();
    read_canopen(hal.child("canopen"), c.canopen);
    hal.finish();
  }
  {
    YamlReader d = r.child("dds");
    d.read("enabled", c.dds.enabled);
    d.read("domain_id", c.dds.domain_id);
    d.read("config", c.dds.config);
    d.read("telemetry_decimation", c.dds.telemetry_decimation);
    d.read("status_period_s", c.dds.status_period_s);
    d.read("stream_deadline_s", c.dds.stream_deadline_s);
    d.read("client_lease_s", c.dds.client_lease_s);
    d.read_enum("on_client_lost", c.dds.on_client_lost, &parse_policy, "hold, continue");
    d.finish();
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
  switch (mode) {
    case control::ControlMode::kPd:
      c.safety.initial_mode = safety::Mode::kPd;
      break;
    case control::ControlMode::kAdaptive:
      c.safety.initial_mode = safety::Mode::kAdaptive;
      break;
    case control::ControlMode::kComputedTorque:
      c.safety.initial_mode = safety::Mode::kComputedTorque;
      break;
  }
  c.sim.joint_names = c.joint_names();
  c.canopen.period_s = c.period_s;
  (void)source;
  return c;
}

}  // namespace

const char* to_string(Backend backend) noexcept {
  switch (backend) {
    case Backend::kSim:
      return "sim";
    case Backend::kCanopen:
      return "canopen";
  }
  return "invalid";
}

bool parse(const std::string& text, Backend& out) noexcept {
  if (text == "sim") {
    out = Backend::kSim;
  } else if (text == "canopen") {
    out = Backend::kCanopen;
  } else {
    return false;
  }
  return true;
}

const char* to_string(ReferenceTiming timing) noexcept {
  return timing == ReferenceTiming::kSampled ? "sampled" : "instant";
}

bool parse(const std::string& text, ReferenceTiming& out) noexcept {
  if (text == "sampled") {
    out = ReferenceTiming::kSampled;
  } else if (text == "instant") {
    out = ReferenceTiming::kInstant;
  } else {
    return false;
  }
  return true;
}

const char* to_string(ClientLostPolicy policy) noexcept {
  return policy == ClientLostPolicy::kHold ? "hold" : "continue";
}

bool parse(const std::string& text, ClientLostPolicy& out) noexcept {
  if (text == "hold") {
    out = ClientLostPolicy::kHold;
  } else if (text == "continue") {
    out = ClientLostPolicy::kContinue;
  } else {
    return false;
  }
  return true;
}

std::vector<std::string> DaemonConfig::joint_names() const {
  std::vector<std::string> names;
  for (const auto& j : controller.joints) names.push_back(j.name);
  return names;
}

void validate(const DaemonConfig& c) {
  if (c.arm_id.empty() || c.arm_id.size() > 63) {
    throw ConfigError("arm_id: '" + c.arm_id + "' must have 1 to 63 characters");
  }
  if (!(c.period_s >= 250e-6 && c.period_s <= 10e-3)) {
    throw ConfigError("period_s: " + fmt(c.period_s) + " must be in [0.00025, 0.01] s");
  }
  if (c.telemetry_decimation < 1) {
    throw ConfigError("telemetry_decimation: 0 must be >= 1");
  }
  // Upper bounds keep the preallocation possible: a config is refused here with its key, never
  // by bad_alloc at start (fuzz finding F4).
  if (c.telemetry_ring < 16 || c.telemetry_ring > 65536 ||
      (c.telemetry_ring & (c.telemetry_ring - 1)) != 0) {
    throw ConfigError("telemetry_ring: " + std::to_string(c.telemetry_ring) +
                      " must be a power of two in [16, 65536]");
  }
  {
    constexpr double kMaxPlanBytes = 256.0 * 1024 * 1024;
    // Per plan and joint: a knot (3 doubles) and a segment (7 doubles) per point.
    const double bytes = static_cast<double>(c.trajectory.max_points) *
                         static_cast<double>(c.trajectory.submission_slots) *
                         static_cast<double>(c.controller.joints.size()) * 10.0 * sizeof(double);
    if (bytes > kMaxPlanBytes) {
      throw ConfigError("trajectory: max_points " + std::to_string(c.trajectory.max_points) +
                        " × submission_slots " + std::to_string(c.trajectory.submission_slots) +
                        " × " + std::to_string(c.controller.joints.size()) + " joints needs " +
                        std::to_string(static_cast<long long>(bytes / (1024 * 1024))) +
                        " MiB of trajectory storage, at most 256 MiB");
    }
  }
  static const char* kLevels[] = {"trace", "debug", "info", "warn", "error", "critical", "off"};
  bool level_ok = false;
  for (const char* l : kLevels) level_ok = level_ok || c.log_level == l;
  if (!level_ok) {
    throw ConfigError("log_level: '" + c.log_level +
                      "' is not one of trace, debug, info, warn, error, critical, off");
  }
  rt::validate(c.rt, "rt");
  control::validate(c.controller, "");
  trajectory::validate(c.trajectory, "trajectory");
  safety::validate(c.safety, "safety");
  if (c.dds.domain_id < 0 || c.dds.domain_id > dds::kMaxDomainId) {
    throw ConfigError("dds.domain_id: " + std::to_string(c.dds.domain_id) + " must be in [0, " +
                      std::to_string(dds::kMaxDomainId) + "]");
  }
  if (c.dds.telemetry_decimation < 1) throw ConfigError("dds.telemetry_decimation: 0 must be >= 1");
  if (!(c.dds.status_period_s >= 0.001 && c.dds.status_period_s <= 10.0)) {
    throw ConfigError("dds.status_period_s: " + fmt(c.dds.status_period_s) +
                      " must be in [0.001, 10] s");
  }
  if (!(c.dds.stream_deadline_s > 0.0 && c.dds.stream_deadline_s <= 60.0)) {
    throw ConfigError("dds.stream_deadline_s: " + fmt(c.dds.stream_deadline_s) +
                      " must be in (0, 60] s");
  }
  if (!(c.dds.client_lease_s > 0.0 && c.dds.client_lease_s <= 60.0)) {
    throw ConfigError("dds.client_lease_s: " + fmt(c.dds.client_lease_s) + " must be in (0, 60] s");
  }
  if (c.backend == Backend::kCanopen) {
    if (c.canopen.drives.size() != c.controller.joints.size()) {
      throw ConfigError("hal.canopen.drives: " + std::to_string(c.canopen.drives.size()) +
                        " drives for " + std::to_string(c.controller.joints.size()) + " joints");
    }
    for (std::size_t i = 0; i < c.canopen.drives.size(); ++i) {
      if (c.canopen.drives[i].name != c.controller.joints[i].name) {
        throw ConfigError("hal.canopen.drives[" + std::to_string(i) + "].joint: '" +
                          c.canopen.drives[i].name + "' must be '" + c.controller.joints[i].name +
                          "' (drives in the order of joints)");
      }
    }
    try {
      canopen::validate(c.canopen);
    } catch (const std::exception& e) {
      throw ConfigError(std::string("hal.canopen.") + e.what());
    }
  }
  if (c.backend == Backend::kSim) {
    const plant::PlantConfig p =
        c.sim.plant_file.empty() ? c.sim.plant : plant::load_plant_config(c.sim.plant_file);
    if (p.scenario.tracked.size() != c.controller.joints.size()) {
      throw ConfigError("joints: " + std::to_string(c.controller.joints.size()) +
                        " joints configured but the plant tracks " +
                        std::to_string(p.scenario.tracked.size()));
    }
    if (std::abs(p.integration.control_period - c.period_s) > 1e-12) {
      throw ConfigError("period_s: " + fmt(c.period_s) +
                        " differs from the plant's control_period " +
                        fmt(p.integration.control_period));
    }
    if (!c.sim.initial_positions.empty() &&
        c.sim.initial_positions.size() != c.controller.joints.size()) {
      throw ConfigError(
          "hal.sim.initial_positions: " + std::to_string(c.sim.initial_positions.size()) +
          " values for " + std::to_string(c.controller.joints.size()) + " joints");
    }
  }
}

DaemonConfig parse_daemon_config(const std::string& yaml_text, const std::string& source) {
  try {
    DaemonConfig c = parse_root(config::load_string(yaml_text, source), source);
    validate(c);
    return c;
  } catch (const ConfigError& e) {
    const std::string what = e.what();
    if (what.rfind(source + ":", 0) == 0) throw;
    throw ConfigError(source + ": " + what);
  } catch (const std::runtime_error& e) {  // the sections' own ConfigError types
    throw ConfigError(source + ": " + e.what());
  }
}

DaemonConfig load_daemon_config(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path + ": cannot open");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_daemon_config(ss.str(), path);
}

}  // namespace trocar::runtime
