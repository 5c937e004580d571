#pragma once
/// @file
/// HAL backend `sim`: the simulated arm of trocar::plant stepped in-process, one control period
/// per write(). Each tracked joint behaves like a drive: it follows torque only when enabled; a
/// disabled (or faulted) joint is held by its brake, modelled as a stiff, torque-limited PD on the
/// position where the brake engaged; a quick stop brakes the same way.
///
/// Fault injection (for tests of the supervisor and the fault matrix) is set from any thread
/// through atomics and takes effect at the next RT call.

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "trocar/hal/joint_bus.hpp"
#include "trocar/plant/config.hpp"

namespace trocar::plant {
class Plant;
}

namespace trocar::sim_bus {

/// The holding brake of one joint's drive (engaged while the drive is not enabled).
struct BrakeModel {
  double stiffness = 200.0;   ///< [N·m/rad] or [N/m]
  double damping = 5.0;       ///< [N·m·s/rad] or [N·s/m]
  double torque_limit = 5.0;  ///< holding torque [N·m] or force [N]
};

/// Configuration of the sim backend.
struct SimBusConfig {
  /// Plant config file (YAML) the plant was read from (read_config reads it); empty: the
  /// documented default arm. Informational: SimBus uses `plant`.
  std::string plant_file;
  /// The text of plant_file exactly as read_config read it (empty without a file): what the
  /// daemon says it simulates (DaemonInfo.plant_yaml).
  std::string plant_yaml;
  /// The plant itself.
  plant::PlantConfig plant;
  /// Names of the tracked joints, in the plant's tracked order; empty: "joint_<n>" (Table 1 n).
  std::vector<std::string> joint_names;
  double brake_stiffness = 200.0;   ///< [N·m/rad] of the brake model
  double brake_damping = 5.0;       ///< [N·m·s/rad]
  double brake_torque_limit = 5.0;  ///< [N·m] holding torque of the brake
  /// One brake per tracked joint (in the plant's tracked order), replacing the three values
  /// above joint by joint: an arm whose column carries 140 N and whose wrist 0.2 N·m needs
  /// brakes of its joints' sizes. Empty: the values above on every joint.
  std::vector<BrakeModel> brakes;
  /// Initial link positions of the tracked joints (static equilibrium); empty: the hold pose.
  std::vector<double> initial_positions;
  /// Real-time physics: when the control loop misses periods (an overrun), the plant advances
  /// over them under the torque the drives held, as real hardware would, before the next cycle
  /// reads it (begin_cycle(): at most 19 such periods, kMaxCatchUpPeriods with the write's own).
  /// Every write steps one period in either mode, so the plant runs on the loop's period grid,
  /// the grid its telemetry is stamped on. Off: missed periods are not stepped (deterministic,
  /// for simulated-time tests).
  bool real_time = false;
  /// Count size [rad] of a link-side encoder on every flexible tracked joint (quantised like the
  /// motor encoder, independent of it: an injected motor-encoder offset does not move it); 0: no
  /// link encoder (hal::JointFeedback::has_link_position stays false).
  double link_encoder_resolution = 0.0;
};

/// The simulated joint bus.
class SimBus final : public hal::JointBus {
 public:
  /// real_time: at most this many plant periods stepped per cycle (the missed ones and the
  /// write's own); the missed periods beyond are dropped, and counted.
  static constexpr std::int64_t kMaxCatchUpPeriods = 20;

  /// @throws std::runtime_error (PlantConfigError) if the plant config is invalid.
  explicit SimBus(SimBusConfig config);
  ~SimBus() override;

  // lifecycle
  void configure() override;
  void activate() override;
  void deactivate() override;
  void shutdown() override;
  [[nodiscard]] const std::vector<std::string>& joint_names() const noexcept override {
    return names_;
  }

