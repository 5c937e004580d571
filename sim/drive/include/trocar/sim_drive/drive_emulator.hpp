#pragma once
/// @file
/// One emulated CiA 402 drive (one CANopen node): object dictionary subset with an expedited SDO
/// server, NMT slave, PDOs configured by the master and exchanged on SYNC, the CiA 402 state
/// machine, heartbeat producer, master-heartbeat consumer (0x1016) with the 0x6007 reaction,
/// EMCY producer, and a JointModel stepped on every SYNC. Time is passed in (monotonic ns), so
/// the emulator is deterministic under test.

#include <array>
#include <chrono>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <utility>

#include "trocar/canopen/cia402.hpp"
#include "trocar/canopen/codec.hpp"
#include "trocar/canopen/transport.hpp"
#include "trocar/sim_drive/joint_model.hpp"

namespace trocar::sim_drive {

using canopen::Frame;
using canopen::NmtState;
using canopen::State;
using canopen::Transport;
using Nanos = std::chrono::nanoseconds;

/// 0x1018:01 of every emulated node unless configured otherwise ("trsd": trocar sim drive).
inline constexpr std::uint32_t kEmulatorVendorId = 0x74727364;

struct DriveEmulatorConfig {
  std::uint8_t node_id = 1;
  double counts_per_unit = 4096.0 / 6.283185307179586;  ///< encoder counts per rad.
  double velocity_counts_per_unit = 4096.0 / 6.283185307179586;
  double rated_torque = 1.0;       ///< N·m per 1000 per mille (0x6076 = 1000 × this, mN·m).
  double quick_stop_torque = 1.0;  ///< braking torque of the quick-stop ramp [N·m].
  double stop_velocity = 0.02;     ///< |v| under which a quick stop is complete [rad/s].
  double csp_kp = 20.0;            ///< CSP position loop [N·m/rad].
  double csp_kd = 1.0;             ///< CSP damping [N·m·s/rad].
  /// A link-side encoder: 0x60E4 sub 1 (INTEGER32, TPDO-mappable) reads JointModel::
  /// link_position() in these counts per rad. 0: none (0x60E4 does not exist, as on a drive
  /// without an additional encoder input).
  double link_counts_per_unit = 0.0;
  /// On a CAN FD bus: PDOs are FD frames with bit rate switch, and a PDO mapping holds up to 64
  /// entries and 64 bytes (CiA 301's FD limits; classic: 8 entries, 8 bytes).
  bool fd = false;
  /// A CiA 406 encoder node instead of a CiA 402 drive: 0x1000 says profile 406, 0x6004
  /// (position value, UNSIGNED32, TPDO-mappable) reads the joint's position in counts_per_unit
  /// counts, and a SYNC only sends the TPDOs: the joint is moved by others (a passive joint).
  bool encoder = false;
  /// 0x1018 identity (CiA 301). The vendor id is not one CiA assigned: the emulator is nobody's
  /// product. Product code 0: 0x402 for a drive, 0x406 for an encoder.
  std::uint32_t vendor_id = kEmulatorVendorId;
  std::uint32_t product_code = 0;
  std::uint32_t revision = 0x00010000;  ///< major 1, minor 0
  std::uint32_t serial_number = 0;      ///< 0: the node id
};

/// Counters, for tests and the emulator's exit summary.
struct EmulatorCounters {
  std::uint64_t syncs = 0;
  std::uint64_t rpdos = 0;
  std::uint64_t tpdos = 0;
  std::uint64_t sdo_requests = 0;
  std::uint64_t sdo_aborts = 0;
  std::uint64_t emcys = 0;
  std::uint64_t master_heartbeat_losses = 0;
  std::uint64_t quick_stops = 0;    ///< entries into quick stop active.
  std::uint64_t tpdos_delayed = 0;  ///< TPDOs sent late by delay_tpdos().
  /// tick() calls more than kOwnStall apart: the emulator itself did not run (a frozen TCG
  /// guest, a starved process), which a drive's firmware never does; see tick().
  std::uint64_t own_stalls = 0;
};

class DriveEmulator {
 public:
  DriveEmulator(const DriveEmulatorConfig& config, std::unique_ptr<JointModel> joint);

