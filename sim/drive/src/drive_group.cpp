#include "trocar/sim_drive/drive_group.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace trocar::sim_drive {

DriveEmulator& DriveGroup::add(const DriveEmulatorConfig& config) {
  std::unique_ptr<JointModel> joint;
  if (arm_) {
    const int i = tracked_;
    if (i >= arm_->joint_count()) {
      throw std::invalid_argument("drive emulator: node " + std::to_string(config.node_id) +
                                  ": the plant tracks only " + std::to_string(arm_->joint_count()) +
                                  " joints");
    }
    joint = arm_->make_joint(i);
    ++tracked_;
  }
  drives_.push_back(std::make_unique<DriveEmulator>(config, std::move(joint)));
  drives_.back()->set_deferred_sync(arm_ != nullptr);
  return *drives_.back();
}

DriveEmulator& DriveGroup::add_encoder(const DriveEmulatorConfig& config) {
  DriveEmulatorConfig c = config;
  c.encoder = true;
  drives_.push_back(std::make_unique<DriveEmulator>(c, nullptr));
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
  // of the previous SYNC took it over the whole gap. The plant keeps its own clock (plant_clock_:
  // the SYNC time it has been stepped for) and steps the whole periods the wall clock is ahead of
  // it, at least one per SYNC: over any stretch it steps the periods that really elapsed. (The
  // sim backend is told the loop's grid time of each cycle and steps exactly the missed periods;
  // a drive on a bus knows only when SYNC came, as a real one does.) At most kMaxCatchUpPeriods
  // before the drives answer (a longer gap
  // is a stall of the emulator's own host: the rest is dropped and counted, and the clock
  // restarts at this SYNC).
  // Rounding each SYNC's own gap instead stepped a late SYNC twice and the on-time one after it
  // once again: a period of physics the master never commanded per late SYNC, without bound (in
  // a loaded guest 15 % more plant periods than SYNCs, and the joints' tracking ran away).
  int periods = 1;
  if (stepped_ && dt > 0.0) {
    const double elapsed = std::chrono::duration<double>(now - plant_clock_).count() / dt;
    const long long owed = std::llround(elapsed);
    periods = static_cast<int>(std::clamp(owed, 1LL, static_cast<long long>(kMaxCatchUpPeriods)));
    if (owed > kMaxCatchUpPeriods) {
      dropped_periods_ += static_cast<std::uint64_t>(owed - periods);
      plant_clock_ = now;
    } else {
      plant_clock_ +=
          std::chrono::duration_cast<Nanos>(std::chrono::duration<double>(periods * dt));
    }
  } else {
    plant_clock_ = now;
  }
  stepped_ = true;
  for (int k = 0; k < periods; ++k) arm_->step(dt);
  catch_up_steps_ += static_cast<std::uint64_t>(periods - 1);
  for (auto& d : drives_) d->finish_sync(tx);
}

void DriveGroup::tick(Nanos now, Transport& tx) {
  for (auto& d : drives_) d->tick(now, tx);
  // Quick-stop ramps without SYNC post torques from tick(): step at the plant's own period.
  if (arm_ && arm_->pending() &&
      now - plant_clock_ >= std::chrono::duration<double>(arm_->period())) {
    arm_->step(arm_->period());
    plant_clock_ = now;
    stepped_ = true;
  }
}

}  // namespace trocar::sim_drive
