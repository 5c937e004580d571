#include "trocar/canopen/canopen_bus.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <thread>
#include <type_traits>
#include <utility>

#include "trocar/canopen/bus_layout.hpp"
#include "trocar/canopen/bus_load.hpp"
#include "trocar/canopen/drive_pdo.hpp"
#include "trocar/canopen/fd_pdo.hpp"
#include "trocar/canopen/sdo_client.hpp"

namespace trocar::canopen {

namespace {

constexpr double kInt32Max = static_cast<double>(std::numeric_limits<std::int32_t>::max());
/// TPDO1s beyond the SYNCs sent before a drive is flagged: a frame or two in flight while the
/// count is taken.
constexpr std::uint64_t kTpdoExcessSlack = 2;
/// One dropped TPDO forgiven per this many cycles (see read()).
constexpr std::uint64_t kTpdoForgiveCycles = 1000;

[[noreturn]] void refuse(const std::string& key, const std::string& value, const std::string& why) {
  throw std::invalid_argument("canopen config: " + key + ": " + value + " " + why);
}

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

std::uint32_t cycles_for(double ms, double period_s) {
  return static_cast<std::uint32_t>(std::max(1.0, std::ceil(ms / 1000.0 / period_s - 1e-9)));
}

socketcan::ChannelOptions channel_options(const CanopenBusConfig& config, const CanBusConfig& bus) {
  socketcan::ChannelOptions o;
  // The single form's `fd` opens the channel for FD frames only; a layout's FD bus needs them.
  o.fd = bus.fd || (config.buses.empty() && config.fd);
  for (const DriveConfig& d : bus.drives) {
    for (const std::uint32_t base :
         {kEmcyBase, kTpdo1Base, kTpdo2Base, kSdoTxBase, kHeartbeatBase, kRpdo1Base}) {
      o.filters.push_back({base + d.node_id, 0x7FF, false, false});
    }
  }
  for (const EncoderNodeConfig& e : bus.encoders) {
    for (const std::uint32_t base : {kEmcyBase, kTpdo1Base, kSdoTxBase, kHeartbeatBase}) {
      o.filters.push_back({base + e.node_id, 0x7FF, false, false});
    }
  }
  // COB-IDs only the master produces: seen on the bus, they come from another producer.
  for (const std::uint32_t id :
       {kNmtCobId, kSyncCobId, kHeartbeatBase + std::uint32_t{config.master_node_id}}) {
    o.filters.push_back({id, 0x7FF, false, false});
  }
  if (bus.fd) o.filters.push_back({master_rpdo_cob_id(config.master_node_id), 0x7FF, false, false});
  return o;
}

void validate_link_encoder(const DriveConfig& d, const std::string& k) {
  const LinkEncoderConfig& l = d.link_encoder;
  if (!(l.counts_per_unit > 0.0) || !std::isfinite(l.counts_per_unit)) {
    refuse(k + "counts_per_unit", num(l.counts_per_unit), "must be positive");
  }
  if (!std::isfinite(l.offset)) refuse(k + "offset", num(l.offset), "must be finite");
  if (l.subindex == 0 || l.subindex == 255) {
    refuse(k + "subindex", std::to_string(l.subindex),
           "is outside 1..254 (0x60E4 sub 0 is the array's length)");
  }
  // The link angle spans what the motor angle spans, up to the deflection.
  if ((std::fabs(l.offset) + d.position_range) * l.counts_per_unit > kInt32Max) {
    refuse(k + "counts_per_unit", num(l.counts_per_unit),
           "× (position_range " + num(d.position_range) + " + |offset| " + num(l.offset) +
               ") overflows the 32-bit 0x60E4 field");
  }
  // Classic CAN: 8 bytes per PDO. The master carries the link position behind the velocity in
  // TPDO2; any other placement is refused with what the PDO already holds.
  const auto fits = [&](const PdoMapping& pdo, const char* holds) {
    PdoMapping m = pdo;
    if (!m.add(link_encoder_entry(l.subindex))) {
      refuse(k + "tpdo", std::to_string(l.tpdo),
             std::string("cannot carry 0x60E4 sub ") + std::to_string(l.subindex) +
                 " (4 bytes): TPDO" + std::to_string(l.tpdo) + " holds " + holds + " (" +
                 std::to_string(pdo.size_bytes()) +
                 " of 8 bytes of a classic CAN frame); use tpdo 2");
    }
  };
  if (l.tpdo == 1) {
    fits(tpdo1_mapping(), "statusword, torque and position actual");
  } else if (l.tpdo == 2) {
    fits(tpdo2_mapping(), "velocity actual");
  } else {
    refuse(k + "tpdo", std::to_string(l.tpdo), "is neither 1 nor 2 (the master's two TPDOs)");
  }
}

}  // namespace

void validate_master(const CanopenBusConfig& c) {
  if (!(c.period_s > 0.0 && c.period_s <= 1.0))
    refuse("period_s", num(c.period_s), "is outside (0, 1] s");
  if (c.mode != OperationMode::kCyclicSynchronousTorque &&
      c.mode != OperationMode::kCyclicSynchronousPosition) {
    refuse("mode", std::to_string(static_cast<int>(c.mode)), "is neither 10 (CST) nor 8 (CSP)");
  }
  if (!valid_node_id(c.master_node_id)) {
    refuse("master_node_id", std::to_string(c.master_node_id), "is outside 1..127");
  }
  if (c.master_heartbeat_ms == 0 || c.master_heartbeat_ms >= c.drive_consumer_timeout_ms) {
    refuse("master_heartbeat_ms", std::to_string(c.master_heartbeat_ms),
           "must be > 0 and below drive_consumer_timeout_ms (" +
               std::to_string(c.drive_consumer_timeout_ms) + ")");
  }
  if (c.drive_heartbeat_ms == 0 || c.heartbeat_timeout_ms <= c.drive_heartbeat_ms) {
    refuse("heartbeat_timeout_ms", std::to_string(c.heartbeat_timeout_ms),
           "must exceed drive_heartbeat_ms (" + std::to_string(c.drive_heartbeat_ms) + " > 0)");
  }
  if (c.quick_stop_option < 0 || c.quick_stop_option > 7) {
    refuse("quick_stop_option", std::to_string(c.quick_stop_option), "is outside 0..7 (0x605A)");
  }
  if (c.abort_connection_option < 0 || c.abort_connection_option > 3) {
    refuse("abort_connection_option", std::to_string(c.abort_connection_option),
           "is outside 0..3 (0x6007)");
  }
}

void validate_drive(const DriveConfig& d, const std::string& k) {
  if (!(d.counts_per_unit > 0.0) || !std::isfinite(d.counts_per_unit)) {
    refuse(k + "counts_per_unit", num(d.counts_per_unit), "must be positive");
  }
  if (!(d.velocity_counts_per_unit > 0.0) || !std::isfinite(d.velocity_counts_per_unit)) {
    refuse(k + "velocity_counts_per_unit", num(d.velocity_counts_per_unit), "must be positive");
  }
  if (!(d.rated_torque > 0.0) || !std::isfinite(d.rated_torque)) {
    refuse(k + "rated_torque", num(d.rated_torque), "must be positive");
  }
  if (d.max_torque_permille == 0 || d.max_torque_permille > 32767) {
    refuse(k + "max_torque_permille", std::to_string(d.max_torque_permille),
           "is outside 1..32767 (0x6071 is a 16-bit per-mille field)");
  }
  if (!(d.position_range > 0.0) || d.position_range * d.counts_per_unit > kInt32Max) {
    refuse(k + "position_range", num(d.position_range),
           "× counts_per_unit " + num(d.counts_per_unit) + " overflows the 32-bit 0x6064 field");
  }
  if (!(d.max_velocity > 0.0) || d.max_velocity * d.velocity_counts_per_unit > kInt32Max) {
    refuse(k + "max_velocity", num(d.max_velocity),
           "× velocity_counts_per_unit " + num(d.velocity_counts_per_unit) +
               " overflows the 32-bit 0x606C field");
  }
  if (d.link_encoder.enabled) validate_link_encoder(d, k + "link_encoder.");
}

void validate(const CanopenBusConfig& c) {
  if (c.interface.empty()) refuse("interface", "''", "must name a CAN interface");
  if (c.drives.empty()) refuse("drives", "[]", "must list at least one drive");
  validate_master(c);
  for (std::size_t i = 0; i < c.drives.size(); ++i) {
    const DriveConfig& d = c.drives[i];
    const std::string k = "drives[" + std::to_string(i) + "].";
    if (d.name.empty()) refuse(k + "name", "''", "must not be empty");
    if (!valid_node_id(d.node_id))
      refuse(k + "node_id", std::to_string(d.node_id), "is outside 1..127");
    if (d.node_id == c.master_node_id) {
      refuse(k + "node_id", std::to_string(d.node_id), "is the master's node id");
    }
    for (std::size_t j = 0; j < i; ++j) {
      if (c.drives[j].node_id == d.node_id) {
        refuse(k + "node_id", std::to_string(d.node_id),
               "is also drives[" + std::to_string(j) + "]'s");
      }
      if (c.drives[j].name == d.name) {
        refuse(k + "name", "'" + d.name + "'", "is also drives[" + std::to_string(j) + "]'s");
      }
    }
    validate_drive(d, k);
  }
  if (c.period_s * 1e6 > 4.0e9) refuse("period_s", num(c.period_s), "overflows 0x1006 [µs]");
  if (c.bit_rate == 0) refuse("bit_rate", "0", "must be positive");
  const BusBudget budget = bus_budget(c);
  if (budget.load > c.max_bus_load) {
    char buf[160];
    std::snprintf(buf, sizeof buf,
                  "with %zu drives needs %.0f %% of %u bit/s in the worst case (%zu frames per "
                  "cycle, limit %.0f %%):",
                  c.drives.size(), budget.load * 100.0, c.bit_rate, budget.frames_per_cycle,
                  c.max_bus_load * 100.0);
    refuse("period_s", num(c.period_s),
           std::string(buf) +
               " lower the rate or split the joints over more buses (`buses`, with CAN FD "
               "buses packing every drive's command in one frame)");
  }
}

CanopenBus::CanopenBus(CanopenBusConfig config, std::unique_ptr<Transport> transport)
    : config_(std::move(config)), transport_(std::move(transport)) {
  if (config_.buses.empty()) {
    validate(config_);
  } else if (config_.buses.size() != 1) {
    throw std::invalid_argument("canopen config: buses: " + std::to_string(config_.buses.size()) +
                                " buses: one CanopenBus serves one (CanopenLayoutBus serves a "
                                "layout)");
  } else {
    validate_layout(config_);
    if (config_.buses[0].drives.empty()) {
      throw std::invalid_argument("canopen config: buses[0].drives: [] must list a drive");
    }
  }
  bus_ = buses_of(config_).front();
  node_to_joint_.fill(-1);
  node_to_encoder_.fill(-1);
  for (std::size_t i = 0; i < bus_.drives.size(); ++i) {
    names_.push_back(bus_.drives[i].name);
    Joint j;
    j.cfg = bus_.drives[i];
    j.link_subindex = j.cfg.link_encoder.enabled ? j.cfg.link_encoder.subindex : 0;
    joints_.push_back(j);
    node_to_joint_[bus_.drives[i].node_id] = static_cast<std::int16_t>(i);
  }
  for (std::size_t i = 0; i < bus_.encoders.size(); ++i) {
    Encoder e;
    e.cfg = bus_.encoders[i];
    encoders_.push_back(e);
    node_to_encoder_[e.cfg.node_id] = static_cast<std::int16_t>(i);
  }
  for (const EncoderNodeConfig& e : bus_.encoders) passive_names_.push_back(e.joint);
  if (bus_.fd) master_rpdo_cob_id_ = master_rpdo_cob_id(config_.master_node_id);
  commands_.resize(joints_.size());
  heartbeat_every_cycles_ = cycles_for(config_.master_heartbeat_ms, config_.period_s);
  heartbeat_timeout_cycles_ = cycles_for(config_.heartbeat_timeout_ms, config_.period_s);
  sdo_timeout_cycles_ =
      cycles_for(static_cast<double>(config_.sdo_timeout.count()), config_.period_s);
  boot_timeout_cycles_ =
      cycles_for(static_cast<double>(config_.boot_timeout.count()), config_.period_s);
  const BusPdoLayout layout = pdo_layout(bus_, config_.mode, config_.master_node_id);
  for (std::size_t i = 0; i < joints_.size(); ++i) {
    joints_[i].steps = config_steps(joints_[i].cfg);  // the identify steps first
    if (bus_.fd) {
      // The FD layout replaces the classic PDO part (which begins at the first PDO write).
      std::vector<ConfigStep>& st = joints_[i].steps;
      const auto pdo = std::find_if(st.begin(), st.end(), [](const ConfigStep& w) {
        return w.index == od::kRpdoCommunication;
      });
      st.erase(pdo, st.end());
      for (const SdoWrite& w : drive_pdo_writes(layout, i)) {
        st.push_back({w.step, w.index, w.subindex, w.value, w.size});
      }
    }
  }
  for (std::size_t i = 0; i < encoders_.size(); ++i) {
    std::vector<ConfigStep>& st = encoders_[i].steps;
    add_identify_steps(st, od::kDeviceProfile406, encoders_[i].cfg.identity);
    st.push_back(
        {"producer heartbeat", od::kProducerHeartbeatTime, 0, config_.drive_heartbeat_ms, 2});
    for (const SdoWrite& w : encoder_pdo_writes(layout, i)) {
      st.push_back({w.step, w.index, w.subindex, w.value, w.size});
    }
  }
}

CanopenBus::~CanopenBus() {
  try {
    shutdown();
  } catch (...) {  // NOLINT(bugprone-empty-catch): a destructor must not throw.
  }
}

std::string CanopenBus::fault_text(std::uint16_t code) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "0x%04X", code);
  std::string text = std::string(buf) + " " + emcy_text(code);
  if (is_foreign_frame_code(code)) {
    std::snprintf(buf, sizeof buf, " on COB-ID 0x%03X", foreign_cob_id(code));
    text += buf;
  }
  return text;
}

