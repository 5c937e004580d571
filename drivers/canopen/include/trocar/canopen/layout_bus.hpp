#pragma once
/// @file
/// HAL backend `canopen` over a multi-bus layout (`hal.canopen.buses`, bus_layout.hpp): one
/// CanopenBus per bus, each on its own SocketCAN channel (classic or CAN FD), all served in the
/// same tick: read() reads every bus, write() writes every bus (its RPDOs, then its SYNC).
///
/// A communication fault on one bus (heartbeat loss, bus-off / error passive, feedback older
/// than stale_fault_cycles, an encoder lost, a foreign frame) faults that bus's joints (as
/// CanopenBus reports them) and trips the layout: from that read() on, every joint's kEnable is
/// sent as kQuickStop on every bus, so the drives of the buses without a fault are brought to a
/// stop by their own ramps, not only the faulted bus's. The trip clears at the first read() after
/// a kFaultReset request once no bus reports a communication fault.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "trocar/canopen/canopen_bus.hpp"
#include "trocar/hal/joint_bus.hpp"

namespace trocar::canopen {

class CanopenLayoutBus final : public hal::JointBus {
 public:
  /// `config`: the multi-bus form (checked by validate_layout(); each bus's worst-case load must
  /// be within its max_bus_load). `joints`: the order of the spans (the controller's joints,
  /// each a drive of the layout: validate_layout_joints()); empty: the drives in bus order.
  /// `transports`: one per bus in `buses` order, or empty: SocketCAN on each bus's interface at
  /// configure(). @throws base::ConfigError naming the key path and the value.
  explicit CanopenLayoutBus(CanopenBusConfig config, std::vector<std::string> joints = {},
                            std::vector<std::unique_ptr<Transport>> transports = {});
  ~CanopenLayoutBus() override;

  /// Configures every bus (SDO, in bus order). @throws as CanopenBus::configure().
  void configure() override;
  /// Starts every bus; if one fails, the ones started are stopped again and the error thrown.
  void activate() override;
  void deactivate() override;
  void shutdown() override;

  [[nodiscard]] const std::vector<std::string>& joint_names() const noexcept override {
    return names_;
  }
  /// Every bus's feedback, in joint_names() order. The status is the worst of the buses'
  /// (kNotActive, kBusError, kStale, kOk). RT-safe.
  hal::HalStatus read(std::span<hal::JointFeedback> feedback) noexcept override;
  /// Every bus's commands (on an FD bus one master RPDO), then its SYNC; while tripped every
  /// kEnable is sent as kQuickStop. RT-safe.
  hal::HalStatus write(std::span<const hal::JointCommand> command) noexcept override;

  /// Every bus's encoder joints, buses in `buses` order, each bus's in its `encoders` order.
  [[nodiscard]] const std::vector<std::string>& passive_joint_names() const noexcept override {
    return passive_names_;
  }
  /// Every bus's CanopenBus::read_passive() into its slice of `feedback` (passive_joint_names()
  /// order); the status is the worst of the buses'. Call after read(). RT-safe.
  hal::HalStatus read_passive(std::span<hal::PassiveFeedback> feedback) noexcept override;
  /// Every bus's CanopenBus::poll_event(), buses in order, its indices those of joint_names() and
  /// passive_joint_names(). RT-safe.
  bool poll_event(hal::BusEvent& out) noexcept override;

  [[nodiscard]] std::size_t bus_count() const noexcept { return buses_.size(); }
  [[nodiscard]] const CanopenBus& bus(std::size_t b) const noexcept { return *buses_[b]; }
  /// Cycles since bus `b`'s oldest feedback (drives and encoders) was fresh. RT-safe.
  [[nodiscard]] std::uint64_t feedback_age(std::size_t b) const noexcept {
    return buses_[b]->feedback_age();
  }
  /// The bus whose communication fault tripped the layout, or -1 (not tripped). RT-safe.
  [[nodiscard]] int tripped_bus() const noexcept { return tripped_bus_; }
  /// Bus and joint index within it of joint `i` of joint_names().
  struct Slot {
    std::uint16_t bus = 0;
    std::uint16_t index = 0;
  };
  [[nodiscard]] Slot slot(std::size_t joint) const noexcept { return slots_[joint]; }

 private:
  CanopenBusConfig config_;
  std::vector<std::unique_ptr<CanopenBus>> buses_;
  std::vector<std::string> names_;
  std::vector<std::string> passive_names_;
  std::vector<Slot> slots_;
  std::vector<std::vector<int>> joint_of_slot_;  ///< [bus][index within it] → joint_names() index
  std::vector<int> passive_offset_;              ///< per bus: its first passive joint's index
  std::vector<std::vector<hal::JointFeedback>> feedback_;  ///< per bus, preallocated.
  std::vector<std::vector<hal::JointCommand>> commands_;   ///< per bus, preallocated.
  int tripped_bus_ = -1;
  bool reset_requested_ = false;
};

}  // namespace trocar::canopen