  /// Power-on: object dictionary defaults, boot-up message, pre-operational.
  void power_on(Nanos now, Transport& tx);
  /// Processes one received frame.
  void handle(const Frame& frame, Nanos now, Transport& tx);
  /// Time-driven work: heartbeat producer, master-heartbeat consumer. Call every millisecond or so.
  /// A call more than kOwnStall after the previous one is the emulator's own stall: the time it
  /// did not run does not count against the master's heartbeat (counted in own_stalls).
  void tick(Nanos now, Transport& tx);
  /// A gap between tick() calls above which the emulator, not the master, was not running.
  static constexpr Nanos kOwnStall = std::chrono::milliseconds(10);

  /// Deferred SYNC (drives sharing one coupled plant, see DriveGroup): handle() of a SYNC then
  /// only applies the RPDOs, runs the state machine and posts this drive's torque to its joint;
  /// the owner steps the shared physics and calls finish_sync() to send the TPDOs.
  void set_deferred_sync(bool deferred) noexcept { deferred_sync_ = deferred; }
  /// A deferred SYNC waits for finish_sync().
  [[nodiscard]] bool sync_pending() const noexcept { return sync_pending_; }
  /// Completes a deferred SYNC: state-change bookkeeping, then the TPDOs with the new state.
  void finish_sync(Transport& tx);
  /// 0x1006 communication cycle period as the master configured it [µs] (0: not set).
  [[nodiscard]] std::uint32_t cycle_period_us() const {
    return od_.at(key(canopen::od::kCommunicationCyclePeriod, 0)).value;
  }
  /// Period of the last SYNC step [s] (0x1006, else the measured SYNC interval).
  [[nodiscard]] double sync_period() const noexcept { return sync_period_s_; }

  // --- fault injection ---
  /// Raises a drive fault with `error_code` (EMCY, fault reaction, then Fault).
  void inject_fault(std::uint16_t error_code, Transport& tx);
  /// Drops the next `count` TPDO transmissions (each of TPDO1 and TPDO2 counts one).
  void drop_tpdos(std::uint32_t count) noexcept { drop_tpdos_ = count; }
  /// Sends each TPDO `delay` after the SYNC that produced it instead of at once (0: at once);
  /// the frames keep their order and content (a drive whose bus access is late).
  void delay_tpdos(std::chrono::microseconds delay) noexcept { tpdo_delay_ = delay; }
  /// Adds `offset` [rad] to the reported position from now on (an encoder jump).
  void jump_encoder(double offset) noexcept { encoder_offset_ += offset; }
  /// Silent: sends nothing at all (dead node), still listens.
  void set_silent(bool silent) noexcept { silent_ = silent; }
  /// Stops/starts the heartbeat producer only.
  void set_heartbeat_enabled(bool enabled) noexcept { heartbeat_enabled_ = enabled; }
  /// Answers every SDO download to object `index` with abort 0x08000000 (general error) from
  /// now on, as a node whose object dictionary is damaged; 0: none refused.
  void refuse_sdo_writes(std::uint16_t index) noexcept { refused_sdo_index_ = index; }
  /// Answers 0x1000 with `device_type` from its next reboot (NMT reset node or communication) on,
  /// as another device put in its place (0: its own type again).
  void set_device_type_after_reboot(std::uint32_t device_type) noexcept {
    device_type_override_ = device_type;
  }
  /// Answers 0x1018:01 and :02 with `vendor_id` and `product_code` from its next reboot on, as
  /// another make or model put in its place (0, 0: its own again).
  void set_identity_after_reboot(std::uint32_t vendor_id, std::uint32_t product_code) noexcept {
    identity_override_ = {vendor_id, product_code};
  }
  /// Acts on an NMT command as if only this drive had received it (the master does not see it).
  void nmt(canopen::NmtCommand command, Nanos now, Transport& tx);

  // --- observers ---
  [[nodiscard]] State state() const noexcept { return machine_.state(); }
  [[nodiscard]] std::uint16_t statusword() const noexcept { return machine_.statusword(); }
  [[nodiscard]] NmtState nmt_state() const noexcept { return nmt_; }
  [[nodiscard]] const JointModel& joint() const noexcept { return *joint_; }
  [[nodiscard]] std::uint16_t controlword() const noexcept { return controlword_; }
  [[nodiscard]] std::int16_t target_torque() const noexcept { return target_torque_; }
  [[nodiscard]] double applied_torque() const noexcept { return applied_torque_; }
  [[nodiscard]] bool master_heartbeat_lost() const noexcept { return master_lost_; }
  [[nodiscard]] std::int8_t mode() const noexcept { return mode_; }
  [[nodiscard]] const EmulatorCounters& counters() const noexcept { return counters_; }
  [[nodiscard]] std::uint8_t node_id() const noexcept { return cfg_.node_id; }