void CanopenBus::open_transport() {
  if (transport_) return;
  transport_ = std::make_unique<SocketcanTransport>(bus_.interface, channel_options(config_, bus_));
  own_transport_ = true;
}

void CanopenBus::drain_during_lifecycle() {
  Frame f;
  for (int i = 0; i < 100000; ++i) {
    const IoStatus s = transport_->receive(f);
    if (s == IoStatus::kOk) {
      handle(f);
    } else if (s != IoStatus::kErrorFrame) {
      return;
    }
  }
}

void CanopenBus::configure() {
  if (active_) throw std::logic_error("canopen: configure() while active");
  open_transport();
  drain_during_lifecycle();
  send_nmt_to_all(NmtCommand::kEnterPreOperational, "NMT pre-operational");
  SdoClient sdo(*transport_, config_.sdo_timeout);
  for (const Joint& j : joints_) {
    const std::string who =
        "canopen: drive '" + j.cfg.name + "' (node " + std::to_string(j.cfg.node_id) + ")";
    configure_node(sdo, j.cfg.node_id, who, "a CiA 402 drive", j.steps, true);
  }
  for (const Encoder& e : encoders_) {
    const std::string who =
        "canopen: encoder '" + e.cfg.joint + "' (node " + std::to_string(e.cfg.node_id) + ")";
    configure_node(sdo, e.cfg.node_id, who, "a CiA 406 encoder", e.steps, false);
  }
  configured_ = true;
}

