#pragma once
// Test harness: emulated CiA 402 drives (a sim_drive::DriveGroup, optionally moving one
// shared trocar::plant arm) and a CanopenBus on one in-memory loopback bus, stepped in simulated
// time (deterministic, no kernel, no threads).

#include <chrono>
#include <memory>
#include <vector>

#include "trocar/canopen/canopen_bus.hpp"
#include "trocar/sim_drive/drive_group.hpp"
#include "trocar/testing/canopen/loopback_bus.hpp"

namespace trocar::canopen::testing {

class EmulatedDrives {
 public:
  /// `arm`: the drives move its tracked joints in node order; null: InertiaFrictionJoint each.
  /// `base`: every drive's config but the node id (scaling must match the master's).
  explicit EmulatedDrives(std::shared_ptr<LoopbackHub> hub, std::vector<std::uint8_t> nodes,
                          std::unique_ptr<sim_drive::PlantArm> arm = nullptr,
                          const sim_drive::DriveEmulatorConfig& base = {})
      : hub_(hub), endpoint_(hub), group_(std::move(arm)) {
    for (const std::uint8_t n : nodes) {
      sim_drive::DriveEmulatorConfig c = base;
      c.node_id = n;
      group_.add(c);
    }
    group_.power_on(now_, endpoint_);
    hub_->pump = [this] { advance(std::chrono::microseconds(200)); };
  }
  ~EmulatedDrives() { hub_->pump = nullptr; }
  EmulatedDrives(const EmulatedDrives&) = delete;
  EmulatedDrives& operator=(const EmulatedDrives&) = delete;

  /// Lets the drives process what is queued, then advances time by dt and ticks them.
  void advance(std::chrono::nanoseconds dt) {
    Frame f;
    while (endpoint_.receive(f) != IoStatus::kEmpty) group_.handle(f, now_, endpoint_);
    now_ += dt;
    group_.tick(now_, endpoint_);
  }
  /// Adds a CiA 406 encoder node `node` (drive(size() - 1)), powered on now (its boot-up
  /// message is on the bus), reading its joint in `counts_per_unit` counts per rad.
  sim_drive::DriveEmulator& add_encoder(std::uint8_t node,
                                        double counts_per_unit = 4096.0 / 6.283185307179586) {
    sim_drive::DriveEmulatorConfig c;
    c.node_id = node;
    c.counts_per_unit = counts_per_unit;
    c.encoder = true;
    sim_drive::DriveEmulator& e = group_.add_encoder(c);
    e.power_on(now_, endpoint_);
    return e;
  }
  sim_drive::DriveEmulator& drive(std::size_t i) { return group_.drive(i); }
  /// Hands `frame` to drive i alone, as if only it had received it (the master does not see it).
  void deliver(std::size_t i, const Frame& frame) {
    group_.drive(i).handle(frame, now_, endpoint_);
  }
  sim_drive::DriveGroup& group() { return group_; }
  LoopbackEndpoint& endpoint() { return endpoint_; }

 private:
  std::shared_ptr<LoopbackHub> hub_;
  LoopbackEndpoint endpoint_;
  sim_drive::DriveGroup group_;
  std::chrono::nanoseconds now_{0};
};

inline CanopenBusConfig two_drive_config() {
  CanopenBusConfig c;
  c.interface = "loopback";
  c.period_s = 0.001;
  DriveConfig a;
  a.name = "j10";
  a.node_id = 1;
  DriveConfig b;
  b.name = "j11";
  b.node_id = 2;
  c.drives = {a, b};
  return c;
}

}  // namespace trocar::canopen::testing