 private:
  struct Entry {
    std::uint32_t value = 0;
    std::uint8_t size = 1;
    bool writable = false;
    bool mappable = false;
  };
  static constexpr std::uint32_t key(std::uint16_t index, std::uint8_t sub) noexcept {
    return (std::uint32_t{index} << 8) | sub;
  }
  [[nodiscard]] std::uint8_t max_mapping_entries() const noexcept { return cfg_.fd ? 64 : 8; }
  [[nodiscard]] std::size_t max_pdo_bytes() const noexcept { return cfg_.fd ? 64 : 8; }
  void reset_communication();
  void reset_application();
  [[nodiscard]] std::uint32_t read_live(std::uint16_t index, std::uint8_t sub,
                                        const Entry& entry) const noexcept;
  std::uint32_t write_object(std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                             std::uint8_t size);  ///< returns 0 or an SDO abort code.
  std::uint32_t read_object(std::uint16_t index, std::uint8_t sub, std::uint32_t& value,
                            std::uint8_t& size) const;
  void handle_sdo(const Frame& frame, Transport& tx);
  void handle_nmt(const canopen::NmtMessage& m, Nanos now, Transport& tx);
  /// CiA 402 0x6007: the drive's reaction to losing its master (heartbeat), to NMT stopped and
  /// to a reset: 1 fault, 2 disable voltage, 3 quick stop. The brake holds once power is off.
  void abort_connection(std::uint16_t emcy_code, Transport& tx);
  void handle_sync(Nanos now, Transport& tx);
  void apply_rpdo(int pdo, const Frame& frame);
  void send_tpdos(Transport& tx);
  /// One step of the quick-stop ramp over dt; returns the torque applied (0 once stopped).
  double quick_stop_step(double dt) noexcept;
  void send(const Frame& frame, Transport& tx);
  void emcy(std::uint16_t code, std::uint8_t error_register, Transport& tx);
  void after_state_change(State before, Transport& tx);
  [[nodiscard]] std::uint32_t cob(std::uint16_t comm_index) const;

  DriveEmulatorConfig cfg_;
  std::unique_ptr<JointModel> joint_;
  std::map<std::uint32_t, Entry> od_;
  canopen::DriveStateMachine machine_;
  NmtState nmt_ = NmtState::kBootUp;
  std::uint16_t controlword_ = 0;
  std::int16_t target_torque_ = 0;
  std::int32_t target_position_ = 0;
  std::int8_t mode_ = 0;
  double applied_torque_ = 0.0;
  int quick_stop_sign_ = 0;  ///< sign of v at the last quick-stop ramp step (0: none yet)
  std::array<Frame, 2> pending_rpdo_{};
  std::array<bool, 2> rpdo_pending_{};
  std::array<std::uint32_t, 2> tpdo_sync_count_{};
  Nanos last_sync_{0};
  Nanos quick_stop_clock_{0};  ///< when a quick stop without SYNC began (NMT stop, master loss).
  bool sync_seen_ = false;
  Nanos last_heartbeat_sent_{0};
  Nanos last_master_heartbeat_{0};
  Nanos last_tick_{0};
  bool master_armed_ = false;
  bool master_lost_ = false;
  std::uint32_t drop_tpdos_ = 0;
  std::chrono::microseconds tpdo_delay_{0};
  std::deque<std::pair<Nanos, Frame>> delayed_;  ///< TPDOs waiting for their send time
  double encoder_offset_ = 0.0;
  bool deferred_sync_ = false;
  bool sync_pending_ = false;
  State sync_state_before_ = State::kInvalid;
  double sync_period_s_ = 0.001;
  bool silent_ = false;
  bool heartbeat_enabled_ = true;
  std::uint16_t refused_sdo_index_ = 0;
  std::uint32_t device_type_override_ = 0;  ///< 0x1000 after the next reboot (0: its own).
  /// 0x1018:01, :02 after the next reboot (0, 0: the config's).
  std::array<std::uint32_t, 2> identity_override_{};
  EmulatorCounters counters_;
};

}  // namespace trocar::sim_drive