void CanopenBus::send_nmt_to_all(NmtCommand command, const char* what) {
  const auto send = [&](std::uint8_t node) {
    if (transport_->send(encode_nmt(command, node)) != IoStatus::kOk) {
      throw std::runtime_error("canopen: " + bus_.interface + ": cannot send " + what);
    }
  };
  for (const Joint& j : joints_) send(j.cfg.node_id);
  for (const Encoder& e : encoders_) send(e.cfg.node_id);
}

void CanopenBus::configure_node(SdoClient& sdo, std::uint8_t node, const std::string& who,
                                const char* profile_name, const std::vector<ConfigStep>& steps,
                                bool verify_mode) {
  const char* step = "";
  try {
    for (const ConfigStep& w : steps) {
      step = w.step;
      if (!w.is_check()) {
        sdo.download(node, w.index, w.sub, w.value, w.size);
        continue;
      }
      // The device type's low 16 bits name the CiA profile: a drive where an encoder is
      // configured (or the reverse) is a wiring or node-id error; 0x1018 names the make and model.
      // Either is refused before anything is written to the node (the identify steps are first).
      const std::uint32_t answer = sdo.upload(node, w.index, w.sub);
      if ((answer & w.check_mask) != w.value) {
        char got[16];
        std::snprintf(got, sizeof got, "0x%08X", answer);
        if (w.index == od::kDeviceType) {
          throw std::runtime_error(who + " at step '" + step + "': device type " + got +
                                   " is not " + profile_name);
        }
        char want[16];
        std::snprintf(want, sizeof want, "0x%08X", w.value);
        throw std::runtime_error(who + " at step '" + step + "': reads " + got +
                                 ", the config's identity is " + want +
                                 ": another make or model of device at this node id");
      }
    }
    if (verify_mode) {
      // A drive may accept 0x6060 and still run another mode (an unsupported one is ignored by
      // some firmware): read back what it runs.
      step = "verify mode of operation";
      const std::uint32_t mode = sdo.upload(node, od::kModesOfOperation, 0);
      if (static_cast<std::int8_t>(mode) != static_cast<std::int8_t>(config_.mode)) {
        throw std::runtime_error(who + " at step '" + step + "': 0x6060 reads " +
                                 std::to_string(mode) + ", expected " +
                                 std::to_string(static_cast<int>(config_.mode)));
      }
    }
  } catch (const SdoError& e) {
    throw SdoError(who + " at step '" + step + "': " + e.what(), e.node(), e.index(), e.subindex(),
                   e.abort_code());
  }
}

void CanopenBus::add_identify_steps(std::vector<ConfigStep>& steps, std::uint32_t profile,
                                    const NodeIdentity& identity) {
  steps.push_back({"identify (0x1000 device type)", od::kDeviceType, 0, profile, 4, 0xFFFF});
  if (identity.vendor_id) {
    steps.push_back(
        {"identify (0x1018:01 vendor id)", od::kIdentity, 1, *identity.vendor_id, 4, 0xFFFFFFFF});
  }
  if (identity.product_code) {
    steps.push_back({"identify (0x1018:02 product code)", od::kIdentity, 2, *identity.product_code,
                     4, 0xFFFFFFFF});
  }
}

std::vector<CanopenBus::ConfigStep> CanopenBus::config_steps(const DriveConfig& drive) const {
  const std::uint8_t n = drive.node_id;
  const auto u16 = [](std::int16_t v) {
    return static_cast<std::uint32_t>(static_cast<std::uint16_t>(v));
  };
  std::vector<CanopenBus::ConfigStep> writes;
  add_identify_steps(writes, od::kDeviceProfile402, drive.identity);
  writes.insert(
      writes.end(),
      {
          {"mode of operation", od::kModesOfOperation, 0,
           static_cast<std::uint8_t>(static_cast<std::int8_t>(config_.mode)), 1},
          {"max torque", od::kMaxTorque, 0, drive.max_torque_permille, 2},
          {"quick stop option", od::kQuickStopOption, 0, u16(config_.quick_stop_option), 2},
          {"abort connection option", od::kAbortConnectionOption, 0,
           u16(config_.abort_connection_option), 2},
          {"communication cycle period", od::kCommunicationCyclePeriod, 0,
           static_cast<std::uint32_t>(std::lround(config_.period_s * 1e6)), 4},
          {"consumer heartbeat (master)", od::kConsumerHeartbeatTime, 1,
           (std::uint32_t{config_.master_node_id} << 16) | config_.drive_consumer_timeout_ms, 4},
          {"producer heartbeat", od::kProducerHeartbeatTime, 0, config_.drive_heartbeat_ms, 2},
      });
  struct Pdo {
    std::uint16_t comm;
    std::uint16_t map;
    std::uint32_t cob;
    PdoMapping mapping;
  };
  const std::array<Pdo, 3> pdos = {
      Pdo{od::kRpdoCommunication, od::kRpdoMapping, kRpdo1Base + n, rpdo1_mapping(config_.mode)},
      Pdo{od::kTpdoCommunication, od::kTpdoMapping, kTpdo1Base + n, tpdo1_mapping()},
      Pdo{od::kTpdoCommunication + 1, od::kTpdoMapping + 1, kTpdo2Base + n,
          tpdo2_mapping(drive.link_encoder.enabled ? drive.link_encoder.subindex : 0)}};
  // CiA 301 §7.4.8: invalidate the PDO, clear the mapping, write entries, set the count,
  // set synchronous transmission (type 1), re-validate.
  for (const Pdo& p : pdos) {
    writes.push_back({"PDO disable", p.comm, 1, p.cob | kPdoInvalid, 4});
    writes.push_back({"PDO mapping clear", p.map, 0, 0, 1});
    for (std::size_t i = 0; i < p.mapping.count(); ++i) {
      writes.push_back({"PDO mapping entry", p.map, static_cast<std::uint8_t>(i + 1),
                        encode_mapping_entry(p.mapping[i]), 4});
    }
    writes.push_back(
        {"PDO mapping count", p.map, 0, static_cast<std::uint32_t>(p.mapping.count()), 1});
    writes.push_back({"PDO transmission type", p.comm, 2, 1, 1});
    writes.push_back({"PDO enable", p.comm, 1, p.cob, 4});
  }
  return writes;
}

