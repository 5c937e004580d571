#include "trocar/canopen/layout_bus.hpp"

#include <stdexcept>
#include <utility>

#include "trocar/base/config_error.hpp"
#include "trocar/canopen/bus_layout.hpp"

namespace trocar::canopen {

namespace {

/// Worse of two statuses, in the order the loop acts on them.
hal::HalStatus worse(hal::HalStatus a, hal::HalStatus b) noexcept {
  const auto rank = [](hal::HalStatus s) {
    switch (s) {
      case hal::HalStatus::kOk:
        return 0;
      case hal::HalStatus::kStale:
        return 1;
      case hal::HalStatus::kBusError:
        return 2;
      case hal::HalStatus::kNotActive:
        return 3;
      case hal::HalStatus::kSizeMismatch:
        return 4;
    }
    return 4;
  };
  return rank(a) >= rank(b) ? a : b;
}

}  // namespace

CanopenLayoutBus::CanopenLayoutBus(CanopenBusConfig config, std::vector<std::string> joints,
                                   std::vector<std::unique_ptr<Transport>> transports)
    : config_(std::move(config)) {
  if (config_.buses.empty()) {
    throw base::ConfigError("hal.canopen.buses: [] (the single-bus form): CanopenBus serves it");
  }
  validate_layout(config_);
  if (!transports.empty() && transports.size() != config_.buses.size()) {
    throw std::invalid_argument("canopen: " + std::to_string(transports.size()) +
                                " transports for " + std::to_string(config_.buses.size()) +
                                " buses");
  }
  std::vector<std::string> bus_order;
  for (std::size_t b = 0; b < config_.buses.size(); ++b) {
    CanopenBusConfig one = config_;
    one.buses = {config_.buses[b]};
    buses_.push_back(std::make_unique<CanopenBus>(
        std::move(one), transports.empty() ? nullptr : std::move(transports[b])));
    for (const DriveConfig& d : config_.buses[b].drives) bus_order.push_back(d.name);
    feedback_.emplace_back(config_.buses[b].drives.size());
    commands_.emplace_back(config_.buses[b].drives.size());
  }
  for (const auto& bus : buses_) {
    passive_offset_.push_back(static_cast<int>(passive_names_.size()));
    const std::vector<std::string>& p = bus->passive_joint_names();
    passive_names_.insert(passive_names_.end(), p.begin(), p.end());
  }
  if (joints.empty()) joints = bus_order;
  validate_layout_joints(config_, joints);
  names_ = std::move(joints);
  for (std::size_t b = 0; b < config_.buses.size(); ++b) {
    joint_of_slot_.emplace_back(config_.buses[b].drives.size(), -1);
  }
  for (const std::string& name : names_) {
    for (std::size_t b = 0; b < config_.buses.size(); ++b) {
      const std::vector<DriveConfig>& d = config_.buses[b].drives;
      for (std::size_t i = 0; i < d.size(); ++i) {
        if (d[i].name == name) {
          joint_of_slot_[b][i] = static_cast<int>(slots_.size());
          slots_.push_back({static_cast<std::uint16_t>(b), static_cast<std::uint16_t>(i)});
        }
      }
    }
  }
}

CanopenLayoutBus::~CanopenLayoutBus() {
  try {
    shutdown();
  } catch (...) {  // NOLINT(bugprone-empty-catch): a destructor must not throw.
  }
}

void CanopenLayoutBus::configure() {
  for (auto& b : buses_) b->configure();
}

void CanopenLayoutBus::activate() {
  tripped_bus_ = -1;
  reset_requested_ = false;
  for (std::size_t b = 0; b < buses_.size(); ++b) {
    try {
      buses_[b]->activate();
    } catch (...) {
      for (std::size_t k = 0; k < b; ++k) buses_[k]->deactivate();
      throw;
    }
  }
}

void CanopenLayoutBus::deactivate() {
  for (auto& b : buses_) b->deactivate();
}

void CanopenLayoutBus::shutdown() {
  for (auto& b : buses_) b->shutdown();
}

hal::HalStatus CanopenLayoutBus::read(std::span<hal::JointFeedback> feedback) noexcept {
  if (feedback.size() != slots_.size()) return hal::HalStatus::kSizeMismatch;
  hal::HalStatus status = hal::HalStatus::kOk;
  for (std::size_t b = 0; b < buses_.size(); ++b) {
    status = worse(status, buses_[b]->read(feedback_[b]));
  }
  for (std::size_t i = 0; i < slots_.size(); ++i) {
    feedback[i] = feedback_[slots_[i].bus][slots_[i].index];
  }
  int faulted = -1;
  for (std::size_t b = 0; b < buses_.size() && faulted < 0; ++b) {
    if (buses_[b]->communication_fault()) faulted = static_cast<int>(b);
  }
  if (tripped_bus_ < 0) {
    tripped_bus_ = faulted;
  } else if (reset_requested_ && faulted < 0) {
    tripped_bus_ = -1;
  }
  reset_requested_ = false;
  return status;
}

hal::HalStatus CanopenLayoutBus::read_passive(std::span<hal::PassiveFeedback> feedback) noexcept {
  if (feedback.size() != passive_names_.size()) return hal::HalStatus::kSizeMismatch;
  // passive_names_ concatenates the buses' lists, so each bus reads straight into its slice.
  hal::HalStatus status = hal::HalStatus::kOk;
  std::size_t first = 0;
  for (const auto& bus : buses_) {
    const std::size_t count = bus->passive_joint_names().size();
    status = worse(status, bus->read_passive(feedback.subspan(first, count)));
    first += count;
  }
  return status;
}

hal::HalStatus CanopenLayoutBus::write(std::span<const hal::JointCommand> command) noexcept {
  if (command.size() != slots_.size()) return hal::HalStatus::kSizeMismatch;
  for (std::size_t i = 0; i < slots_.size(); ++i) {
    hal::JointCommand c = command[i];
    if (c.request == hal::DriveRequest::kFaultReset) reset_requested_ = true;
    // One bus lost: the drives of every bus stop on their own ramps, whatever was asked.
    if (tripped_bus_ >= 0 && c.request == hal::DriveRequest::kEnable) {
      c.request = hal::DriveRequest::kQuickStop;
    }
    commands_[slots_[i].bus][slots_[i].index] = c;
  }
  hal::HalStatus status = hal::HalStatus::kOk;
  for (std::size_t b = 0; b < buses_.size(); ++b) {
    status = worse(status, buses_[b]->write(commands_[b]));
  }
  return status;
}

bool CanopenLayoutBus::poll_event(hal::BusEvent& out) noexcept {
  // Bus by bus, each bus's events in order; the indices become the layout's.
  for (std::size_t b = 0; b < buses_.size(); ++b) {
    if (!buses_[b]->poll_event(out)) continue;
    if (out.passive) {
      out.joint += passive_offset_[b];
    } else if (out.joint >= 0 && static_cast<std::size_t>(out.joint) < joint_of_slot_[b].size()) {
      out.joint = joint_of_slot_[b][static_cast<std::size_t>(out.joint)];
    }
    return true;
  }
  return false;
}

}  // namespace trocar::canopen
