#pragma once
/// @file
/// HAL backend `canopen`: CiA 402 drives over CANopen (CiA 301) on one CAN interface (one bus of
/// a multi-bus layout: CanopenLayoutBus, layout_bus.hpp, serves several).
///
/// Classic bus: per drive RPDO1, TPDO1, TPDO2 (drive_pdo.hpp). CAN FD bus (a `buses` entry with
///   `fd: true`): the one master RPDO carrying every drive's command, each drive mapping its own
///   slice behind dummy entries, and one FD TPDO1 per drive (fd_pdo.hpp), configured by SDO.
/// CiA 406 encoder nodes (the bus's `encoders`, passive joints) are identified (0x1000 profile
///   406), given their heartbeat and TPDO1 (0x6004) by SDO, started with the drives, and read
///   each cycle (encoder_position(), encoder_age()); a lost encoder heartbeat, stale encoder TPDO
///   or an encoder heartbeat saying boot-up, stopped or pre-operational faults every drive of the
///   bus (the kinematics need every joint: a passive joint produces no torque, but a wrong or old
///   angle of it is a wrong model for the torques of all the others).
///
/// configure(): validates the config, opens the transport, identifies every drive (0x1000, and
///   0x1018's vendor id and product code where the config names them) and configures it by SDO
///   (mode, max torque, quick-stop and abort-connection options, heartbeat producer/consumer, PDO
///   mapping), all in pre-operational.
/// activate(): NMT start, waits for every drive to report operational.
/// write() (RT): per drive one RPDO (controlword from the CiA 402 sequencer + target), then SYNC,
///   then the master heartbeat every master_heartbeat_ms.
/// read() (RT): drains the receive queue (TPDOs, heartbeats, EMCY, error frames) and reports each
///   joint with its age in cycles (with a link encoder, of the older of TPDO1 and TPDO2: the link
///   position is as fresh as the motor position or the sample is stale) and, for faults, a code:
///   the drive's EMCY / 0x603F code, or kEmcyHeartbeat (drive heartbeat lost), kEmcyRpdoTimeout
///   (TPDOs stale beyond stale_fault_cycles), kEmcyNmtState | state (a heartbeat saying boot-up,
///   stopped or pre-operational: at once, not via stale TPDOs), kEmcyForeignFrame | COB-ID (a frame
///   on a COB-ID only the master produces that it did not send), kEmcyTpdoPerSync (more TPDOs than
///   SYNCs), kEmcyBusOff / kEmcyErrorPassive (bus). Communication faults are latched until a
///   kFaultReset request after the condition has cleared.
/// Foreign traffic: the master also receives SYNC (0x080), NMT (0x000), its drives' RPDO COB-IDs
///   and its own heartbeat COB-ID. With SocketCAN's receive_own option its own frames come back
///   marked Frame::own and are only counted; any other frame there is foreign. A foreign SYNC or
///   master heartbeat faults every joint, a foreign NMT the addressed ones (all for node 0), a
///   foreign RPDO its drive. A bus fault is reported per
///   joint (kFault + code); read()'s status then still tells only the samples' freshness
///   (kOk / kStale), because the feedback is valid and the supervisor needs the code.
/// CSP: while enabled, the target position is JointCommand::position (the trajectory's desired
///   position); otherwise the position latched while not enabled.
///
/// Recovery without a restart: a drive or encoder node that stopped, dropped to
///   pre-operational, rebooted (boot-up) or lost its heartbeat is re-configured by the master as
///   soon as its heartbeat is back: NMT enter pre-operational, the identify step and the SDO
///   configuration and PDO mapping of configure() (one expedited transfer in flight at a time,
///   driven by write()/read(), so RT-safe), then NMT start. The identify steps read 0x1000 (and
///   the configured 0x1018 identity) again: a node that comes back as another kind of device (a
///   drive swapped for an encoder, a node id set wrong on a replacement) or another make or model
///   gets nothing written and stays faulted, what it answered in wrong_device_type or
///   wrong_identity. A transfer that aborts or times out (sdo_timeout), or a wrong device, ends
///   the attempt; the next starts boot_timeout later. A boot-up during an
///   attempt starts it again (what it had written is gone). Attempts, completions and failures
///   are counted (DriveDiagnostics, EncoderDiagnostics) and reported (poll_event(): the first
///   failure of an outage, each one that differs, the completion). The fault stays latched until a
///   kFaultReset; one requested while a drive is not back yet is remembered and clears the
///   drive's fault once heartbeat, NMT state and TPDOs are good again (an encoder's fault clears
///   at a kFaultReset once every encoder is back). While an encoder is not configured again its
///   TPDOs are not taken (a rebooted node's default mapping is not the master's), so its
///   encoder_age() grows and its position is the last one it sent configured.
/// One cycle is read() ... write(); TPDOs answering the SYNC of cycle k's write() are consumed by
/// the read() of cycle k+1 and reported with age 0.