void CanopenBus::activate() {
  if (!configured_) throw std::logic_error("canopen: activate() before configure()");
  if (active_) return;
  cycle_ = 0;
  bus_fault_ = 0;
  foreign_fault_ = 0;
  counters_.syncs_sent = 0;
  for (Joint& j : joints_) {
    j.tpdo_credit = 0;
    j.reset_recovery();
    j.reset_pending = false;
    j.sequencer.reset();
    j.diag = DriveDiagnostics{};
    j.fb1 = DriveFeedback1{};
    j.velocity = 0;
    j.tpdo_seen = false;
    j.tpdo_cycle = 0;
    j.link_counts = 0;
    j.tpdo2_seen = false;
    j.tpdo2_cycle = 0;
    j.emcy_code = 0;
    j.comm_fault = 0;
  }
  encoder_fault_ = 0;
  for (Encoder& e : encoders_) {
    e.reset_recovery();
    e.diag = EncoderDiagnostics{};
    e.heartbeat_last_cycle = 0;
    e.counts = 0;
    e.tpdo_seen = false;
    e.tpdo_cycle = 0;
  }
  drain_during_lifecycle();
  send_nmt_to_all(NmtCommand::kStart, "NMT start");
  const auto deadline = std::chrono::steady_clock::now() + config_.boot_timeout;
  for (;;) {
    drain_during_lifecycle();
    const auto waiting = std::find_if(joints_.begin(), joints_.end(), [](const Joint& j) {
      return j.diag.nmt_state != NmtState::kOperational;
    });
    const auto encoder = std::find_if(encoders_.begin(), encoders_.end(), [](const Encoder& e) {
      return e.diag.nmt_state != NmtState::kOperational;
    });
    if (waiting == joints_.end() && encoder == encoders_.end()) break;
    const auto now = std::chrono::steady_clock::now();
    if (now >= deadline && waiting == joints_.end()) {
      throw std::runtime_error(
          "canopen: encoder '" + encoder->cfg.joint + "' (node " +
          std::to_string(encoder->cfg.node_id) + ") at step 'NMT start': not operational within " +
          std::to_string(config_.boot_timeout.count()) + " ms (last heartbeat: " +
          (encoder->diag.heartbeat_seen ? to_string(encoder->diag.nmt_state) : "none") + ")");
    }
    if (now >= deadline) {
      throw std::runtime_error(
          "canopen: drive '" + waiting->cfg.name + "' (node " +
          std::to_string(waiting->cfg.node_id) + ") at step 'NMT start': not operational within " +
          std::to_string(config_.boot_timeout.count()) + " ms (last heartbeat: " +
          (waiting->diag.heartbeat_seen ? to_string(waiting->diag.nmt_state) : "none") + ")");
    }
    static_cast<void>(transport_->wait_readable(
        std::chrono::duration_cast<std::chrono::microseconds>(deadline - now)));
  }
  cycle_ = 0;
  for (Joint& j : joints_) j.diag.heartbeat_last_cycle = 0;
  for (Encoder& e : encoders_) e.heartbeat_last_cycle = 0;
  active_ = true;
}

void CanopenBus::deactivate() {
  if (!active_) return;
  // Several cycles of "disable voltage" so that every drive sees it on a SYNC, then pre-op.
  const auto period = std::chrono::duration<double>(config_.period_s);
  const int cycles = std::max(3, static_cast<int>(0.02 / config_.period_s));
  std::vector<hal::JointCommand> disable(joints_.size());
  std::vector<hal::JointFeedback> fb(joints_.size());
  for (int i = 0; i < cycles; ++i) {
    static_cast<void>(read(fb));
    static_cast<void>(write(disable));
    std::this_thread::sleep_for(period);
  }
  for (const Joint& j : joints_) {
    static_cast<void>(
        transport_->send(encode_nmt(NmtCommand::kEnterPreOperational, j.cfg.node_id)));
  }
  for (const Encoder& e : encoders_) {
    static_cast<void>(
        transport_->send(encode_nmt(NmtCommand::kEnterPreOperational, e.cfg.node_id)));
  }
  active_ = false;
}

void CanopenBus::shutdown() {
  if (active_) deactivate();
  configured_ = false;
  if (own_transport_) {
    transport_.reset();
    own_transport_ = false;
  }
}

void CanopenBus::latch(Joint& joint, std::uint16_t code) noexcept {
  if (joint.comm_fault == 0) joint.comm_fault = code;
}

bool CanopenBus::handle_master_cob_id(const Frame& f) noexcept {
  const std::uint32_t node = f.id & 0x7F;
  const std::int16_t index = node_to_joint_[node];
  const bool nmt = f.id == kNmtCobId;
  const bool sync = f.id == kSyncCobId;
  const bool master_heartbeat = f.id == kHeartbeatBase + config_.master_node_id;
  const bool rpdo = (f.id & 0x780) == kRpdo1Base && node != 0 && index >= 0;
  const bool master_rpdo = master_rpdo_cob_id_ != 0 && f.id == master_rpdo_cob_id_;
  if (!nmt && !sync && !master_heartbeat && !rpdo && !master_rpdo) return false;
  if (f.own) {
    ++counters_.own_echoes;
    return true;
  }
  ++counters_.foreign_frames;
  counters_.last_foreign_cob_id = static_cast<std::uint16_t>(f.id);
  if (!active_) return true;  // lifecycle: counted; activate() starts from a clean slate.
  const auto code = static_cast<std::uint16_t>(kEmcyForeignFrame | f.id);
  if (nmt) {
    const std::uint8_t target = f.length >= 2 ? f.data[1] : 0;
    for (Joint& j : joints_) {
      if (target == 0 || target == j.cfg.node_id) {
        latch(j, code);
        j.diag.foreign_cob_id = static_cast<std::uint16_t>(f.id);
      }
    }
  } else if (rpdo) {
    Joint& j = joints_[static_cast<std::size_t>(index)];
    latch(j, code);
    j.diag.foreign_cob_id = static_cast<std::uint16_t>(f.id);
  } else if (foreign_fault_ == 0) {
    foreign_fault_ = code;
  }
  return true;
}

