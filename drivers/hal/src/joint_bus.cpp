#include "trocar/hal/joint_bus.hpp"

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