#include <array>
#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "trocar/canopen/cia402.hpp"
#include "trocar/canopen/codec.hpp"
#include "trocar/canopen/drive_pdo.hpp"
#include "trocar/canopen/sdo_client.hpp"
#include "trocar/canopen/transport.hpp"
#include "trocar/hal/joint_bus.hpp"

namespace trocar::canopen {

/// A link-side (load) encoder behind the joint's transmission, read by the drive as an additional
/// position (CiA 402 0x60E4) and mapped into its TPDO2 behind the velocity. Only meaningful on a
/// joint with a flexible transmission (checked where the joints are known: validate_link_encoders).
struct LinkEncoderConfig {
  bool enabled = false;  ///< the drive has one (the config names `link_encoder`).
  double counts_per_unit = 4096.0 / 6.283185307179586;  ///< 0x60E4 counts per link rad (or m).
  double offset = 0.0;  ///< link position at 0 counts [rad]: position = offset + counts / scale.
  std::uint8_t subindex = 1;  ///< 0x60E4 sub-index: 1 = the first additional position.
  /// TPDO that carries it: 2 (4 of 8 bytes free); TPDO1 is full (statusword, torque, position).
  std::uint8_t tpdo = 2;
};

/// What a node must answer in its identity object 0x1018 (CiA 301), read by SDO after its
/// device type at configure() and at every re-configuration: the make and model of the device
/// configured at this node id. A drive or encoder of another vendor or product (a spare of
/// another model, another joint's drive on this node id) gets nothing written and is never
/// started. Unset: not read. The revision and serial number are not checked: a firmware update
/// or a replacement unit of the same product stays accepted.
struct NodeIdentity {
  std::optional<std::uint32_t> vendor_id;     ///< 0x1018:01
  std::optional<std::uint32_t> product_code;  ///< 0x1018:02
};

/// One CiA 402 drive (one joint).
struct DriveConfig {
  std::string name = "joint";
  std::uint8_t node_id = 1;
  double counts_per_unit = 4096.0 / 6.283185307179586;           ///< encoder counts per rad (or m).
  double velocity_counts_per_unit = 4096.0 / 6.283185307179586;  ///< 0x606C units per rad/s.
  double rated_torque = 1.0;  ///< N·m (N) that 1000 per mille of 0x6071/0x6077 stand for.
  std::uint16_t max_torque_permille = 1000;  ///< 0x6072; commands are clamped to it.
  double position_range = 1000.0;            ///< |position| the 32-bit counts must represent [rad].
  double max_velocity = 100.0;     ///< |velocity| the 32-bit 0x606C must represent [rad/s].
  LinkEncoderConfig link_encoder;  ///< optional: JointFeedback::has_link_position when enabled.
  NodeIdentity identity;           ///< optional: checked after the device type.
};

/// A passive joint read by a CiA 406 encoder node: its position value 0x6004 (UNSIGNED32,
/// counts), mapped alone into its synchronous TPDO1 (0x180 + node id).
struct EncoderNodeConfig {
  std::string joint = "joint";
  std::uint8_t node_id = 1;
  double counts_per_unit = 4096.0 / 6.283185307179586;  ///< 0x6004 counts per rad (or m).
  double offset = 0.0;    ///< joint position at 0 counts: position = offset + counts / scale.
  NodeIdentity identity;  ///< optional: checked after the device type.
};

/// One CAN bus of the multi-bus layout (`hal.canopen.buses[i]`, bus_layout.hpp): its interface,
/// frame format and bit rates, and the nodes on it. The master settings (mode, period, node id,
/// heartbeats, SDO and boot timeouts) are CanopenBusConfig's, shared by every bus.
struct CanBusConfig {
  std::string name = "bus";
  std::string interface = "can0";
  /// CAN FD frames with bit rate switch and the FD PDO layout (fd_pdo.hpp); false: classic CAN
  /// and the per-drive layout of drive_pdo.hpp.
  bool fd = false;
  std::uint32_t bit_rate = 1'000'000;  ///< nominal (arbitration phase) bit rate [bit/s].
  std::uint32_t data_bit_rate = 0;     ///< CAN FD data phase bit rate [bit/s]; 0 on a classic bus.
  double max_bus_load = 0.6;           ///< refuse a layout whose worst-case load exceeds this.
  std::vector<DriveConfig> drives;
  std::vector<EncoderNodeConfig> encoders;
};

struct CanopenBusConfig {
  std::string interface = "can0";
  bool fd = false;                     ///< open the channel with CAN FD frames enabled.
  std::uint32_t bit_rate = 1'000'000;  ///< nominal bit rate [bit/s], for the bus budget.
  double max_bus_load = 0.8;           ///< refuse configs whose worst-case load exceeds this.
  std::vector<DriveConfig> drives;
  OperationMode mode = OperationMode::kCyclicSynchronousTorque;
  double period_s = 0.001;                 ///< control (= SYNC) period.
  std::uint8_t master_node_id = 127;       ///< node id of the master's heartbeat (0x700 + id).
  std::uint16_t master_heartbeat_ms = 10;  ///< master heartbeat producer period.
  std::uint16_t drive_consumer_timeout_ms = 50;  ///< 0x1016: a drive's timeout for the master.
  std::uint16_t drive_heartbeat_ms = 20;         ///< 0x1017 on every drive.
  std::uint16_t heartbeat_timeout_ms = 100;      ///< master's timeout for a drive's heartbeat.
  std::int16_t quick_stop_option = 2;            ///< 0x605A: ramp, then switch on disabled.
  std::int16_t abort_connection_option = 3;      ///< 0x6007: quick stop on master heartbeat loss.
  std::uint32_t stale_fault_cycles = 10;         ///< TPDO older than this: fault kEmcyRpdoTimeout.
  std::chrono::milliseconds sdo_timeout{100};
  std::chrono::milliseconds boot_timeout{2000};  ///< per boot step and drive.
  /// The multi-bus form (`hal.canopen.buses`). Non-empty: the buses carry the interfaces, bit
  /// rates, load ceilings and drives, and interface, fd, bit_rate, max_bus_load and drives above
  /// are unused (the reader refuses them beside `buses`). Empty: the single bus above.
  std::vector<CanBusConfig> buses;
};

/// Throws std::invalid_argument naming the key path and value of the first bad field, e.g.
/// "drives[1].node_id: 0 is outside 1..127", including PDO-field overflows of the scaling, a link
/// encoder whose 0x60E4 entry does not fit its TPDO's 8 bytes, and a worst-case bus load
/// (bus_load.hpp) above max_bus_load.
void validate(const CanopenBusConfig& config);
/// The checks of validate() that do not depend on the bus: period, mode, master node id,
/// heartbeats, quick-stop and abort-connection options (shared by every bus of a layout).
void validate_master(const CanopenBusConfig& config);
/// The checks of validate() on one drive's fields (scaling overflows, link encoder), without its
/// node id and name; `key` prefixes the key in the message (e.g. "drives[1].").
void validate_drive(const DriveConfig& drive, const std::string& key);

/// A node's re-configurations (see "Recovery" above), drive or encoder alike.
struct RecoveryDiagnostics {
  bool recovering = false;             ///< a re-configuration is in progress.
  std::uint64_t reconfigurations = 0;  ///< completed re-configurations (NMT start answered).
  /// Attempts ended by an SDO abort, a timeout, a wrong device type or a wrong identity.
  std::uint64_t reconfiguration_failures = 0;
  /// SDO abort code of the last failure (0: a timeout, or a wrong device: wrong_device_type,
  /// wrong_identity).
  std::uint32_t last_failure_abort = 0;
  std::uint16_t last_failure_index = 0;  ///< object of the last failure (0x1000, 0x1018: identify).
  /// The device type (0x1000) the node answered at the last identify whose profile was not the
  /// configured one; 0 once an identify matched.
  std::uint32_t wrong_device_type = 0;
  /// What 0x1018:wrong_identity_subindex (1 vendor id, 2 product code) answered at the last
  /// identify that found another make or model than the configured identity; both 0 once an
  /// identify matched.
  std::uint32_t wrong_identity = 0;
  std::uint8_t wrong_identity_subindex = 0;
};

/// Diagnostics of one drive (non-RT view, e.g. for the supervisor's fault text).
struct DriveDiagnostics : RecoveryDiagnostics {
  State state = State::kInvalid;
  std::uint16_t statusword = 0;
  std::uint16_t controlword = 0;
  NmtState nmt_state = NmtState::kBootUp;
  bool heartbeat_seen = false;
  std::uint64_t heartbeat_last_cycle = 0;
  std::uint16_t fault_code = 0;  ///< latched code reported in JointFeedback.
  Emergency last_emcy;
  std::uint64_t emcy_count = 0;
  std::uint64_t tpdo_count = 0;
  std::uint16_t foreign_cob_id = 0;  ///< last foreign frame that faulted this drive (0: none).
};

/// Counters of the bus (RT-side, read them from the RT thread or after deactivate()).
struct BusCounters {
  std::uint64_t cycles = 0;
  std::uint64_t send_failures = 0;  ///< frames not sent (queue full, I/O error).
  std::uint64_t error_frames = 0;
  std::uint64_t unexpected_frames = 0;
  std::uint64_t own_echoes = 0;      ///< frames of the master's own, echoed by receive_own.
  std::uint64_t foreign_frames = 0;  ///< frames on the master's COB-IDs it did not send.
  std::uint16_t last_foreign_cob_id = 0;
  std::uint64_t syncs_sent = 0;
};

/// One CiA 406 encoder node as the master sees it (non-RT view).
struct EncoderDiagnostics : RecoveryDiagnostics {
  NmtState nmt_state = NmtState::kBootUp;
  bool heartbeat_seen = false;
  std::uint64_t tpdo_count = 0;
  /// TPDOs on its COB-ID while it was not configured (stopped, pre-operational, rebooted or
  /// silent since, until its re-configuration's SDO writes are done): not taken as readings.
  std::uint64_t tpdos_not_taken = 0;
  std::uint16_t fault_code = 0;  ///< latched: kEmcyHeartbeat, kEmcyRpdoTimeout, kEmcyNmtState|s.
};

class CanopenBus final : public hal::JointBus {
 public:
  /// `config`: the single-bus form, or the multi-bus form with exactly one bus (what
  /// CanopenLayoutBus gives each of its buses). `transport`: the frame transport to use; null
  /// opens SocketCAN on the bus's interface at configure(). Throws std::invalid_argument (single
  /// form) or base::ConfigError (layout form) for an invalid config.
  explicit CanopenBus(CanopenBusConfig config, std::unique_ptr<Transport> transport = nullptr);
  ~CanopenBus() override;