void CanopenBus::handle(const Frame& f) noexcept {
  if (f.error || f.extended || f.remote) {
    ++counters_.unexpected_frames;
    return;
  }
  if (handle_master_cob_id(f)) return;
  const std::uint32_t function = f.id & 0x780;
  const std::uint32_t node = f.id & 0x7F;
  const std::int16_t index = node_to_joint_[node];
  if (node != 0 && node_to_encoder_[node] >= 0) {
    handle_encoder(encoders_[static_cast<std::size_t>(node_to_encoder_[node])], f);
    return;
  }
  if (node == 0 || index < 0) {
    ++counters_.unexpected_frames;
    return;
  }
  Joint& j = joints_[static_cast<std::size_t>(index)];
  switch (function) {
    case kTpdo1Base:
      if (bus_.fd) {
        if (const auto fb = decode_fd_tpdo(f, j.link_subindex)) {
          j.fb1 = DriveFeedback1{fb->statusword, fb->torque_actual, fb->position_actual};
          j.velocity = fb->velocity_actual;
          j.link_counts = fb->link_position;
          j.tpdo_seen = true;
          j.tpdo_cycle = cycle_;
          j.tpdo2_seen = true;  // one FD TPDO carries what TPDO1 and TPDO2 carry on classic CAN.
          j.tpdo2_cycle = cycle_;
          ++j.diag.tpdo_count;
          ++j.tpdo_credit;
          return;
        }
        break;
      }
      if (const auto fb = decode_tpdo1(f)) {
        j.fb1 = *fb;
        j.tpdo_seen = true;
        j.tpdo_cycle = cycle_;
        ++j.diag.tpdo_count;
        ++j.tpdo_credit;
        return;
      }
      break;
    case kTpdo2Base:
      if (const auto fb = decode_tpdo2(f, j.link_subindex)) {
        j.velocity = fb->velocity_actual;
        j.link_counts = fb->link_position;
        j.tpdo2_seen = true;
        j.tpdo2_cycle = cycle_;
        return;
      }
      break;
    case kHeartbeatBase:
      if (const auto hb = decode_heartbeat(f)) {
        j.diag.nmt_state = hb->state;
        j.diag.heartbeat_seen = true;
        j.diag.heartbeat_last_cycle = cycle_;
        j.heartbeat_lost = false;
        // A node that stops, drops to pre-operational or reboots no longer applies our RPDOs:
        // a fault at once, naming the state, rather than stale TPDOs stale_fault_cycles later.
        if (active_ && hb->state != NmtState::kOperational) {
          latch(j, static_cast<std::uint16_t>(kEmcyNmtState | static_cast<unsigned>(hb->state)));
          on_nmt_state(j, hb->state);
        }
        return;
      }
      break;
    case kSdoTxBase:
      if (on_sdo_response(j, f)) return;
      break;
    case kEmcyBase:
      if (const auto e = decode_emcy(f, nullptr)) {
        j.diag.last_emcy = *e;
        ++j.diag.emcy_count;
        j.emcy_code = e->error_code;
        return;
      }
      break;
    default:
      break;
  }
  ++counters_.unexpected_frames;
}

void CanopenBus::handle_encoder(Encoder& e, const Frame& f) noexcept {
  switch (f.id & 0x780) {
    case kTpdo1Base:
      if (const auto counts = decode_encoder_tpdo(f, bus_.fd)) {
        // A node that rebooted sends its default mapping (or another object on the same
        // COB-ID): until the master's mapping is written again, no frame is its position.
        if (!configured(e)) {
          ++e.diag.tpdos_not_taken;
          return;
        }
        e.counts = *counts;
        e.tpdo_seen = true;
        e.tpdo_cycle = cycle_;
        ++e.diag.tpdo_count;
        return;
      }
      break;
    case kHeartbeatBase:
      if (const auto hb = decode_heartbeat(f)) {
        e.diag.nmt_state = hb->state;
        e.diag.heartbeat_seen = true;
        e.heartbeat_last_cycle = cycle_;
        e.heartbeat_lost = false;
        if (active_ && hb->state != NmtState::kOperational) {
          if (e.diag.fault_code == 0) {
            e.diag.fault_code =
                static_cast<std::uint16_t>(kEmcyNmtState | static_cast<unsigned>(hb->state));
          }
          on_nmt_state(e, hb->state);
        }
        return;
      }
      break;
    case kSdoTxBase:
      // The answer to the re-configuration's request in flight, or a late one: nothing to do.
      static_cast<void>(on_sdo_response(e, f));
      return;
    case kEmcyBase:
      return;  // an encoder's EMCY (its own diagnostics): nothing to do.
    default:
      break;
  }
  ++counters_.unexpected_frames;
}

std::uint16_t CanopenBus::update_encoders() noexcept {
  for (Encoder& e : encoders_) {
    if (e.diag.heartbeat_seen && cycle_ - e.heartbeat_last_cycle > heartbeat_timeout_cycles_) {
      e.diag.fault_code = kEmcyHeartbeat;
      if (!e.heartbeat_lost) on_heartbeat_lost(e);
    }
    if (e.tpdo_seen && cycle_ - e.tpdo_cycle > config_.stale_fault_cycles &&
        e.diag.fault_code == 0) {
      e.diag.fault_code = kEmcyRpdoTimeout;
    }
    if (encoder_fault_ == 0 && e.diag.fault_code != 0) encoder_fault_ = e.diag.fault_code;
    e.diag.recovering = e.recovery != Recovery::kIdle;
  }
  return encoder_fault_;
}

bool CanopenBus::encoders_ok() const noexcept {
  for (const Encoder& e : encoders_) {
    const bool heartbeat_ok =
        !e.diag.heartbeat_seen || cycle_ - e.heartbeat_last_cycle <= heartbeat_timeout_cycles_;
    const bool nmt_ok = !e.diag.heartbeat_seen || e.diag.nmt_state == NmtState::kOperational;
    const bool tpdo_ok = e.tpdo_seen && cycle_ - e.tpdo_cycle <= config_.stale_fault_cycles;
    const bool config_ok = !e.needs_config && e.recovery == Recovery::kIdle;
    if (!heartbeat_ok || !nmt_ok || !tpdo_ok || !config_ok) return false;
  }
  return true;
}

