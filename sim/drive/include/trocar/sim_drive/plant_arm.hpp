#pragma once
/// @file
/// The project's simulated arm (trocar::plant, the same physics as the daemon's `sim` backend)
/// behind the drive emulator: one plant::Plant for all tracked joints, because joints 10 and 11
/// are coupled (eq 1's inertia matrix, gravity, Spong flexible transmissions, eqs 6–9), and one
/// JointModel view per tracked joint for the drive that moves it.
///
/// Stepping: each drive posts its joint's command (torque, or "brake") during a SYNC; the owner
/// (DriveGroup) steps the plant once with all of them, then the drives report the new encoder
/// readings in their TPDOs. A braked joint is held as a holding brake holds it: the rotor clamped
/// (a stiff, torque-limited PD on the motor angle where the brake engaged, with the transmission
/// spring's reaction), the link resting on the elastic transmission.

#include <memory>
#include <vector>

#include "trocar/plant/config.hpp"
#include "trocar/sim_drive/joint_model.hpp"

namespace trocar::plant {
class Plant;
struct FreeJoint;
}  // namespace trocar::plant

namespace trocar::sim_drive {

struct PlantArmOptions {
  plant::PlantConfig plant = plant::laparoscopic_arm_defaults();
  /// Rotor clamp [N·m/rad] and [N·m·s/rad]: with the rotor's 0.03 kg·m², 41 rad/s and well
  /// damped, and stable under a command held 4 ms (ω·T = 0.16).
  double brake_stiffness = 50.0;
  double brake_damping = 1.0;
  double brake_torque_limit = 5.0;  ///< [N·m]
  double max_substep = 1e-4;        ///< RK4 step bound [s]: substeps = ⌈period / max_substep⌉
};

class PlantArm {
 public:
  /// Builds the plant for the config's control period. @throws plant::PlantConfigError
  explicit PlantArm(PlantArmOptions options = {});
  ~PlantArm();
  PlantArm(const PlantArm&) = delete;
  PlantArm& operator=(const PlantArm&) = delete;

  /// Tracked joints (drives) of the plant, in the plant's tracked order.
  [[nodiscard]] int joint_count() const noexcept;
  /// A view of tracked joint i for one DriveEmulator; the arm must outlive it.
  [[nodiscard]] std::unique_ptr<JointModel> make_joint(int i);

  /// Some joint posted a command since the last step.
  [[nodiscard]] bool pending() const noexcept { return pending_; }
  /// Steps the plant one period `dt` with every joint's last command (a joint that posted
  /// nothing keeps its previous one). A `dt` other than the plant's control period rebuilds the
  /// plant for it, keeping the state (the master sets the period by SDO, 0x1006).
  void step(double dt);

  /// Rebuilds the plant for control period `dt` now (not at the next step), keeping the state.
  void set_period(double dt);

  [[nodiscard]] const plant::Plant& plant() const noexcept { return *plant_; }
  [[nodiscard]] double period() const noexcept;
  [[nodiscard]] std::uint64_t steps() const noexcept { return steps_; }
  /// Wall time spent in plant steps [ns]: total and the longest one (what a SYNC costs).
  [[nodiscard]] std::uint64_t step_ns_total() const noexcept { return step_ns_total_; }
  [[nodiscard]] std::uint64_t step_ns_max() const noexcept { return step_ns_max_; }

 private:
  friend class PlantJoint;
  struct Command {
    bool brake = true;
    double torque = 0.0;
    double brake_position = 0.0;
    bool brake_latched = false;
  };
  void rebuild(double period);

  PlantArmOptions options_;
  std::unique_ptr<plant::Plant> plant_;
  std::vector<Command> commands_;
  std::vector<const plant::FreeJoint*> joints_;  ///< tracked joint i's parameters, in plant_
  std::vector<double> torque_;
  bool pending_ = false;
  std::uint64_t steps_ = 0;
  std::uint64_t step_ns_total_ = 0;
  std::uint64_t step_ns_max_ = 0;
};

}  // namespace trocar::sim_drive