  void configure() override;
  void activate() override;
  void deactivate() override;
  void shutdown() override;

  [[nodiscard]] const std::vector<std::string>& joint_names() const noexcept override {
    return names_;
  }
  /// RT-safe.
  hal::HalStatus read(std::span<hal::JointFeedback> feedback) noexcept override;
  /// RT-safe.
  hal::HalStatus write(std::span<const hal::JointCommand> command) noexcept override;
  /// The encoder nodes' joints (EncoderNodeConfig::joint), in `encoders` order.
  [[nodiscard]] const std::vector<std::string>& passive_joint_names() const noexcept override {
    return passive_names_;
  }
  /// Every encoder's encoder_position() and encoder_age() as of this cycle's read() (call it
  /// after read(), which consumes the TPDOs); kStale if any age is above 0. An encoder's fault
  /// shows in the drives' feedback (it faults the bus), its staleness here. RT-safe.
  hal::HalStatus read_passive(std::span<hal::PassiveFeedback> feedback) noexcept override;

  [[nodiscard]] const DriveDiagnostics& diagnostics(int joint) const noexcept {
    return joints_[static_cast<std::size_t>(joint)].diag;
  }
  [[nodiscard]] const BusCounters& counters() const noexcept { return counters_; }
  [[nodiscard]] const CanopenBusConfig& config() const noexcept { return config_; }
  /// The bus served (the single form as one classic bus).
  [[nodiscard]] const CanBusConfig& bus() const noexcept { return bus_; }
  /// Encoder nodes of the bus, in `encoders` order.
  [[nodiscard]] std::size_t encoder_count() const noexcept { return encoders_.size(); }
  /// Position of encoder `i` [rad or m] (offset + counts / counts_per_unit; 0x6004 is unsigned)
  /// from its last TPDO taken: valid for this cycle only if encoder_age(i) is 0. RT-safe.
  [[nodiscard]] double encoder_position(std::size_t i) const noexcept;
  /// Cycles since encoder `i`'s last TPDO taken (never seen: cycles since activate()). TPDOs of
  /// an encoder that is not configured (rebooted, stopped, pre-operational or silent, until its
  /// re-configuration) are not taken, so the age grows until it is configured again. RT-safe.
  [[nodiscard]] std::uint64_t encoder_age(std::size_t i) const noexcept;
  [[nodiscard]] const EncoderDiagnostics& encoder_diagnostics(std::size_t i) const noexcept {
    return encoders_[i].diag;
  }
  /// Cycles since the oldest feedback of the bus (drives and encoders) was fresh. RT-safe.
  [[nodiscard]] std::uint64_t feedback_age() const noexcept;
  /// A communication fault of the bus itself or of any of its nodes is latched (heartbeat loss,
  /// stale TPDOs, NMT state, bus-off / error passive, foreign frames). RT-safe.
  [[nodiscard]] bool communication_fault() const noexcept;
  /// Text of a fault code as reported in JointFeedback::fault_code.
  [[nodiscard]] static std::string fault_text(std::uint16_t code);
  /// A re-configuration's news, oldest first (hal::BusEvent): the first refusal or failure of an
  /// outage and each one that differs from the last, not every retry (those are counted in the
  /// diagnostics), and its completion. Indices are joint_names() / passive_joint_names()'s.
  /// RT-safe.
  bool poll_event(hal::BusEvent& out) noexcept override;