double CanopenBus::encoder_position(std::size_t i) const noexcept {
  const Encoder& e = encoders_[i];
  return e.cfg.offset + static_cast<double>(e.counts) / e.cfg.counts_per_unit;
}

std::uint64_t CanopenBus::encoder_age(std::size_t i) const noexcept {
  const Encoder& e = encoders_[i];
  return e.tpdo_seen ? cycle_ - e.tpdo_cycle : cycle_;
}

std::uint64_t CanopenBus::feedback_age() const noexcept {
  std::uint64_t age = 0;
  for (const Joint& j : joints_) age = std::max(age, feedback_age(j));
  for (std::size_t i = 0; i < encoders_.size(); ++i) age = std::max(age, encoder_age(i));
  return age;
}

bool CanopenBus::communication_fault() const noexcept {
  if (bus_fault_ != 0 || foreign_fault_ != 0 || encoder_fault_ != 0) return true;
  return std::any_of(joints_.begin(), joints_.end(),
                     [](const Joint& j) { return j.comm_fault != 0; });
}

hal::HalStatus CanopenBus::read(std::span<hal::JointFeedback> feedback) noexcept {
  if (!active_) return hal::HalStatus::kNotActive;
  if (feedback.size() != joints_.size()) return hal::HalStatus::kSizeMismatch;
  ++cycle_;
  ++counters_.cycles;
  // Bounded drain: a babbling node cannot keep the RT thread here.
  const std::size_t budget = 64 + 8 * (joints_.size() + encoders_.size());
  Frame f;
  for (std::size_t i = 0; i < budget; ++i) {
    const IoStatus s = transport_->receive(f);
    if (s == IoStatus::kOk) {
      handle(f);
    } else if (s == IoStatus::kErrorFrame) {
      ++counters_.error_frames;
      const socketcan::ErrorFrameInfo e = socketcan::decode_error_frame(f);
      if (e.bus_off) {
        bus_fault_ = kEmcyBusOff;
      } else if (e.error_passive && bus_fault_ == 0) {
        bus_fault_ = kEmcyErrorPassive;
      }
    } else {
      break;
    }
  }
  const std::uint16_t encoder_fault = update_encoders();
  bool stale = false;
  for (std::size_t i = 0; i < joints_.size(); ++i) {
    Joint& j = joints_[i];
    hal::JointFeedback& out = feedback[i];
    const std::uint64_t age = feedback_age(j);
    out.age_cycles = static_cast<std::uint32_t>(std::min<std::uint64_t>(age, 0xFFFFFFFFU));
    stale = stale || age > 0;
    if (j.diag.heartbeat_seen && cycle_ - j.diag.heartbeat_last_cycle > heartbeat_timeout_cycles_) {
      j.comm_fault = kEmcyHeartbeat;
      if (!j.heartbeat_lost) on_heartbeat_lost(j);
    }
    // Only a drive that has been producing TPDOs can miss them: before its first one (boot,
    // a slow start) the age says "no feedback" and the supervisor refuses to enable.
    if (j.tpdo_seen && age > config_.stale_fault_cycles && j.comm_fault == 0) {
      j.comm_fault = kEmcyRpdoTimeout;
    }
    // Each SYNC the master sent is answered by at most one TPDO1, however late: a drive that
    // lags (a starved emulator answers queued SYNCs in a burst) never has more TPDOs than SYNCs.
    // Only TPDOs answering SYNCs of another producer push the count above them. A dropped TPDO
    // never comes: such a deficit beyond stale_fault_cycles is forgiven one TPDO per
    // kTpdoForgiveCycles, so that a foreign producer is still seen after many drops.
    if (j.tpdo_credit > counters_.syncs_sent + kTpdoExcessSlack) {
      latch(j, kEmcyTpdoPerSync);
      j.tpdo_credit = counters_.syncs_sent;
    } else if (cycle_ % kTpdoForgiveCycles == 0 &&
               counters_.syncs_sent > j.tpdo_credit + config_.stale_fault_cycles) {
      ++j.tpdo_credit;
    }
    if (j.reset_pending && j.comm_fault != 0 && communication_ok(j)) {
      j.comm_fault = 0;
      j.diag.foreign_cob_id = 0;
      j.reset_pending = false;
    }
    j.diag.recovering = j.recovery != Recovery::kIdle;
    const State state = j.tpdo_seen ? decode_statusword(j.fb1.statusword) : State::kInvalid;
    out.state = j.tpdo_seen ? to_drive_state(state) : hal::DriveState::kUnknown;
    std::uint16_t code = 0;
    if (j.comm_fault != 0) {
      code = j.comm_fault;
    } else if (foreign_fault_ != 0) {
      code = foreign_fault_;
    } else if (bus_fault_ != 0) {
      code = bus_fault_;
    } else if (encoder_fault != 0) {
      code = encoder_fault;
    } else if (j.emcy_code != 0) {
      code = j.emcy_code;
    } else if (out.state == hal::DriveState::kFault) {
      code = j.diag.last_emcy.error_code;  // a fault whose EMCY was reset or missed.
    }
    if (j.comm_fault != 0 || bus_fault_ != 0 || foreign_fault_ != 0 || encoder_fault != 0) {
      out.state = hal::DriveState::kFault;
    }
    out.fault_code = code;
    out.position = j.fb1.position_actual / j.cfg.counts_per_unit;
    out.velocity = j.velocity / j.cfg.velocity_counts_per_unit;
    out.effort = j.fb1.torque_actual / 1000.0 * j.cfg.rated_torque;
    out.has_link_position = j.link_subindex != 0 && j.tpdo2_seen;
    out.link_position =
        out.has_link_position
            ? j.cfg.link_encoder.offset + j.link_counts / j.cfg.link_encoder.counts_per_unit
            : 0.0;
    j.diag.state = state;
    j.diag.statusword = j.fb1.statusword;
    j.diag.fault_code = code;
  }
  // A bus fault (bus-off, error passive) is reported in every joint's feedback (kFault with the
  // code) while the samples themselves are still valid, so the status only says how fresh they
  // are: a consumer that discards the feedback of a kBusError read (the safety supervisor does)
  // would otherwise never see the code.
  return stale ? hal::HalStatus::kStale : hal::HalStatus::kOk;
}

std::uint64_t CanopenBus::feedback_age(const Joint& j) const noexcept {
  const std::uint64_t age = j.tpdo_seen ? cycle_ - j.tpdo_cycle : cycle_;
  if (j.link_subindex == 0) return age;
  return std::max(age, j.tpdo2_seen ? cycle_ - j.tpdo2_cycle : cycle_);
}

bool CanopenBus::communication_ok(const Joint& j) const noexcept {
  const bool heartbeat_ok =
      !j.diag.heartbeat_seen || cycle_ - j.diag.heartbeat_last_cycle <= heartbeat_timeout_cycles_;
  const bool tpdo_ok = j.tpdo_seen && feedback_age(j) <= config_.stale_fault_cycles;
  const bool nmt_ok = !j.diag.heartbeat_seen || j.diag.nmt_state == NmtState::kOperational;
  return heartbeat_ok && tpdo_ok && nmt_ok && !j.needs_config && j.recovery == Recovery::kIdle;
}

