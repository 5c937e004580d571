#include "trocar/hal/joint_bus.hpp"

#include <cstdio>
#include <string>

namespace trocar::hal {
namespace {

// A bus without passive joints: one empty list for every such bus (an empty vector holds no
// memory, so constructing it at load time allocates nothing).
const std::vector<std::string> kNoPassiveJoints;

}  // namespace

const std::vector<std::string>& JointBus::passive_joint_names() const noexcept {
  return kNoPassiveJoints;
}

void JointBus::begin_cycle(std::int64_t /*cycle_ns*/) noexcept {}

HalStatus JointBus::read_passive(std::span<PassiveFeedback> feedback) noexcept {
  return feedback.empty() ? HalStatus::kOk : HalStatus::kSizeMismatch;
}

bool JointBus::poll_event(BusEvent& /*out*/) noexcept { return false; }

std::string describe(const BusEvent& e, const std::string& joint) {
  char buf[320];
  const char* kind = e.passive ? "passive joint" : "joint";
  switch (e.kind) {
    case BusEvent::Kind::kNodeRefused:
      std::snprintf(buf, sizeof buf,
                    "%s '%%s' (node %u): re-configuration refused at 0x%04X:%02X: the node answers "
                    "0x%08X, the config asks for 0x%08X (another kind, make or model of device); "
                    "nothing written, the joint stays faulted, tried again every boot timeout",
                    kind, e.node_id, e.object, e.subindex, e.value, e.expected);
      break;
    case BusEvent::Kind::kNodeReconfigurationFailed: {
      // Object 0: the NMT start, the attempt's last step, went unanswered.
      char at[32];
      if (e.object != 0) {
        std::snprintf(at, sizeof at, "0x%04X:%02X", e.object, e.subindex);
      } else {
        std::snprintf(at, sizeof at, "NMT start");
      }
      if (e.abort_code != 0) {
        std::snprintf(buf, sizeof buf,
                      "%s '%%s' (node %u): re-configuration failed at %s: SDO abort 0x%08X; the "
                      "joint stays faulted, tried again every boot timeout",
                      kind, e.node_id, at, e.abort_code);
      } else {
        std::snprintf(buf, sizeof buf,
                      "%s '%%s' (node %u): re-configuration failed at %s: no answer in time; the "
                      "joint stays faulted, tried again once it is heard",
                      kind, e.node_id, at);
      }
      break;
    }
    case BusEvent::Kind::kNodeReconfigured:
      std::snprintf(buf, sizeof buf,
                    "%s '%%s' (node %u): configured and started again after %llu failed "
                    "attempt(s); its fault clears at a reset",
                    kind, e.node_id, static_cast<unsigned long long>(e.failures));
      break;
  }
  std::string line = buf;
  const auto at = line.find("%s");
  if (at != std::string::npos) line.replace(at, 2, joint);
  if (e.dropped_before != 0) {
    line += " (" + std::to_string(e.dropped_before) + " earlier bus event(s) not kept)";
  }
  return line;
}

const char* to_string(DriveState state) noexcept {
  switch (state) {
    case DriveState::kUnknown:
      return "unknown";
    case DriveState::kDisabled:
      return "disabled";
    case DriveState::kEnabled:
      return "enabled";
    case DriveState::kQuickStop:
      return "quick_stop";
    case DriveState::kFault:
      return "fault";
  }
  return "invalid";
}

const char* to_string(HalStatus status) noexcept {
  switch (status) {
    case HalStatus::kOk:
      return "ok";
    case HalStatus::kStale:
      return "stale";
    case HalStatus::kNotActive:
      return "not_active";
    case HalStatus::kBusError:
      return "bus_error";
    case HalStatus::kSizeMismatch:
      return "size_mismatch";
  }
  return "invalid";
}

}  // namespace trocar::hal
