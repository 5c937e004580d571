#include "trocar/sim_drive/drive_emulator.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include "trocar/canopen/drive_pdo.hpp"
#include "trocar/canopen/fd_pdo.hpp"

namespace trocar::sim_drive {

namespace {

using namespace trocar::canopen;  // NOLINT(google-build-using-namespace): codec vocabulary.

constexpr std::uint32_t kNoAbort = 0;

bool is_rpdo_comm(std::uint16_t i) noexcept {
  return i == od::kRpdoCommunication || i == od::kRpdoCommunication + 1;
}
bool is_tpdo_comm(std::uint16_t i) noexcept {
  return i == od::kTpdoCommunication || i == od::kTpdoCommunication + 1;
}
bool is_mapping(std::uint16_t i) noexcept {
  return i == od::kRpdoMapping || i == od::kRpdoMapping + 1 || i == od::kTpdoMapping ||
         i == od::kTpdoMapping + 1;
}
std::int32_t to_counts(double v) noexcept {
  return static_cast<std::int32_t>(std::lround(std::clamp(v, -2.0e9, 2.0e9)));
}

}  // namespace

DriveEmulator::DriveEmulator(const DriveEmulatorConfig& config, std::unique_ptr<JointModel> joint)
    : cfg_(config), joint_(joint ? std::move(joint) : std::make_unique<InertiaFrictionJoint>()) {
  reset_application();
  reset_communication();
}

void DriveEmulator::reset_communication() {
  const std::uint8_t n = cfg_.node_id;
  const auto put = [this](std::uint16_t i, std::uint8_t s, std::uint32_t v, std::uint8_t size,
                          bool w, bool m = false) {
    od_[key(i, s)] = Entry{v, size, w, m};
  };
  const std::uint32_t own_type =
      cfg_.encoder ? od::kDeviceProfile406 : 0x00020000U | od::kDeviceProfile402;
  put(od::kDeviceType, 0, device_type_override_ != 0 ? device_type_override_ : own_type, 4, false);
  const bool other = identity_override_ != std::array<std::uint32_t, 2>{};
  const std::uint32_t product =
      cfg_.product_code != 0 ? cfg_.product_code : (cfg_.encoder ? 0x406U : 0x402U);
  put(od::kIdentity, 0, 4, 1, false);
  put(od::kIdentity, 1, other ? identity_override_[0] : cfg_.vendor_id, 4, false);
  put(od::kIdentity, 2, other ? identity_override_[1] : product, 4, false);
  put(od::kIdentity, 3, cfg_.revision, 4, false);
  put(od::kIdentity, 4, cfg_.serial_number != 0 ? cfg_.serial_number : n, 4, false);
  // CiA 301 dummy entries (UNSIGNED8/16/32): an RPDO maps them over bytes meant for other nodes.
  put(0x0005, 0, 0, 1, true, true);
  put(0x0006, 0, 0, 2, true, true);
  put(0x0007, 0, 0, 4, true, true);
  put(od::kErrorRegister, 0, 0, 1, false);
  put(od::kCommunicationCyclePeriod, 0, 0, 4, true);
  put(od::kConsumerHeartbeatTime, 0, 1, 1, false);
  put(od::kConsumerHeartbeatTime, 1, 0, 4, true);
  put(od::kProducerHeartbeatTime, 0, 0, 2, true);
  for (std::uint16_t p = 0; p < 2; ++p) {
    const std::uint32_t invalid = p == 0 ? 0 : kPdoInvalid;
    put(static_cast<std::uint16_t>(od::kRpdoCommunication + p), 0, 2, 1, false);
    put(static_cast<std::uint16_t>(od::kRpdoCommunication + p), 1,
        (kRpdo1Base + 0x100U * p + n) | invalid, 4, true);
    put(static_cast<std::uint16_t>(od::kRpdoCommunication + p), 2, 0xFF, 1, true);
    put(static_cast<std::uint16_t>(od::kTpdoCommunication + p), 0, 2, 1, false);
    put(static_cast<std::uint16_t>(od::kTpdoCommunication + p), 1,
        (kTpdo1Base + 0x100U * p + n) | invalid, 4, true);
    put(static_cast<std::uint16_t>(od::kTpdoCommunication + p), 2, 0xFF, 1, true);
    for (const std::uint16_t base : {od::kRpdoMapping, od::kTpdoMapping}) {
      put(static_cast<std::uint16_t>(base + p), 0, 0, 1, true);
      for (std::uint8_t s = 1; s <= max_mapping_entries(); ++s)
        put(static_cast<std::uint16_t>(base + p), s, 0, 4, true);
    }
  }
  rpdo_pending_ = {false, false};
  tpdo_sync_count_ = {0, 0};
  master_armed_ = false;
  master_lost_ = false;
}

void DriveEmulator::reset_application() {
  const auto put = [this](std::uint16_t i, std::uint32_t v, std::uint8_t size, bool w, bool m) {
    od_[key(i, 0)] = Entry{v, size, w, m};
  };
  put(od::kAbortConnectionOption, 1, 2, true, false);
  put(od::kErrorCode, 0, 2, false, true);
  put(od::kControlword, 0, 2, true, true);
  put(od::kStatusword, 0, 2, false, true);
  put(od::kQuickStopOption, 2, 2, true, false);
  put(od::kModesOfOperation, 0, 1, true, true);
  put(od::kModesOfOperationDisplay, 0, 1, false, true);
  put(od::kPositionActual, 0, 4, false, true);
  put(od::kVelocityActual, 0, 4, false, true);
  put(od::kTargetTorque, 0, 2, true, true);
  put(od::kMaxTorque, 1000, 2, true, false);
  put(od::kRatedTorque, static_cast<std::uint32_t>(std::lround(cfg_.rated_torque * 1000.0)), 4,
      false, false);
  put(od::kTorqueActual, 0, 2, false, true);
  put(od::kTargetPosition, 0, 4, true, true);
  if (cfg_.encoder) put(od::kEncoderPositionValue, 0, 4, false, true);
  if (cfg_.link_counts_per_unit > 0.0) {
    od_[key(od::kAdditionalPositionActual, 0)] = Entry{1, 1, false, false};
    od_[key(od::kAdditionalPositionActual, 1)] = Entry{0, 4, false, true};
  }
  machine_ = DriveStateMachine{};
  machine_.set_quick_stop_option(2);
  machine_.power_up();
  controlword_ = 0;
  target_torque_ = 0;
  target_position_ = 0;
  mode_ = 0;
  applied_torque_ = 0.0;
}

std::uint32_t DriveEmulator::cob(std::uint16_t comm_index) const {
  return od_.at(key(comm_index, 1)).value;
}

void DriveEmulator::send(const Frame& frame, Transport& tx) {
  if (!silent_) static_cast<void>(tx.send(frame));
}

void DriveEmulator::emcy(std::uint16_t code, std::uint8_t error_register, Transport& tx) {
  Emergency e;
  e.error_code = code;
  e.error_register = error_register;
  od_[key(od::kErrorRegister, 0)].value = error_register;
  ++counters_.emcys;
  send(encode_emcy(cfg_.node_id, e), tx);
}

void DriveEmulator::power_on(Nanos now, Transport& tx) {
  reset_application();
  reset_communication();
  nmt_ = NmtState::kPreOperational;
  send(encode_heartbeat(cfg_.node_id, NmtState::kBootUp), tx);
  last_heartbeat_sent_ = now;
}

std::uint32_t DriveEmulator::read_live(std::uint16_t index, std::uint8_t sub,
                                       const Entry& entry) const noexcept {
  switch (index) {
    case od::kStatusword:
      return machine_.statusword();
    case od::kErrorCode:
      return machine_.error_code();
    case od::kModesOfOperationDisplay:
      return static_cast<std::uint8_t>(mode_);
    case od::kPositionActual:
      return static_cast<std::uint32_t>(
          to_counts((joint_->position() + encoder_offset_) * cfg_.counts_per_unit));
    case od::kVelocityActual:
      return static_cast<std::uint32_t>(
          to_counts(joint_->velocity() * cfg_.velocity_counts_per_unit));
    case od::kEncoderPositionValue:
      return static_cast<std::uint32_t>(
          to_counts((joint_->position() + encoder_offset_) * cfg_.counts_per_unit));
    case od::kAdditionalPositionActual:
      if (sub != 1) return entry.value;
      return static_cast<std::uint32_t>(
          to_counts(joint_->link_position() * cfg_.link_counts_per_unit));
    case od::kTorqueActual:
      return static_cast<std::uint16_t>(
          static_cast<std::int16_t>(std::lround(applied_torque_ / cfg_.rated_torque * 1000.0)));
    default:
      return entry.value;
  }
}

std::uint32_t DriveEmulator::read_object(std::uint16_t index, std::uint8_t sub,
                                         std::uint32_t& value, std::uint8_t& size) const {
  const auto it = od_.find(key(index, sub));
  if (it == od_.end()) {
    return od_.lower_bound(key(index, 0)) != od_.upper_bound(key(index, 0xFF))
               ? sdo_abort::kNoSubindex
               : sdo_abort::kNoObject;
  }
  value = read_live(index, sub, it->second);
  size = it->second.size;
  return kNoAbort;
}

std::uint32_t DriveEmulator::write_object(std::uint16_t index, std::uint8_t sub,
                                          std::uint32_t value, std::uint8_t size) {
  const auto it = od_.find(key(index, sub));
  if (it == od_.end()) {
    return od_.lower_bound(key(index, 0)) != od_.upper_bound(key(index, 0xFF))
               ? sdo_abort::kNoSubindex
               : sdo_abort::kNoObject;
  }
  Entry& e = it->second;
  if (!e.writable) return sdo_abort::kReadOnly;
  if (size != 0 && size != e.size) return sdo_abort::kLengthMismatch;
  if ((is_rpdo_comm(index) || is_tpdo_comm(index)) && sub == 1) {
    // CiA 301: a valid PDO's COB-ID may only change after invalidating it (bit 31).
    if ((e.value & kPdoInvalid) == 0 && (value & kPdoInvalid) == 0 && value != e.value) {
      return sdo_abort::kInvalidValue;
    }
  }
  if (is_mapping(index)) {
    // 0x1600+p ↔ 0x1400+p and 0x1A00+p ↔ 0x1800+p.
    const auto comm = static_cast<std::uint16_t>(index - 0x200);
    if ((cob(comm) & kPdoInvalid) == 0) return sdo_abort::kDeviceState;
    if (sub == 0) {
      if (value > max_mapping_entries()) return sdo_abort::kValueTooHigh;
      std::size_t bits = 0;
      for (std::uint8_t s = 1; s <= value; ++s) {
        const PdoEntry m = decode_mapping_entry(od_.at(key(index, s)).value);
        const auto target = od_.find(key(m.index, m.subindex));
        if (target == od_.end() || !target->second.mappable || m.bits != target->second.size * 8U) {
          return sdo_abort::kNotMappable;
        }
        bits += m.bits;
      }
      if (bits > 8U * max_pdo_bytes()) return sdo_abort::kPdoLengthExceeded;
    } else {
      if (od_.at(key(index, 0)).value != 0) return sdo_abort::kDeviceState;
      const PdoEntry m = decode_mapping_entry(value);
      const auto target = od_.find(key(m.index, m.subindex));
      if (target == od_.end()) return sdo_abort::kNoObject;
      if (!target->second.mappable || m.bits != target->second.size * 8U)
        return sdo_abort::kNotMappable;
    }
  }
  switch (index) {
    case od::kModesOfOperation: {
      const auto mode = static_cast<std::int8_t>(value);
      if (mode != static_cast<std::int8_t>(OperationMode::kCyclicSynchronousTorque) &&
          mode != static_cast<std::int8_t>(OperationMode::kCyclicSynchronousPosition)) {
        return sdo_abort::kInvalidValue;
      }
      mode_ = mode;
      break;
    }
    case od::kQuickStopOption: {
      const auto option = static_cast<std::int16_t>(value);
      if (option < 0 || option > 7 || option == 4) return sdo_abort::kInvalidValue;
      machine_.set_quick_stop_option(option);
      break;
    }
    case od::kAbortConnectionOption: {
      const auto option = static_cast<std::int16_t>(value);
      if (option < 0 || option > 3) return sdo_abort::kInvalidValue;
      break;
    }
    case od::kMaxTorque:
      if (value == 0 || value > 32767) return sdo_abort::kInvalidValue;
      break;
    case od::kControlword:
      controlword_ = static_cast<std::uint16_t>(value);
      break;
    case od::kTargetTorque:
      target_torque_ = static_cast<std::int16_t>(value);
      break;
    case od::kTargetPosition:
      target_position_ = static_cast<std::int32_t>(value);
      break;
    default:
      break;
  }
  e.value = value;
  return kNoAbort;
}

void DriveEmulator::handle_sdo(const Frame& frame, Transport& tx) {
  ++counters_.sdo_requests;
  const SdoMessage m = decode_sdo(frame, true);
  const std::uint8_t n = cfg_.node_id;
  std::uint32_t abort = kNoAbort;
  if (m.kind == SdoKind::kDownloadRequest) {
    const State before = machine_.state();
    abort = refused_sdo_index_ != 0 && m.index == refused_sdo_index_
                ? sdo_abort::kGeneral
                : write_object(m.index, m.subindex, m.value, m.size);
    if (abort == kNoAbort) {
      if (m.index == od::kControlword) {
        static_cast<void>(machine_.apply_controlword(controlword_));
        after_state_change(before, tx);
      }
      send(encode_sdo_download_response(n, m.index, m.subindex), tx);
      return;
    }
  } else if (m.kind == SdoKind::kUploadRequest) {
    std::uint32_t value = 0;
    std::uint8_t size = 0;
    abort = read_object(m.index, m.subindex, value, size);
    if (abort == kNoAbort) {
      send(encode_sdo_upload_response(n, m.index, m.subindex, value, size), tx);
      return;
    }
  } else if (m.kind == SdoKind::kAbort) {
    return;  // the client gave up; nothing in progress for an expedited server.
  } else {
    abort = sdo_abort::kInvalidCommand;
  }
  ++counters_.sdo_aborts;
  send(encode_sdo_abort(n, m.index, m.subindex, abort, false), tx);
}

void DriveEmulator::nmt(NmtCommand command, Nanos now, Transport& tx) {
  handle_nmt(NmtMessage{command, cfg_.node_id}, now, tx);
}

void DriveEmulator::abort_connection(std::uint16_t emcy_code, Transport& tx) {
  const State before = machine_.state();
  switch (static_cast<std::int16_t>(od_.at(key(od::kAbortConnectionOption, 0)).value)) {
    case 1:
      machine_.raise_fault(emcy_code);
      break;
    case 2:
      machine_.disable_voltage();
      break;
    case 3:
      machine_.quick_stop();
      break;
    default:
      break;
  }
  if (!machine_.power_stage_on()) joint_->brake();
  after_state_change(before, tx);
}

void DriveEmulator::handle_nmt(const NmtMessage& m, Nanos now, Transport& tx) {
  if (m.node != 0 && m.node != cfg_.node_id) return;
  switch (m.command) {
    case NmtCommand::kStart:
      nmt_ = NmtState::kOperational;
      break;
    case NmtCommand::kStop:
      // Stopped: no PDO, no SDO. A powered axis must not keep its last torque unattended.
      if (nmt_ != NmtState::kStopped && machine_.power_stage_on()) {
        abort_connection(kEmcyHeartbeat, tx);
        quick_stop_clock_ = now;
      }
      nmt_ = NmtState::kStopped;
      break;
    case NmtCommand::kEnterPreOperational:
      nmt_ = NmtState::kPreOperational;
      break;
    case NmtCommand::kResetNode:
      // A reset application powers the drive up again: power stage off, the brake holds.
      power_on(now, tx);
      joint_->brake();
      return;
    case NmtCommand::kResetCommunication:
      if (machine_.power_stage_on()) {
        abort_connection(kEmcyHeartbeat, tx);
        quick_stop_clock_ = now;
      }
      reset_communication();
      nmt_ = NmtState::kPreOperational;
      send(encode_heartbeat(cfg_.node_id, NmtState::kBootUp), tx);
      return;
  }
  // A state change is announced at once rather than at the next heartbeat period.
  if (heartbeat_enabled_ && od_.at(key(od::kProducerHeartbeatTime, 0)).value != 0) {
    send(encode_heartbeat(cfg_.node_id, nmt_), tx);
    last_heartbeat_sent_ = now;
  }
}

void DriveEmulator::apply_rpdo(int pdo, const Frame& frame) {
  const auto map = static_cast<std::uint16_t>(od::kRpdoMapping + pdo);
  const std::uint32_t count = od_.at(key(map, 0)).value;
  std::size_t at = 0;
  for (std::uint8_t s = 1; s <= count; ++s) {
    const PdoEntry m = decode_mapping_entry(od_.at(key(map, s)).value);
    const std::size_t bytes = m.bits / 8U;
    std::uint32_t v = 0;
    for (std::size_t b = 0; b < bytes && at + b < frame.length; ++b) {
      v |= std::uint32_t{frame.data[at + b]} << (8 * b);
    }
    at += bytes;
    static_cast<void>(write_object(m.index, m.subindex, v, static_cast<std::uint8_t>(bytes)));
  }
  ++counters_.rpdos;
}

void DriveEmulator::after_state_change(State before, Transport& tx) {
  const State now = machine_.state();
  if (now == before) return;
  if (now == State::kQuickStopActive) ++counters_.quick_stops;
  if (before == State::kFault && now == State::kSwitchOnDisabled) emcy(0x0000, 0x00, tx);
}

void DriveEmulator::handle_sync(Nanos now, Transport& tx) {
  ++counters_.syncs;
  const std::uint32_t period_us = od_.at(key(od::kCommunicationCyclePeriod, 0)).value;
  double dt = 0.001;
  if (period_us != 0) {
    dt = period_us * 1e-6;
  } else if (sync_seen_) {
    dt = std::clamp(std::chrono::duration<double>(now - last_sync_).count(), 1e-4, 0.1);
  }
  last_sync_ = now;
  sync_seen_ = true;
  sync_period_s_ = dt;

  const State before = machine_.state();
  for (int p = 0; p < 2; ++p) {
    if (rpdo_pending_[static_cast<std::size_t>(p)]) {
      apply_rpdo(p, pending_rpdo_[static_cast<std::size_t>(p)]);
      rpdo_pending_[static_cast<std::size_t>(p)] = false;
    }
  }
  static_cast<void>(machine_.apply_controlword(controlword_));
  machine_.complete_fault_reaction();

  // Joint: torque from the mode while the power stage is on; brake otherwise.
  double torque = 0.0;
  if (cfg_.encoder) {
    // A passive joint: moved by the plant, only read here.
  } else if (machine_.state() == State::kOperationEnabled) {
    const double max = od_.at(key(od::kMaxTorque, 0)).value / 1000.0 * cfg_.rated_torque;
    if (mode_ == static_cast<std::int8_t>(OperationMode::kCyclicSynchronousPosition)) {
      const double target = target_position_ / cfg_.counts_per_unit;
      torque = cfg_.csp_kp * (target - joint_->position()) - cfg_.csp_kd * joint_->velocity();
    } else {
      torque = target_torque_ / 1000.0 * cfg_.rated_torque;
    }
    torque = std::clamp(torque, -max, max);
    joint_->step(torque, dt);
  } else if (machine_.state() == State::kQuickStopActive) {
    torque = quick_stop_step(dt);
  } else {
    joint_->brake();
  }
  applied_torque_ = torque;
  sync_state_before_ = before;
  sync_pending_ = true;
  if (!deferred_sync_) finish_sync(tx);
}

void DriveEmulator::finish_sync(Transport& tx) {
  if (!sync_pending_) return;
  sync_pending_ = false;
  after_state_change(sync_state_before_, tx);
  send_tpdos(tx);
}

void DriveEmulator::send_tpdos(Transport& tx) {
  for (std::uint16_t p = 0; p < 2; ++p) {
    const std::uint32_t id = cob(static_cast<std::uint16_t>(od::kTpdoCommunication + p));
    const std::uint32_t type =
        od_.at(key(static_cast<std::uint16_t>(od::kTpdoCommunication + p), 2)).value;
    if ((id & kPdoInvalid) != 0 || type == 0 || type > 240) continue;
    if (++tpdo_sync_count_[p] < type) continue;
    tpdo_sync_count_[p] = 0;
    if (drop_tpdos_ > 0) {
      --drop_tpdos_;
      continue;
    }
    const auto map = static_cast<std::uint16_t>(od::kTpdoMapping + p);
    Frame f;
    f.id = id & 0x7FF;
    std::size_t at = 0;
    const std::uint32_t count = od_.at(key(map, 0)).value;
    for (std::uint8_t s = 1; s <= count; ++s) {
      const PdoEntry m = decode_mapping_entry(od_.at(key(map, s)).value);
      const std::uint32_t v = read_live(m.index, m.subindex, od_.at(key(m.index, m.subindex)));
      for (std::size_t b = 0; b < m.bits / 8U; ++b)
        f.data[at + b] = static_cast<std::uint8_t>(v >> (8 * b));
      at += m.bits / 8U;
    }
    f.length = static_cast<std::uint8_t>(at);
    f.fd = cfg_.fd;
    f.bit_rate_switch = cfg_.fd;
    ++counters_.tpdos;
    if (tpdo_delay_.count() > 0) {
      delayed_.emplace_back(last_sync_ + tpdo_delay_, f);
      ++counters_.tpdos_delayed;
      continue;
    }
    send(f, tx);
  }
}

void DriveEmulator::handle(const Frame& frame, Nanos now, Transport& tx) {
  if (frame.error || frame.extended || frame.remote) return;
  if (const auto nmt = decode_nmt(frame)) {
    handle_nmt(*nmt, now, tx);
    return;
  }
  const std::uint8_t n = cfg_.node_id;
  if (frame.id == kSdoRxBase + n) {
    if (nmt_ != NmtState::kStopped) handle_sdo(frame, tx);
    return;
  }
  const std::uint32_t consumer = od_.at(key(od::kConsumerHeartbeatTime, 1)).value;
  const auto master = static_cast<std::uint8_t>(consumer >> 16);
  if (master != 0 && frame.id == kHeartbeatBase + master && frame.length == 1) {
    last_master_heartbeat_ = now;
    master_armed_ = true;
    master_lost_ = false;
    return;
  }
  if (nmt_ != NmtState::kOperational) return;
  if (is_sync(frame)) {
    handle_sync(now, tx);
    return;
  }
  for (std::uint16_t p = 0; p < 2; ++p) {
    const std::uint32_t id = cob(static_cast<std::uint16_t>(od::kRpdoCommunication + p));
    if ((id & kPdoInvalid) != 0 || frame.id != (id & 0x7FF)) continue;
    const auto map = static_cast<std::uint16_t>(od::kRpdoMapping + p);
    std::size_t bytes = 0;
    for (std::uint8_t s = 1; s <= od_.at(key(map, 0)).value; ++s) {
      bytes += decode_mapping_entry(od_.at(key(map, s)).value).bits / 8U;
    }
    if (frame.length < bytes) {
      emcy(0x8210, 0x11, tx);  // PDO not processed due to length error.
      return;
    }
    const std::uint32_t type =
        od_.at(key(static_cast<std::uint16_t>(od::kRpdoCommunication + p), 2)).value;
    if (type <= 240) {
      pending_rpdo_[p] = frame;  // synchronous: takes effect at the next SYNC.
      rpdo_pending_[p] = true;
    } else {
      const State before = machine_.state();
      apply_rpdo(p, frame);
      static_cast<void>(machine_.apply_controlword(controlword_));
      after_state_change(before, tx);
    }
  }
}

void DriveEmulator::tick(Nanos now, Transport& tx) {
  // A drive's firmware runs without pause; this process does not. When the whole qemu guest froze
  // (TCG, seconds at times) the master was frozen too and sent no heartbeat, and the emulator,
  // first to run after the freeze, timed the master out for a silence it never was awake to see
  // (a false loss the master cannot avoid). Time the emulator did not run is not counted against
  // the master: the consumer timer resumes where it stood. A master that stays silent after the
  // stall still times out after the full consumer time.
  if (last_tick_ != Nanos{0} && now - last_tick_ > kOwnStall) {
    ++counters_.own_stalls;
    if (master_armed_ && last_master_heartbeat_ < last_tick_) {
      last_master_heartbeat_ = std::min(now, last_master_heartbeat_ + (now - last_tick_));
    }
  }
  last_tick_ = now;
  while (!delayed_.empty() && delayed_.front().first <= now) {
    send(delayed_.front().second, tx);
    delayed_.pop_front();
  }
  const std::uint32_t producer_ms = od_.at(key(od::kProducerHeartbeatTime, 0)).value;
  if (heartbeat_enabled_ && producer_ms != 0 && nmt_ != NmtState::kBootUp &&
      now - last_heartbeat_sent_ >= std::chrono::milliseconds(producer_ms)) {
    send(encode_heartbeat(cfg_.node_id, nmt_), tx);
    last_heartbeat_sent_ = now;
  }
  const std::uint32_t consumer = od_.at(key(od::kConsumerHeartbeatTime, 1)).value;
  const std::uint32_t timeout_ms = consumer & 0xFFFF;
  if (master_armed_ && !master_lost_ && timeout_ms != 0 &&
      now - last_master_heartbeat_ > std::chrono::milliseconds(timeout_ms)) {
    // CiA 301 heartbeat event, then the CiA 402 abort connection option code (0x6007).
    master_lost_ = true;
    ++counters_.master_heartbeat_losses;
    emcy(kEmcyHeartbeat, 0x11, tx);
    abort_connection(kEmcyHeartbeat, tx);
    quick_stop_clock_ = now;
  }
  // Without SYNCs (master gone, or the node not operational) the drive's own control loop still
  // runs the quick-stop ramp.
  if (machine_.state() == State::kQuickStopActive &&
      (master_lost_ || nmt_ != NmtState::kOperational) &&
      now - std::max(last_sync_, quick_stop_clock_) >= std::chrono::milliseconds(1)) {
    const State before = machine_.state();
    const double dt =
        std::chrono::duration<double>(now - std::max(last_sync_, quick_stop_clock_)).count();
    applied_torque_ = quick_stop_step(std::min(dt, 0.01));
    last_sync_ = now;
    after_state_change(before, tx);
  }
  if (machine_.state() == State::kFaultReactionActive) machine_.complete_fault_reaction();
}

double DriveEmulator::quick_stop_step(double dt) noexcept {
  const double v = joint_->velocity();
  const int sign = v > 0.0 ? 1 : -1;
  // Complete when slow enough, or when the velocity changed sign since the last ramp step: a
  // coupled plant is stepped later (once per SYNC or plant period, not inside this call), so the
  // overshoot through zero shows only at the next decision, and a bang-bang ramp whose step
  // changes v by more than 2·stop_velocity would otherwise cycle around zero for ever.
  if (std::fabs(v) < cfg_.stop_velocity || (quick_stop_sign_ != 0 && sign != quick_stop_sign_)) {
    joint_->brake();
    quick_stop_sign_ = 0;
    machine_.complete_quick_stop();
    return 0.0;
  }
  quick_stop_sign_ = sign;
  const double torque = -sign * cfg_.quick_stop_torque;
  joint_->step(torque, dt);
  // A joint stepped in place (no coupled plant) shows the overshoot at once: stop exactly.
  if ((v > 0) != (joint_->velocity() > 0)) {
    joint_->brake();
    quick_stop_sign_ = 0;
    machine_.complete_quick_stop();
  }
  return torque;
}

void DriveEmulator::inject_fault(std::uint16_t error_code, Transport& tx) {
  const State before = machine_.state();
  machine_.raise_fault(error_code);
  if (machine_.state() != before) emcy(error_code, 0x01, tx);
}

}  // namespace trocar::sim_drive