 private:
  /// One SDO transfer of a node's configuration: a download of `value` (`size` bytes), or, with
  /// a `check_mask`, an upload whose bits under the mask must equal `value` (the identify steps:
  /// 0x1000's CiA profile in its low 16 bits, 0x1018's vendor id and product code whole).
  struct ConfigStep {
    const char* step;
    std::uint16_t index;
    std::uint8_t sub;
    std::uint32_t value;
    std::uint8_t size;
    std::uint32_t check_mask = 0;  ///< 0: a download.
    [[nodiscard]] bool is_check() const noexcept { return check_mask != 0; }
  };
  /// The first steps of every node's configuration: is it the kind of device configured
  /// (0x1000), and, where the config names one, of the make and model configured (0x1018)?
  static void add_identify_steps(std::vector<ConfigStep>& steps, std::uint32_t profile,
                                 const NodeIdentity& identity);
  enum class Recovery : std::uint8_t { kIdle, kSdo, kStarting };
  /// The re-configuration state of one node, drive or encoder (see "Recovery" above): detected in
  /// read() (heartbeat state, heartbeat loss), driven one frame at a time by write().
  struct NodeRecovery {
    std::vector<ConfigStep> steps;  ///< the configuration, built once (configure() and recovery).
    bool needs_config = false;      ///< stopped / pre-op / rebooted / heartbeat lost since.
    Recovery recovery = Recovery::kIdle;
    std::size_t step = 0;              ///< next ConfigStep.
    bool awaiting = false;             ///< an SDO request of `step` is in flight.
    bool answered = false;             ///< its response arrived (ok or abort).
    std::uint32_t abort_code = 0;      ///< the response's abort code (0: ok).
    std::uint32_t uploaded = 0;        ///< an identify step's answer.
    std::uint64_t deadline_cycle = 0;  ///< SDO / NMT start timeout.
    std::uint64_t retry_cycle = 0;     ///< earliest next attempt.
    /// Its heartbeat timed out and none came since (on_heartbeat_lost() acts once per loss).
    bool heartbeat_lost = false;
    /// Failed attempts since the node last completed one, and what the last reported failure was
    /// (object, sub-index, abort or answered value): a retry that fails the same way again is
    /// not reported again.
    std::uint64_t failures_since_done = 0;
    bool failure_reported = false;
    std::uint64_t reported_failure = 0;
    /// The last attempt failed on an SDO abort: the node is there and serves SDO even without a
    /// heartbeat (one whose producer-heartbeat write was refused never sends one), so the next
    /// attempt need not wait for one.
    bool answers_sdo = false;
    /// Back to "configured, nothing pending" (activate()): `steps` is kept, a new attempt sets
    /// `step`, `answered`, `abort_code` and `deadline_cycle` as it starts.
    void reset_recovery() noexcept {
      needs_config = false;
      recovery = Recovery::kIdle;
      awaiting = false;
      retry_cycle = 0;  // cycle_ starts at 0 again: an old retry time would delay a recovery.
      heartbeat_lost = false;
      answers_sdo = false;
      failures_since_done = 0;
      failure_reported = false;
    }
  };
  struct Joint : NodeRecovery {
    DriveConfig cfg;
    Sequencer sequencer;
    DriveDiagnostics diag;
    DriveFeedback1 fb1;
    std::int32_t velocity = 0;
    bool tpdo_seen = false;
    std::uint64_t tpdo_cycle = 0;
    std::uint8_t link_subindex = 0;  ///< 0x60E4 sub in TPDO2; 0: no link encoder.
    std::int32_t link_counts = 0;
    bool tpdo2_seen = false;
    std::uint64_t tpdo2_cycle = 0;
    std::uint16_t emcy_code = 0;     ///< active EMCY (0 after an EMCY error reset).
    std::uint16_t comm_fault = 0;    ///< latched communication fault.
    std::int32_t hold_position = 0;  ///< CSP: position latched while not enabled.
    /// TPDO1s received (plus drops forgiven, see read()): above syncs_sent, the drive answered
    /// SYNCs the master did not send.
    std::uint64_t tpdo_credit = 0;
    bool reset_pending = false;  ///< a fault reset waits for the drive to be back.
  };

