#include "trocar/sim_drive/drive_group.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace trocar::sim_drive {

DriveEmulator& DriveGroup::add(const DriveEmulatorConfig& config) {
  std::unique_ptr<JointModel> joint;
  if (arm_) {
    const int i = static_cast<int>(drives_.size());
    if (i >= arm_->joint_count()) {
      throw std::invalid_argument("drive emulator: node " + std::to_string(config.node_id) +
                                  ": the plant tracks only " + std::to_string(arm_->joint_count()) +
                                  " joints");
    }
    joint = arm_->make_joint(i);
  }
  drives_.push_back(std::make_unique<DriveEmulator>(config, std::move(joint)));
  drives_.back()->set_deferred_sync(arm_ != nullptr);
  return *drives_.back();
}

DriveEmulator* DriveGroup::find(std::uint8_t node_id) noexcept {
  for (auto& d : drives_) {
    if (d->node_id() == node_id) return d.get();
  }
  return nullptr;
}

void DriveGroup::power_on(Nanos now, Transport& tx) {
  for (auto& d : drives_) d->power_on(now, tx);
}

void DriveGroup::handle(const Frame& frame, Nanos now, Transport& tx) {
  for (auto& d : drives_) d->handle(frame, now, tx);
  if (!arm_) return;
  // Build the plant for the master's period as soon as it is configured (SDO 0x1006 at boot), so
  // that the first SYNCs are not slowed by the allocation.
  if (!drives_.empty() && drives_.front()->cycle_period_us() != 0) {
    arm_->set_period(drives_.front()->cycle_period_us() * 1e-6);
  }
  double dt = 0.0;
  bool synced = false;
  for (auto& d : drives_) {
    if (d->sync_pending()) {
      synced = true;
      dt = d->sync_period();
    }
  }
  if (!synced) return;
  // Real drives move in wall-clock time: a SYNC that comes late finds the joint where the torque
  // of the previous SYNC took it over the whole gap. Step the periods that really elapsed since
  // the previous SYNC (rounded, at least one), as the daemon's loop times its derivatives over
  // the elapsed tick and as the sim backend's real_time mode does, so that a stretched period is
  // the same plant for both; at most kMaxCatchUpPeriods before the drives answer (a longer gap
  // is a stall of the emulator's own host: the rest is dropped and counted).
  // The reference is the last step, a SYNC's or a free quick-stop step's (never counted twice).
  int periods = 1;
  if (stepped_ && dt > 0.0) {
    const double elapsed = std::chrono::duration<double>(now - last_free_step_).count() / dt;
    const long long owed = std::max(1LL, std::llround(elapsed));
    periods = static_cast<int>(std::min(owed, static_cast<long long>(kMaxCatchUpPeriods)));
    dropped_periods_ += static_cast<std::uint64_t>(owed - periods);
  }
  stepped_ = true;
  for (int k = 0; k < periods; ++k) arm_->step(dt);
  catch_up_steps_ += static_cast<std::uint64_t>(periods - 1);
  last_free_step_ = now;
  for (auto& d : drives_) d->finish_sync(tx);
}

void DriveGroup::tick(Nanos now, Transport& tx) {
  for (auto& d : drives_) d->tick(now, tx);
  // Quick-stop ramps without SYNC post torques from tick(): step at the plant's own period.
  if (arm_ && arm_->pending() &&
      now - last_free_step_ >= std::chrono::duration<double>(arm_->period())) {
    arm_->step(arm_->period());
    last_free_step_ = now;
    stepped_ = true;
  }
}

}  // namespace trocar::sim_drive