  // RT
  /// real_time: steps the plant over the periods since the last cycle's write that the loop
  /// missed, under the torque each enabled drive held (a braked joint's brake acts on). RT-safe.
  void begin_cycle(std::int64_t cycle_ns) noexcept override;
  hal::HalStatus read(std::span<hal::JointFeedback> feedback) noexcept override;
  hal::HalStatus write(std::span<const hal::JointCommand> command) noexcept override;

  /// Plant periods stepped over missed control periods (real_time only).
  [[nodiscard]] std::uint64_t catch_up_steps() const noexcept { return catch_up_steps_; }
  /// real_time: missed periods not stepped because a gap exceeded kMaxCatchUpPeriods.
  [[nodiscard]] std::uint64_t dropped_periods() const noexcept { return dropped_periods_; }
  /// Control period the plant was built for [s].
  [[nodiscard]] double period() const noexcept;
  /// The simulated plant (link-side truth for benchmarks and tests). Non-RT readers must not race
  /// the RT thread: read it only while the loop is stopped.
  [[nodiscard]] const plant::Plant& plant() const noexcept { return *plant_; }

  // --- fault injection (any thread) ---
  /// Puts joint j's drive into Fault with `code` (as an EMCY would report).
  void inject_drive_fault(int joint, std::uint16_t code) noexcept;
  /// Freezes joint j's feedback for `cycles` cycles (its age grows; 0 clears).
  void inject_stale_feedback(int joint, std::uint32_t cycles) noexcept;
  /// Adds `offset` to joint j's reported position from now on (an encoder jump).
  void inject_encoder_offset(int joint, double offset) noexcept;

  // --- passive joints (measured, never driven: hal::JointBus's passive channel) ---
  /// "joint_<n>" of each passive joint the plant simulates as a free body (plant scenario
  /// `passive: braked`; empty when they are locked), in Table 1 order.
  [[nodiscard]] const std::vector<std::string>& passive_joint_names() const noexcept override {
    return passive_names_;
  }
  /// Their joint-side encoder readings [rad], as of the last write(). Returns false (and writes
  /// nothing) unless positions has passive_joint_names().size() entries. RT-safe.
  bool read_passive(std::span<double> positions) const noexcept;
  /// The same readings through the HAL: each as of the last write() (the plant's state read()
  /// reports too), so always age 0 while active. RT-safe.
  hal::HalStatus read_passive(std::span<hal::PassiveFeedback> feedback) noexcept override;

 private:
  struct Drive {
    hal::DriveState state = hal::DriveState::kDisabled;
    hal::DriveRequest last_request = hal::DriveRequest::kDisable;
    double brake_position = 0.0;
    bool brake_latched = false;
    std::uint16_t fault_code = 0;
    hal::JointFeedback last;  // last fresh feedback (returned while frozen)
  };
  struct Injection {
    std::atomic<std::uint16_t> fault{0};
    std::atomic<std::uint32_t> stale{0};
    std::atomic<double> offset{0.0};
  };

  SimBusConfig config_;
  std::unique_ptr<plant::Plant> plant_;
  std::vector<std::string> names_;
  std::vector<std::string> passive_names_;
  std::vector<BrakeModel> brakes_;  // per tracked joint
  std::vector<Drive> drives_;
  std::unique_ptr<Injection[]> inject_;
  std::vector<double> torque_;
  std::vector<char> link_encoder_;  // per tracked joint: flexible and a link encoder configured
  // Tracked joint i's brake torque where the joint is now (its drive not enabled). RT-safe.
  [[nodiscard]] double brake_torque(std::size_t i) const noexcept;

  std::int64_t last_cycle_ns_ = 0;  ///< real_time: the last cycle's time (0: none yet)
  bool plant_fault_ = false;        ///< a step in begin_cycle() faulted (the next write says so)
  std::uint64_t catch_up_steps_ = 0;
  std::uint64_t dropped_periods_ = 0;
  bool active_ = false;
  bool configured_ = false;
};

}  // namespace trocar::sim_bus