  struct Encoder : NodeRecovery {
    EncoderNodeConfig cfg;
    EncoderDiagnostics diag;
    std::uint64_t heartbeat_last_cycle = 0;
    std::uint32_t counts = 0;
    bool tpdo_seen = false;
    std::uint64_t tpdo_cycle = 0;
  };

  void open_transport();
  /// Sends an NMT command to every node of the bus (drives, then encoders). @throws on a send
  /// failure, naming the bus and `what`.
  void send_nmt_to_all(NmtCommand command, const char* what);
  /// Runs a node's configuration steps (the first check its device type, `profile_name` naming
  /// the profile in the error, and its identity) and, with `verify_mode`, reads back the drive's
  /// mode of operation.
  /// @throws SdoError / std::runtime_error prefixed with `who` and the step that failed.
  void configure_node(SdoClient& sdo, std::uint8_t node, const std::string& who,
                      const char* profile_name, const std::vector<ConfigStep>& steps,
                      bool verify_mode);
  /// Encoder heartbeat losses (each asks for the encoder's re-configuration) and stale TPDOs of
  /// this read(); returns the code that faults every drive of the bus (0: none). RT-safe.
  std::uint16_t update_encoders() noexcept;
  void handle_encoder(Encoder& encoder, const Frame& frame) noexcept;
  /// Every encoder's heartbeat, NMT state and TPDO allow a latched encoder fault to clear, and
  /// none is due for or in a re-configuration.
  [[nodiscard]] bool encoders_ok() const noexcept;
  [[nodiscard]] std::vector<ConfigStep> config_steps(const DriveConfig& drive) const;
  /// Sends at most one frame of the drive's re-configuration. RT-safe.
  void step_recovery(Joint& joint, bool& ok) noexcept;
  /// Sends at most one frame of the encoder's re-configuration. RT-safe.
  void step_recovery(Encoder& encoder, bool& ok) noexcept;
  /// The re-configuration of either kind of node, one frame at most (`present`: its heartbeat is
  /// fresh); counts failures and completions in node.diag. True once the node answered its NMT
  /// start (the attempt is complete). RT-safe.
  template <class Node>
  bool advance_recovery(Node& node, std::uint8_t node_id, bool present, bool& ok) noexcept;
  /// A heartbeat's state seen while active: anything but operational asks for a
  /// re-configuration, a boot-up also ends one in progress (the node lost what it had written).
  /// RT-safe.
  static void on_nmt_state(NodeRecovery& node, NmtState state) noexcept;
  /// The node's heartbeat is lost: whatever happens while it is silent, configure it once back.
  /// RT-safe.
  static void on_heartbeat_lost(NodeRecovery& node) noexcept;
  /// An SDO response on the node's SDO tx COB-ID: the answer to the request in flight, if it is
  /// one (true: consumed). RT-safe.
  static bool on_sdo_response(NodeRecovery& node, const Frame& frame) noexcept;
  /// The encoder's SDO configuration is complete (no re-configuration due, none writing): only
  /// then is a TPDO on its COB-ID a reading of the master's mapping.
  [[nodiscard]] static bool configured(const Encoder& encoder) noexcept;
  /// Cycles since the joint's feedback was complete: its TPDO1, and with a link encoder the older
  /// of TPDO1 and TPDO2 (never seen: cycle_).
  [[nodiscard]] std::uint64_t feedback_age(const Joint& joint) const noexcept;
  /// True when the drive's heartbeat, NMT state and TPDOs allow its communication fault to clear.
  [[nodiscard]] bool communication_ok(const Joint& joint) const noexcept;
  void handle(const Frame& frame) noexcept;
  /// A frame on a COB-ID only the master produces: own echo, else foreign. True if handled.
  bool handle_master_cob_id(const Frame& frame) noexcept;
  void latch(Joint& joint, std::uint16_t code) noexcept;
  void drain_during_lifecycle();
  void send_counted(const Frame& frame, bool& ok) noexcept;
  /// Keeps `event` for poll_event(), or counts it if the ring is full. RT-safe.
  void push_event(const hal::BusEvent& event) noexcept;
  /// The event of a node's failed attempt at `step`, if it is news (see poll_event()). RT-safe.
  template <class Node>
  void report_failure(Node& node, const ConfigStep* step, hal::BusEvent::Kind kind,
                      std::uint32_t abort, std::uint32_t value) noexcept;
  /// An event of `kind` naming the node and its joint (drive or passive). RT-safe.
  template <class Node>
  [[nodiscard]] hal::BusEvent node_event(const Node& node, hal::BusEvent::Kind kind) const noexcept;

