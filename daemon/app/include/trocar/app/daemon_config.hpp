#pragma once
/// @file
/// The whole configuration of one trocard process (one arm), loaded strictly from one YAML file.
///
/// Each joint is described once, in `joints:`; the loader splits it into the sections of the
/// control core, the trajectory follower and the safety supervisor, so a joint can never be
/// configured in one and forgotten in another. Each other section is read and checked by the
/// component that uses it: `hal.<backend>` by the backend (backends.hpp), `dds` by the bridge.

#include <memory>
#include <string>
#include <vector>

#include "trocar/bridge/daemon_info.hpp"
#include "trocar/bridge/dds_config.hpp"
#include "trocar/canopen/canopen_bus.hpp"
#include "trocar/plant/config.hpp"
#include "trocar/ros2/ros2_profile.hpp"
#include "trocar/runtime/loop_config.hpp"
#include "trocar/runtime/service.hpp"
#include "trocar/sim_bus/sim_bus.hpp"

namespace trocar::app {

/// Section `model`: the arm's dynamics model, read once at start. The composition root builds
/// from it the rigid model of computed torque and the link-side model of deflection shaping (as
/// `trocar-bench paper` does). Its joints are the plant's tracked joints, named `joint_<n>` (Table
/// 1 number n); each configured joint must be one of them (any order, any subset: the others are
/// held at the plant's hold pose).
struct ModelConfig {
  /// A plant file (sim/plant format) describing the arm; empty: the sim backend's own plant
  /// (hal.sim.plant_file, or the built-in default arm), and no model on canopen.
  std::string file;
  /// The plant read from `file` (meaningful only when `file` is set).
  plant::PlantConfig plant;
};

/// The daemon's configuration (plain structs with defaults): what the control loop needs
/// (runtime::LoopConfig: period, RT thread, controller, trajectory, safety, telemetry) and what
/// the process around it needs (identity, logging, state, the HAL backend, DDS).
struct DaemonConfig : runtime::LoopConfig {
  std::string arm_id = "arm0";  ///< names this arm on DDS and in logs.
  std::string log_level = "info";
  /// Directory of the learned-weight file (saved on clean stop, loaded at start); empty: none.
  std::string state_directory;

  /// The HAL backend's name (`hal.backend`, one of backends.hpp's registry).
  std::string backend = "sim";
  /// Section `hal.sim` (backend `sim`).
  sim_bus::SimBusConfig sim;
  /// Section `hal.canopen` (backend `canopen`): one CiA 402 drive per joint, drives[i] ↔
  /// joints[i] (same names).
  canopen::CanopenBusConfig canopen;

  bridge::DdsConfig dds;
  /// Section `ros2`: the ROS 2 / CRTK profile beside the native DDS topics.
  ros2::Ros2Config ros2;
  /// Section `model`.
  ModelConfig model;
};

/// Parses a YAML document. @throws base::ConfigError (or the sections' base::ConfigError) naming
/// the source, key path and value.
DaemonConfig parse_daemon_config(const std::string& yaml_text, const std::string& source);
/// Reads a file and parses it.
DaemonConfig load_daemon_config(const std::string& path);
/// A config file's text, whole (what load_daemon_config() parses; read once, so the daemon can
/// parse and report the same bytes). @throws base::ConfigError if it cannot be read.
std::string read_config_text(const std::string& path);
/// trocard's version (TROCAR_VERSION: the project version of the build).
std::string version();
/// What this daemon runs, for trocar/v1/daemon_info: the version, the config's source and text
/// as given, the command line's overrides, and the sim plant's file and text (the built-in arm:
/// its name and no text; hardware: neither). The weights fields stay for the service to fill.
bridge::DaemonInfo daemon_info(const DaemonConfig& config, std::string config_source,
                               std::string config_yaml, std::string overrides);
/// Cross-section consistency and every section's validate(). @throws on the first problem.
void validate(const DaemonConfig& config);
/// The documented default configuration as YAML (what --print-default-config prints): the sim
/// backend with the paper's end-effector joints 10 and 11 and the paper's adaptive gains.
std::string default_config_yaml();
/// The second shipped config as YAML (daemon/app/config/trocard-sim-arm.yaml, what
/// --print-sim-arm-config prints): the sim backend with every actuated joint of the arm (1-3,
/// 7-11) under PD + DRNN and the passive joints 4-6 simulated on their brakes.
std::string sim_arm_config_yaml();

/// The learned-weight file of the config ("" without a state directory).
std::string weights_path(const DaemonConfig& config);
/// The passive joints the config's backend measures, in the order its bus reports them
/// (hal::JointBus::passive_joint_names()): sim, the plant's free passive joints "joint_<n>"
/// (scenario `passive: braked`; none when locked); canopen, every bus's `encoders` joints in
/// `buses` order. Known from the config, so the bridge can be built before the bus exists.
std::vector<std::string> passive_joint_names(const DaemonConfig& config);
/// What the DDS bridge of this arm needs (passive joints: passive_joint_names(), their bound the
/// supervisor's safety.max_feedback_age_cycles).
bridge::BridgeConfig bridge_config(const DaemonConfig& config);
/// The tool tip's pose from the Table 1 forward kinematics of this arm's model (the plant
/// make_models() uses, its tracked joints = the loop's), for the ROS 2 profile's measured_cp;
/// empty when the config has no model. Its `q` is the loop's joints, then passive_joint_names():
/// each passive joint named "joint_<n>" of a passive joint of the model is set from its reading;
/// any other stays at the model's hold position (as every passive joint did before the loop read
/// them), which the log says. @throws std::runtime_error if the model cannot be built.
ros2::ToolPoseFn make_tool_pose(const DaemonConfig& config);
/// The dynamics models of this arm (computed torque's rigid model and deflection shaping's
/// link-side model, mapped to the loop's joints), or nullptr when the config has none: no
/// `model.file` and a backend without a default, or the sim plant's joints do not match the loop's
/// and nothing needs a model (validate() refuses a config that needs one it cannot have).
/// @throws std::runtime_error (plant::PlantConfigError) if the model cannot be built.
std::unique_ptr<runtime::LoopModels> make_models(const DaemonConfig& config);
/// What make_models() builds, for the log: "rigid + link-side model of joint_10, joint_11 from
/// the sim plant (built-in default arm)", or "none (...)".
std::string describe_models(const DaemonConfig& config);
/// The service of this arm: the backend the config names, the loop and its models. @throws
/// std::runtime_error with the reason.
std::unique_ptr<runtime::Service> make_service(const DaemonConfig& config);

}  // namespace trocar::app
