#pragma once
// Test harness: a CanopenLayoutBus over several in-memory loopback buses, each with emulated
// CiA 402 drives and CiA 406 encoder nodes (sim_drive::DriveGroup, one per bus) and a listener
// that sees every frame on its wire; stepped in simulated time (deterministic, no threads).

#include <gtest/gtest.h>

#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "trocar/canopen/layout_bus.hpp"
#include "trocar/sim_drive/drive_group.hpp"
#include "trocar/testing/canopen/loopback_bus.hpp"

namespace trocar::canopen::testing {

inline constexpr std::chrono::microseconds kPeriod{1000};

/// One bus of the rig: its hub, the emulated nodes on it, the master's endpoint and a listener
/// that sees every frame on the wire.
struct BusRig {
  explicit BusRig(const CanBusConfig& config)
      : hub(std::make_shared<LoopbackHub>()), nodes(hub), listener(hub) {
    for (const DriveConfig& d : config.drives) {
      sim_drive::DriveEmulatorConfig e;
      e.node_id = d.node_id;
      e.fd = config.fd;
      if (d.link_encoder.enabled) e.link_counts_per_unit = d.link_encoder.counts_per_unit;
      group.add(e);
    }
    for (const EncoderNodeConfig& n : config.encoders) {
      sim_drive::DriveEmulatorConfig e;
      e.node_id = n.node_id;
      e.fd = config.fd;
      e.counts_per_unit = n.counts_per_unit;
      group.add_encoder(e);
    }
    group.power_on(now, nodes);
  }
  void advance(std::chrono::nanoseconds dt) {
    Frame f;
    while (nodes.receive(f) != IoStatus::kEmpty) group.handle(f, now, nodes);
    now += dt;
    group.tick(now, nodes);
  }
  /// The frames on the wire since the last call.
  std::vector<Frame> wire() {
    std::vector<Frame> out;
    Frame f;
    while (listener.receive(f) != IoStatus::kEmpty) out.push_back(f);
    return out;
  }
  std::shared_ptr<LoopbackHub> hub;
  LoopbackEndpoint nodes;
  LoopbackEndpoint listener;
  sim_drive::DriveGroup group;
  std::chrono::nanoseconds now{0};
  LoopbackEndpoint* master = nullptr;
};

struct Rig {
  explicit Rig(const CanopenBusConfig& config) {
    std::vector<std::unique_ptr<Transport>> transports;
    for (const CanBusConfig& b : config.buses) {
      buses.push_back(std::make_unique<BusRig>(b));
      auto endpoint = std::make_unique<LoopbackEndpoint>(buses.back()->hub);
      buses.back()->master = endpoint.get();
      transports.push_back(std::move(endpoint));
    }
    // Lifecycle (SDO, NMT start) waits on one bus at a time: every bus's nodes move on.
    for (auto& b : buses) {
      b->hub->pump = [this] {
        for (auto& r : buses) r->advance(std::chrono::microseconds(200));
      };
    }
    arm = std::make_unique<CanopenLayoutBus>(config, std::vector<std::string>{},
                                             std::move(transports));
    fb.assign(arm->joint_names().size(), {});
    cmd.assign(arm->joint_names().size(), {});
  }
  ~Rig() {
    arm.reset();
    for (auto& b : buses) b->hub->pump = nullptr;
  }
  void boot() {
    arm->configure();
    arm->activate();
    for (auto& b : buses) static_cast<void>(b->wire());
  }
  hal::HalStatus cycle() {
    const hal::HalStatus r = arm->read(fb);
    static_cast<void>(arm->write(cmd));
    for (auto& b : buses) b->advance(kPeriod);
    return r;
  }
  void enable(double torque) {
    for (auto& c : cmd) c = {torque, hal::DriveRequest::kEnable};
    for (int i = 0; i < 30; ++i) cycle();
    for (std::size_t i = 0; i < fb.size(); ++i) {
      ASSERT_EQ(fb[i].state, hal::DriveState::kEnabled) << arm->joint_names()[i];
    }
  }
  sim_drive::DriveEmulator& node(std::size_t b, std::size_t i) { return buses[b]->group.drive(i); }

  std::vector<std::unique_ptr<BusRig>> buses;
  std::unique_ptr<CanopenLayoutBus> arm;
  std::vector<hal::JointFeedback> fb;
  std::vector<hal::JointCommand> cmd;
};

}  // namespace trocar::canopen::testing