  CanopenBusConfig config_;
  CanBusConfig bus_;
  /// FD bus: the master RPDO's COB-ID (0x200 + master node id); 0 on a classic bus.
  std::uint32_t master_rpdo_cob_id_ = 0;
  std::vector<Encoder> encoders_;
  std::vector<std::string> passive_names_;  ///< encoders_[i].cfg.joint
  std::array<std::int16_t, 128> node_to_encoder_{};
  std::vector<DriveCommand> commands_;  ///< FD: this cycle's commands, packed into one frame.
  std::uint16_t encoder_fault_ = 0;     ///< latched: faults every drive of the bus.
  std::unique_ptr<Transport> transport_;
  bool own_transport_ = false;
  bool configured_ = false;
  bool active_ = false;
  std::vector<std::string> names_;
  std::vector<Joint> joints_;
  std::array<std::int16_t, 128> node_to_joint_{};
  std::uint64_t cycle_ = 0;
  std::uint32_t heartbeat_every_cycles_ = 1;
  std::uint32_t heartbeat_timeout_cycles_ = 1;
  std::uint32_t sdo_timeout_cycles_ = 1;
  std::uint32_t boot_timeout_cycles_ = 1;
  std::uint16_t bus_fault_ = 0;
  std::uint16_t foreign_fault_ = 0;  ///< foreign SYNC / master heartbeat: every joint.
  BusCounters counters_;
  std::array<hal::BusEvent, 16> events_{};  ///< poll_event()'s ring
  std::size_t event_head_ = 0;              ///< oldest kept
  std::size_t event_count_ = 0;
  std::uint32_t events_dropped_ = 0;  ///< not kept since the last one kept
};

}  // namespace trocar::canopen
