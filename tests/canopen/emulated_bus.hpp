#pragma once
// Test harness: emulated CiA 402 drives and a CanopenBus on one in-memory loopback bus, stepped
// in simulated time (deterministic, no kernel, no threads).

#include <chrono>
#include <memory>
#include <vector>

#include "loopback_bus.hpp"
#include "trocar/canopen/canopen_bus.hpp"
#include "trocar/drive_emulator/drive_emulator.hpp"

namespace trocar::canopen::testing {

class EmulatedDrives {
 public:
  explicit EmulatedDrives(std::shared_ptr<LoopbackHub> hub, std::vector<std::uint8_t> nodes)
      : hub_(hub), endpoint_(hub) {
    for (const std::uint8_t n : nodes) {
      drive_emulator::DriveEmulatorConfig c;
      c.node_id = n;
      drives_.push_back(std::make_unique<drive_emulator::DriveEmulator>(c, nullptr));
      drives_.back()->power_on(now_, endpoint_);
    }
    hub_->pump = [this] { advance(std::chrono::microseconds(200)); };
  }
  ~EmulatedDrives() { hub_->pump = nullptr; }
  EmulatedDrives(const EmulatedDrives&) = delete;
  EmulatedDrives& operator=(const EmulatedDrives&) = delete;

  /// Lets the drives process what is queued, then advances time by dt and ticks them.
  void advance(std::chrono::nanoseconds dt) {
    Frame f;
    while (endpoint_.receive(f) != IoStatus::kEmpty) {
      for (auto& d : drives_) d->handle(f, now_, endpoint_);
    }
    now_ += dt;
    for (auto& d : drives_) d->tick(now_, endpoint_);
  }
  drive_emulator::DriveEmulator& drive(std::size_t i) { return *drives_[i]; }
  LoopbackEndpoint& endpoint() { return endpoint_; }

 private:
  std::shared_ptr<LoopbackHub> hub_;
  LoopbackEndpoint endpoint_;
  std::vector<std::unique_ptr<drive_emulator::DriveEmulator>> drives_;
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
