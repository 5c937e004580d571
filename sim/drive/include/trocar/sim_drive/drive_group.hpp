#pragma once
/// @file
/// Several emulated drives on one CAN endpoint, optionally moving one shared, coupled plant
/// (PlantArm): the process-level unit of trocar-sim-drive, also used by the unit tests.
///
/// With an arm, drive i moves the arm's tracked joint i, and every SYNC is handled in three
/// phases so that all drives see the same physics step: every drive applies its RPDO and posts
/// its torque → the plant steps the periods that elapsed since the previous SYNC (wall clock,
/// rounded, 1..kMaxCatchUpPeriods) → every drive sends its TPDOs with the new encoder readings.
/// Without a SYNC (the master is gone) the drives' own quick-stop ramps still step the arm, at most
/// once per plant period.

#include <memory>
#include <vector>

#include "trocar/sim_drive/drive_emulator.hpp"
#include "trocar/sim_drive/plant_arm.hpp"

namespace trocar::sim_drive {

class DriveGroup {
 public:
  /// Bound on the plant periods one SYNC catches up before the drives answer it. A longer gap
  /// is a stall of the emulator's own host (in the HIL the master and the emulator share one
  /// guest, and a host that deschedules the guest freezes both): catching up 20 periods cost
  /// 24 ms of stepping under TCG before the TPDOs went out, so the master saw 7 cycles of stale
  /// feedback after the stall, the emulator's artefact, not the bus's. The periods beyond are
  /// dropped (the plant froze with its host) and counted in dropped_periods().
  static constexpr int kMaxCatchUpPeriods = 4;

  /// `arm`: shared physics, or null (each drive gets its own InertiaFrictionJoint).
  explicit DriveGroup(std::unique_ptr<PlantArm> arm = nullptr) : arm_(std::move(arm)) {}

  /// Adds a drive; with an arm, it moves tracked joint size() of the arm.
  /// @throws std::invalid_argument if the arm has no further tracked joint.
  DriveEmulator& add(const DriveEmulatorConfig& config);
  /// Adds a CiA 406 encoder node (config.encoder): it moves no tracked joint of the arm; its own
  /// joint stands still unless jump_encoder() moves what it reads.
  DriveEmulator& add_encoder(const DriveEmulatorConfig& config);

  void power_on(Nanos now, Transport& tx);
  void handle(const Frame& frame, Nanos now, Transport& tx);
  void tick(Nanos now, Transport& tx);

  [[nodiscard]] std::size_t size() const noexcept { return drives_.size(); }
  [[nodiscard]] DriveEmulator& drive(std::size_t i) { return *drives_[i]; }
  /// The drive with `node_id`, or null.
  [[nodiscard]] DriveEmulator* find(std::uint8_t node_id) noexcept;
  [[nodiscard]] PlantArm* arm() noexcept { return arm_.get(); }
  /// Plant periods stepped beyond one per SYNC, to follow the wall clock across late SYNCs.
  [[nodiscard]] std::uint64_t catch_up_steps() const noexcept { return catch_up_steps_; }
  /// Elapsed plant periods not stepped because a gap exceeded kMaxCatchUpPeriods.
  [[nodiscard]] std::uint64_t dropped_periods() const noexcept { return dropped_periods_; }

 private:
  std::unique_ptr<PlantArm> arm_;
  std::vector<std::unique_ptr<DriveEmulator>> drives_;
  int tracked_ = 0;       ///< drives moving tracked joints of the arm
  Nanos plant_clock_{0};  ///< the time the plant has been stepped for (a SYNC's or a free step's)
  bool stepped_ = false;  ///< plant_clock_ holds a step's time
  std::uint64_t catch_up_steps_ = 0;
  std::uint64_t dropped_periods_ = 0;
};

}  // namespace trocar::sim_drive
