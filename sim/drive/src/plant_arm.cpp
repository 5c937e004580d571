#include "trocar/sim_drive/plant_arm.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "trocar/plant/plant.hpp"

namespace trocar::sim_drive {

/// Tracked joint i of a PlantArm as one drive's JointModel. Reports what the drive's encoder
/// sees: the quantised motor-side position and its backward-difference velocity (as the sim
/// backend's feedback does), and the true link angle (the emulator quantises it for 0x60E4).
class PlantJoint final : public JointModel {
 public:
  PlantJoint(PlantArm& arm, int index) noexcept : arm_(arm), i_(index) {}
  void step(double torque, double /*dt*/) noexcept override {
    PlantArm::Command& c = arm_.commands_[static_cast<std::size_t>(i_)];
    c.brake = false;
    c.brake_latched = false;
    c.torque = std::isfinite(torque) ? torque : 0.0;
    arm_.pending_ = true;
  }
  void brake() noexcept override {
    PlantArm::Command& c = arm_.commands_[static_cast<std::size_t>(i_)];
    c.brake = true;
    arm_.pending_ = true;
  }
  [[nodiscard]] double position() const noexcept override {
    return arm_.plant_->measured_position(i_);
  }
  [[nodiscard]] double velocity() const noexcept override {
    return arm_.plant_->measured_velocity(i_);
  }
  [[nodiscard]] double link_position() const noexcept override {
    return arm_.plant_->link_position(i_);
  }

 private:
  PlantArm& arm_;
  int i_;
};

PlantArm::PlantArm(PlantArmOptions options) : options_(std::move(options)) {
  rebuild(options_.plant.integration.control_period);
  plant_->reset();
  commands_.assign(static_cast<std::size_t>(plant_->tracked_count()), Command{});
  torque_.assign(commands_.size(), 0.0);
}

PlantArm::~PlantArm() = default;

int PlantArm::joint_count() const noexcept { return plant_->tracked_count(); }

double PlantArm::period() const noexcept { return plant_->control_period(); }

std::unique_ptr<JointModel> PlantArm::make_joint(int i) {
  return std::make_unique<PlantJoint>(*this, i);
}

void PlantArm::rebuild(double period) {
  plant::PlantConfig c = options_.plant;
  c.integration.control_period = period;
  c.integration.substeps =
      std::max(1, static_cast<int>(std::ceil(period / options_.max_substep - 1e-9)));
  auto next = std::make_unique<plant::Plant>(c);
  if (plant_) next->set_state(plant_->state());  // same free joints: the state carries over
  plant_ = std::move(next);
  joints_.assign(static_cast<std::size_t>(plant_->tracked_count()), nullptr);
  for (const plant::FreeJoint& f : plant_->free_joints()) {
    if (f.tracked >= 0) joints_[static_cast<std::size_t>(f.tracked)] = &f;
  }
}

void PlantArm::set_period(double dt) {
  if (dt > 0.0 && std::abs(dt - plant_->control_period()) > 1e-9) rebuild(dt);
}

void PlantArm::step(double dt) {
  set_period(dt);
  for (std::size_t i = 0; i < commands_.size(); ++i) {
    Command& c = commands_[i];
    const int j = static_cast<int>(i);
    if (!c.brake) {
      torque_[i] = c.torque;
      continue;
    }
    // A holding brake clamps the rotor, not the link: a stiff PD on the motor angle where the
    // brake engaged (collocated, so it stays stable however soft the transmission), plus the
    // transmission spring's reaction so that the rotor does not wind up while the link swings on
    // it. A link-side PD through the elastic transmission (the previous model) is non-collocated:
    // at 4 ms per command it oscillated and let joint 10 fall (-5.5 rad/s after 5 s braked).
    const double m = plant_->motor_position(j);
    const double md = plant_->motor_velocity(j);
    if (!c.brake_latched) {
      c.brake_position = m;
      c.brake_latched = true;
    }
    double t = options_.brake_stiffness * (c.brake_position - m) - options_.brake_damping * md;
    const plant::FreeJoint& f = *joints_[i];
    if (f.flexible >= 0) {
      t += f.stiffness * (m - plant_->link_position(j)) +
           f.damping * (md - plant_->link_velocity(j));
    }
    torque_[i] = std::clamp(t, -options_.brake_torque_limit, options_.brake_torque_limit);
  }
  const auto t0 = std::chrono::steady_clock::now();
  static_cast<void>(plant_->step(torque_));
  const auto ns =
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - t0)
          .count();
  step_ns_total_ += static_cast<std::uint64_t>(ns);
  step_ns_max_ = std::max(step_ns_max_, static_cast<std::uint64_t>(ns));
  pending_ = false;
  ++steps_;
}

}  // namespace trocar::sim_drive
