#pragma once
/// @file
/// The whole configuration of one trocard process (one arm), loaded strictly from one YAML file.
///
/// Each joint is described once, in `joints:`; the loader splits it into the sections of the
/// control core, the trajectory follower and the safety supervisor, so a joint can never be
/// configured in one and forgotten in another.

#include <cstdint>
#include <string>

#include "trocar/canopen/canopen_bus.hpp"
#include "trocar/control/config.hpp"
#include "trocar/rt/rt_thread.hpp"
#include "trocar/safety/config.hpp"
#include "trocar/sim_bus/sim_bus.hpp"
#include "trocar/trajectory/limits.hpp"

namespace trocar::runtime {

/// Which HAL backend drives the joints.
enum class Backend : std::uint8_t { kSim = 0, kCanopen };

const char* to_string(Backend backend) noexcept;
bool parse(const std::string& text, Backend& out) noexcept;

/// What the daemon does when the DDS writer of the active trajectory loses liveliness (the client
/// crashed or was unplugged).
enum class ClientLostPolicy : std::uint8_t { kHold = 0, kContinue };

/// The DDS interface (section `dds:`).
struct DdsConfig {
  bool enabled = true;
  int domain_id = 0;
  /// Cyclone DDS XML config (path or file:// URI); empty: CYCLONEDDS_URI, else Cyclone defaults.
  std::string config;
  /// Publish every this many telemetry records as JointSetpoint/JointTelemetry (1: every tick).
  std::uint32_t telemetry_decimation = 1;
  /// ArmStatus publication period [s] (also on every state change).
  double status_period_s = 0.1;
  /// Deadline promised on the setpoint/telemetry streams [s] (clients notice a silent daemon).
  double stream_deadline_s = 0.1;
  /// Liveliness lease of the clients' trajectory writers the daemon expects [s].
  double client_lease_s = 0.5;
  ClientLostPolicy on_client_lost = ClientLostPolicy::kHold;
};

const char* to_string(ClientLostPolicy policy) noexcept;
bool parse(const std::string& text, ClientLostPolicy& out) noexcept;

/// How the controller's reference derivatives are timed against a sampled loop.
enum class ReferenceTiming : std::uint8_t {
  /// θ̇d, θ̈d of the trajectory at the tick.
  kInstant = 0,
  /// θ̇d = (θd(k) − θd(k−1))/T, the mean over the last tick — what a backward-difference
  /// (encoder) velocity measures, so ė compares like with like — and θ̈d ≈ θ̈d(k + T/2), the mean
  /// over the coming tick that the zero-order-held torque must produce. Without it ė carries a
  /// bias of (T/2)·θ̈d that feedback-error learning would learn to cancel (docs/BENCHMARKS.md).
  kSampled,
};

const char* to_string(ReferenceTiming timing) noexcept;
bool parse(const std::string& text, ReferenceTiming& out) noexcept;

/// The daemon's configuration (plain structs with defaults).
struct DaemonConfig {
  std::string arm_id = "arm0";  ///< names this arm on DDS and in logs.
  double period_s = 0.001;      ///< control period, 250 µs – 10 ms.
  rt::RtThreadConfig rt;        ///< control thread: SCHED_FIFO, affinity, mlockall, prefault.
  std::string log_level = "info";
  /// Directory of the learned-weight file (saved on clean stop, loaded at start); empty: none.
  std::string state_directory;
  /// Telemetry record every this many ticks (1: every tick).
  std::uint32_t telemetry_decimation = 1;
  /// Capacity of the RT → non-RT telemetry ring (records; power of two). The service thread
  /// drains it every cycle (≈ 1 ms), so 1024 records ride out a service stall of 1 s at 1 kHz
  /// with telemetry_decimation 1 (trocar-dds-bench: 0 dropped) for 1.4 MiB of locked memory;
  /// a longer stall drops records, counted in telemetry_dropped. (4096 cost 5.5 MiB.)
  std::size_t telemetry_ring = 1024;
  /// Whether the network keeps learning while tracking (adaptive mode).
  bool learning = true;
  ReferenceTiming reference_timing = ReferenceTiming::kSampled;

  Backend backend = Backend::kSim;
  sim_bus::SimBusConfig sim;
  /// Backend `canopen`: one CiA 402 drive per joint, drives[i] ↔ joints[i] (same names).
  canopen::CanopenBusConfig canopen;

  DdsConfig dds;

  control::ControllerConfig controller;  ///< joints filled from `joints`
  trajectory::TrajectoryLimits trajectory;
  safety::SupervisorConfig safety;

  /// Joint names in the daemon's order (same in every section).
  [[nodiscard]] std::vector<std::string> joint_names() const;
};

/// Parses a YAML document. @throws config::ConfigError (or the sections' ConfigError) naming the
/// source, key path and value.
DaemonConfig parse_daemon_config(const std::string& yaml_text, const std::string& source);
/// Reads a file and parses it.
DaemonConfig load_daemon_config(const std::string& path);
/// Cross-section consistency and every section's validate(). @throws on the first problem.
void validate(const DaemonConfig& config);
/// The documented default configuration as YAML (what --print-default-config prints): the sim
/// backend with the paper's end-effector joints 10 and 11 and the paper's adaptive gains.
std::string default_config_yaml();

}  // namespace trocar::runtime