void CanopenBus::on_nmt_state(NodeRecovery& r, NmtState state) noexcept {
  if (state == NmtState::kOperational) return;
  if (state == NmtState::kBootUp) {
    // Rebooted during an attempt: what it had written is gone, so the attempt starts over.
    r.recovery = Recovery::kIdle;
    r.awaiting = false;
  }
  if (r.recovery == Recovery::kIdle) r.needs_config = true;
}

void CanopenBus::on_heartbeat_lost(NodeRecovery& r) noexcept {
  // Whatever happened while it was silent (a reboot, a stop), configure it again once back.
  // Once per loss: an attempt on a node that answers SDO without a heartbeat goes on.
  r.heartbeat_lost = true;
  r.needs_config = true;
  r.recovery = Recovery::kIdle;
  r.awaiting = false;
}

bool CanopenBus::on_sdo_response(NodeRecovery& r, const Frame& f) noexcept {
  if (r.recovery != Recovery::kSdo || !r.awaiting || r.step >= r.steps.size()) return false;
  const SdoMessage m = decode_sdo(f, false);
  const ConfigStep& s = r.steps[r.step];
  if (m.index == s.index && m.subindex == s.sub) {
    const SdoKind expected = s.is_check() ? SdoKind::kUploadResponse : SdoKind::kDownloadResponse;
    r.answered = true;
    r.abort_code = m.kind == expected          ? 0
                   : m.kind == SdoKind::kAbort ? m.value
                                               : sdo_abort::kInvalidCommand;
    r.uploaded = m.kind == expected ? m.value : 0;
  }
  return true;
}

bool CanopenBus::configured(const Encoder& e) noexcept {
  return !e.needs_config && e.recovery != Recovery::kSdo;
}

template <class Node>
bool CanopenBus::advance_recovery(Node& r, std::uint8_t n, bool present, bool& ok) noexcept {
  // `answered`: an abort or a wrong device is an answer, the node is there, heartbeat or not (a
  // timeout proves nothing).
  // `refused`: a wrong device, already reported as such.
  const auto fail = [&](std::uint32_t abort, bool answered, bool refused = false) {
    if (!refused) {
      report_failure(r, r.step < r.steps.size() ? &r.steps[r.step] : nullptr,
                     hal::BusEvent::Kind::kNodeReconfigurationFailed, abort, 0);
    }
    ++r.diag.reconfiguration_failures;
    r.diag.last_failure_abort = abort;
    r.diag.last_failure_index = r.step < r.steps.size() ? r.steps[r.step].index : 0;
    r.recovery = Recovery::kIdle;
    r.awaiting = false;
    r.needs_config = true;
    r.retry_cycle = cycle_ + boot_timeout_cycles_;
    r.answers_sdo = answered;
  };
  switch (r.recovery) {
    case Recovery::kIdle:
      if (!r.needs_config || !present || cycle_ < r.retry_cycle) return false;
      // Pre-operational first: a stopped node does not serve SDO, and PDOs stay off while the
      // mapping changes.
      send_counted(encode_nmt(NmtCommand::kEnterPreOperational, n), ok);
      r.needs_config = false;
      r.recovery = Recovery::kSdo;
      r.step = 0;
      r.awaiting = false;
      return false;
    case Recovery::kSdo:
      if (r.awaiting) {
        if (r.answered) {
          r.awaiting = false;
          if (r.abort_code != 0) {
            fail(r.abort_code, true);
            return false;
          }
          const ConfigStep& s = r.steps[r.step];
          if (s.is_check()) {
            // Another kind, make or model of device where this one was: nothing of this one's is
            // written to it. Each answer says which check it failed; the last identify step
            // passed clears them.
            const bool profile = s.index == od::kDeviceType;
            if ((r.uploaded & s.check_mask) != s.value) {
              r.diag.wrong_device_type = profile ? r.uploaded : 0;
              r.diag.wrong_identity = profile ? 0 : r.uploaded;
              r.diag.wrong_identity_subindex = profile ? 0 : s.sub;
              report_failure(r, &s, hal::BusEvent::Kind::kNodeRefused, 0,
                             r.uploaded & s.check_mask);
              fail(0, true, true);
              return false;
            }
            if (r.step + 1 == r.steps.size() || !r.steps[r.step + 1].is_check()) {
              r.diag.wrong_device_type = 0;
              r.diag.wrong_identity = 0;
              r.diag.wrong_identity_subindex = 0;
            }
          }
          ++r.step;
        } else if (cycle_ > r.deadline_cycle) {
          fail(0, false);
          return false;
        } else {
          return false;
        }
      }
      if (r.step < r.steps.size()) {
        const ConfigStep& s = r.steps[r.step];
        send_counted(s.is_check() ? encode_sdo_upload_request(n, s.index, s.sub)
                                  : encode_sdo_download(n, s.index, s.sub, s.value, s.size),
                     ok);
        r.awaiting = true;
        r.answered = false;
        r.deadline_cycle = cycle_ + sdo_timeout_cycles_;
        return false;
      }
      send_counted(encode_nmt(NmtCommand::kStart, n), ok);
      r.recovery = Recovery::kStarting;
      r.deadline_cycle = cycle_ + boot_timeout_cycles_;
      return false;
    case Recovery::kStarting:
      if (r.diag.nmt_state == NmtState::kOperational) {
        r.recovery = Recovery::kIdle;
        r.answers_sdo = false;
        ++r.diag.reconfigurations;
        hal::BusEvent e = node_event(r, hal::BusEvent::Kind::kNodeReconfigured);
        e.failures = r.failures_since_done;
        push_event(e);
        r.failures_since_done = 0;
        r.failure_reported = false;
        return true;
      }
      if (cycle_ > r.deadline_cycle) fail(0, false);
      return false;
  }
  return false;
}

template <class Node>
void CanopenBus::report_failure(Node& r, const ConfigStep* step, hal::BusEvent::Kind kind,
                                std::uint32_t abort, std::uint32_t value) noexcept {
  ++r.failures_since_done;
  hal::BusEvent e = node_event(r, kind);
  if (step != nullptr) {
    e.object = step->index;
    e.subindex = step->sub;
    e.expected = step->value;
  }
  e.abort_code = abort;
  e.value = value;
  // What tells this failure from the last one reported: object, sub-index, kind, abort or value.
  const std::uint64_t signature =
      (std::uint64_t{e.object} << 48) | (std::uint64_t{e.subindex} << 40) |
      (std::uint64_t{static_cast<std::uint8_t>(kind)} << 32) | (abort != 0 ? abort : value);
  if (r.failure_reported && r.reported_failure == signature) return;
  r.failure_reported = true;
  r.reported_failure = signature;
  push_event(e);
}

template <class Node>
hal::BusEvent CanopenBus::node_event(const Node& r, hal::BusEvent::Kind kind) const noexcept {
  hal::BusEvent e;
  e.kind = kind;
  e.node_id = r.cfg.node_id;
  if constexpr (std::is_same_v<Node, Encoder>) {
    e.passive = true;
    e.joint = static_cast<int>(&r - encoders_.data());
  } else {
    e.joint = static_cast<int>(&r - joints_.data());
  }
  return e;
}

void CanopenBus::push_event(const hal::BusEvent& event) noexcept {
  if (event_count_ == events_.size()) {
    ++events_dropped_;
    return;
  }
  hal::BusEvent& slot = events_[(event_head_ + event_count_) % events_.size()];
  slot = event;
  slot.dropped_before = events_dropped_;
  events_dropped_ = 0;
  ++event_count_;
}

bool CanopenBus::poll_event(hal::BusEvent& out) noexcept {
  if (event_count_ == 0) return false;
  out = events_[event_head_];
  event_head_ = (event_head_ + 1) % events_.size();
  --event_count_;
  return true;
}

void CanopenBus::step_recovery(Joint& j, bool& ok) noexcept {
  // Back on the bus: its heartbeat is fresh again.
  const bool present = (j.diag.heartbeat_seen &&
                        cycle_ - j.diag.heartbeat_last_cycle <= heartbeat_timeout_cycles_) ||
                       j.answers_sdo;
  if (advance_recovery(j, j.cfg.node_id, present, ok)) {
    j.sequencer.reset();
    j.tpdo_credit = counters_.syncs_sent;  // it answered none while it was away.
  }
}

void CanopenBus::step_recovery(Encoder& e, bool& ok) noexcept {
  const bool present =
      (e.diag.heartbeat_seen && cycle_ - e.heartbeat_last_cycle <= heartbeat_timeout_cycles_) ||
      e.answers_sdo;
  // Complete: its next TPDO is a reading again (configured()); the latched fault waits for a
  // kFaultReset, as a drive's does.
  static_cast<void>(advance_recovery(e, e.cfg.node_id, present, ok));
}

void CanopenBus::send_counted(const Frame& frame, bool& ok) noexcept {
  if (transport_->send(frame) != IoStatus::kOk) {
    ++counters_.send_failures;
    ok = false;
  }
}

hal::HalStatus CanopenBus::write(std::span<const hal::JointCommand> command) noexcept {
  if (!active_) return hal::HalStatus::kNotActive;
  if (command.size() != joints_.size()) return hal::HalStatus::kSizeMismatch;
  bool ok = true;
  for (std::size_t i = 0; i < joints_.size(); ++i) {
    Joint& j = joints_[i];
    const hal::JointCommand& c = command[i];
    const State state = j.tpdo_seen ? decode_statusword(j.fb1.statusword) : State::kInvalid;
    hal::DriveRequest request = c.request;
    if (request == hal::DriveRequest::kFaultReset) {
      // A latched communication fault clears once its cause is gone.
      if (communication_ok(j)) {
        j.comm_fault = 0;
        j.diag.foreign_cob_id = 0;
        j.reset_pending = false;
      } else if (j.comm_fault != 0) {
        j.reset_pending = true;  // clears once the drive is back (read()).
      }
      if (state != State::kFault && state != State::kFaultReactionActive) j.emcy_code = 0;
      bus_fault_ = 0;
      foreign_fault_ = 0;
      if (encoder_fault_ != 0 && encoders_ok()) {
        encoder_fault_ = 0;
        for (Encoder& e : encoders_) e.diag.fault_code = 0;
      }
    } else if (request == hal::DriveRequest::kEnable &&
               (j.comm_fault != 0 || bus_fault_ != 0 || foreign_fault_ != 0 ||
                encoder_fault_ != 0)) {
      request = hal::DriveRequest::kQuickStop;  // latched: never enable through a comm fault.
    }
    DriveCommand out;
    out.controlword = j.sequencer.next(request, state);
    if (state != State::kOperationEnabled) j.hold_position = j.fb1.position_actual;
    if (config_.mode == OperationMode::kCyclicSynchronousTorque) {
      const double permille =
          std::isfinite(c.torque) ? c.torque / j.cfg.rated_torque * 1000.0 : 0.0;
      const double limit = j.cfg.max_torque_permille;
      out.target_torque =
          static_cast<std::int16_t>(std::lround(std::clamp(permille, -limit, limit)));
    }
    // CSP: follow the commanded (trajectory) position once enabled; until then, and for a
    // non-finite command, hold the position latched while the drive was not enabled, so that
    // enabling never makes the drive jump.
    out.target_position = j.hold_position;
    if (state == State::kOperationEnabled && request == hal::DriveRequest::kEnable &&
        std::isfinite(c.position)) {
      const double range = j.cfg.position_range * j.cfg.counts_per_unit;
      out.target_position = static_cast<std::int32_t>(
          std::lround(std::clamp(c.position * j.cfg.counts_per_unit, -range, range)));
    }
    j.diag.controlword = out.controlword;
    if (bus_.fd) {
      commands_[i] = out;  // every drive's slice of the one master RPDO, sent below.
    } else {
      send_counted(encode_rpdo1(j.cfg.node_id, config_.mode, out), ok);
    }
    step_recovery(j, ok);
  }
  for (Encoder& e : encoders_) step_recovery(e, ok);
  if (bus_.fd) send_counted(encode_master_rpdo(master_rpdo_cob_id_, config_.mode, commands_), ok);
  bool sync_ok = true;
  send_counted(encode_sync(), sync_ok);
  if (sync_ok) ++counters_.syncs_sent;
  ok = ok && sync_ok;
  if (cycle_ % heartbeat_every_cycles_ == 0) {
    send_counted(encode_heartbeat(config_.master_node_id, NmtState::kOperational), ok);
  }
  return ok ? hal::HalStatus::kOk : hal::HalStatus::kBusError;
}

// --- the passive channel (hal::JointBus::read_passive) ---
// Kept apart from update_encoders() and the recovery: it only reports what read() consumed.
hal::HalStatus CanopenBus::read_passive(std::span<hal::PassiveFeedback> feedback) noexcept {
  if (!active_) return hal::HalStatus::kNotActive;
  if (feedback.size() != encoders_.size()) return hal::HalStatus::kSizeMismatch;
  bool stale = false;
  for (std::size_t i = 0; i < encoders_.size(); ++i) {
    const std::uint64_t age = encoder_age(i);
    feedback[i].position = encoder_position(i);
    feedback[i].age_cycles = static_cast<std::uint32_t>(std::min<std::uint64_t>(age, 0xFFFFFFFFU));
    stale = stale || age > 0;
  }
  return stale ? hal::HalStatus::kStale : hal::HalStatus::kOk;
}

}  // namespace trocar::canopen
