// RT calls of the CANopen master and the SocketCAN-independent codecs allocate nothing.
// Linked with trocar::test_alloc (replaces malloc): never built under sanitizers.

#include <gtest/gtest.h>

#include <array>

#include "trocar/canopen/cia402.hpp"
#include "trocar/canopen/codec.hpp"
#include "trocar/canopen/drive_pdo.hpp"
#include "trocar/canopen/fd_pdo.hpp"
#include "trocar/sim_drive/drive_emulator.hpp"
#include "trocar/testing/allocation_counter.hpp"
#include "trocar/testing/canopen/emulated_bus.hpp"
#include "trocar/testing/canopen/layout_rig.hpp"

namespace trocar::canopen {
namespace {

using trocar::testing::ScopedAllocationCounter;

TEST(CanopenAllocationTest, ReadAndWriteAllocateNothingOverAThousandCycles) {
  auto hub = std::make_shared<testing::LoopbackHub>();
  testing::EmulatedDrives drives(hub, {1, 2});
  CanopenBus bus(testing::two_drive_config(), std::make_unique<testing::LoopbackEndpoint>(hub));
  bus.configure();
  bus.activate();
  std::vector<hal::JointFeedback> fb(2);
  std::vector<hal::JointCommand> cmd(2, {0.1, hal::DriveRequest::kEnable});
  std::uint64_t allocations = 0;
  for (int i = 0; i < 1000; ++i) {
    {
      const ScopedAllocationCounter counter;
      static_cast<void>(bus.read(fb));
      if (i == 500) cmd[0].request = hal::DriveRequest::kQuickStop;
      static_cast<void>(bus.write(cmd));
      allocations += counter.count();
    }
    drives.advance(std::chrono::milliseconds(1));  // the emulator may allocate: outside.
  }
  EXPECT_EQ(allocations, 0U);
  EXPECT_EQ(fb[1].state, hal::DriveState::kEnabled);
}

TEST(CanopenAllocationTest, FaultsAndTheReconfigurationOfARebootedDriveAllocateNothing) {
  auto hub = std::make_shared<testing::LoopbackHub>();
  testing::EmulatedDrives drives(hub, {1, 2});
  CanopenBus bus(testing::two_drive_config(), std::make_unique<testing::LoopbackEndpoint>(hub));
  bus.configure();
  bus.activate();
  testing::LoopbackEndpoint other(hub);
  std::vector<hal::JointFeedback> fb(2);
  std::vector<hal::JointCommand> cmd(2, {0.0, hal::DriveRequest::kEnable});
  std::uint64_t allocations = 0;
  for (int i = 0; i < 300; ++i) {
    if (i == 50) drives.deliver(0, encode_nmt(NmtCommand::kResetNode, 1));
    if (i == 60) static_cast<void>(other.send(encode_sync()));
    if (i == 70) {
      for (auto& c : cmd) c.request = hal::DriveRequest::kFaultReset;
    }
    {
      const ScopedAllocationCounter counter;
      static_cast<void>(bus.read(fb));
      static_cast<void>(bus.write(cmd));
      allocations += counter.count();
    }
    drives.advance(std::chrono::milliseconds(1));
  }
  EXPECT_EQ(allocations, 0U);
  EXPECT_EQ(bus.diagnostics(0).reconfigurations, 1U);
  EXPECT_EQ(fb[0].fault_code, 0);
}

TEST(CanopenAllocationTest, TheReconfigurationOfARebootedOrRefusingEncoderAllocatesNothing) {
  auto hub = std::make_shared<testing::LoopbackHub>();
  testing::EmulatedDrives nodes(hub, {1, 2});
  sim_drive::DriveEmulator& encoder = nodes.add_encoder(6);
  CanopenBusConfig c = testing::two_drive_config();
  c.boot_timeout = std::chrono::milliseconds(50);
  CanBusConfig b;
  b.name = "bus";
  b.interface = "loopback";
  b.max_bus_load = 0.9;
  b.drives = c.drives;
  EncoderNodeConfig p1;
  p1.joint = "p1";
  p1.node_id = 6;
  b.encoders = {p1};
  c.drives.clear();
  c.buses = {b};
  CanopenBus bus(c, std::make_unique<testing::LoopbackEndpoint>(hub));
  bus.configure();
  bus.activate();
  std::vector<hal::JointFeedback> fb(2);
  std::vector<hal::JointCommand> cmd(2, {0.0, hal::DriveRequest::kDisable});
  std::uint64_t allocations = 0;
  for (int i = 0; i < 400; ++i) {
    if (i == 20) {  // refused: an attempt fails and is retried 50 cycles later
      encoder.refuse_sdo_writes(od::kTpdoMapping);
      nodes.deliver(2, encode_nmt(NmtCommand::kResetNode, 6));
    }
    if (i == 100) encoder.refuse_sdo_writes(0);
    if (i == 200) nodes.deliver(2, encode_nmt(NmtCommand::kResetNode, 6));
    if (i == 300) {
      for (auto& command : cmd) command.request = hal::DriveRequest::kFaultReset;
    }
    {
      const ScopedAllocationCounter counter;
      static_cast<void>(bus.read(fb));
      static_cast<void>(bus.write(cmd));
      allocations += counter.count();
    }
    nodes.advance(std::chrono::milliseconds(1));  // the emulator may allocate: outside.
  }
  EXPECT_EQ(allocations, 0U);
  EXPECT_GE(bus.encoder_diagnostics(0).reconfiguration_failures, 1U);
  EXPECT_EQ(bus.encoder_diagnostics(0).reconfigurations, 2U);
  EXPECT_EQ(bus.encoder_age(0), 0U);
  EXPECT_EQ(fb[0].fault_code, 0);
}

TEST(CanopenAllocationTest, CodecsAndStateMachinesAllocateNothing) {
  const ScopedAllocationCounter counter;
  Sequencer seq;
  DriveStateMachine drive;
  drive.power_up();
  std::uint32_t sink = 0;
  for (int i = 0; i < 100; ++i) {
    drive.apply_controlword(
        seq.next(hal::DriveRequest::kEnable, decode_statusword(drive.statusword())));
    const Frame r = encode_rpdo1(1, OperationMode::kCyclicSynchronousTorque, {0x0F, 100, 5});
    const auto d = decode_rpdo1(r, OperationMode::kCyclicSynchronousTorque);
    const auto t = decode_tpdo1(encode_tpdo1(1, {0x27, 1, 2}));
    const SdoMessage m = decode_sdo(encode_sdo_download(1, 0x6060, 0, 10, 1), true);
    const auto e = decode_emcy(encode_emcy(1, {}), nullptr);
    sink += d->controlword + t->statusword + m.value + e->error_code + encode_sync().length;
  }
  EXPECT_EQ(counter.count(), 0U);
  EXPECT_GT(sink, 0U);
}

TEST(CanopenAllocationTest, TheFdCodecsAllocateNothing) {
  CanBusConfig bus;
  bus.fd = true;
  bus.data_bit_rate = 5'000'000;
  for (std::uint8_t n = 1; n <= 4; ++n) {
    DriveConfig d;
    d.node_id = n;
    bus.drives.push_back(d);
  }
  const BusPdoLayout layout = pdo_layout(bus, OperationMode::kCyclicSynchronousTorque, 127);
  std::array<DriveCommand, 4> commands{};
  std::uint64_t allocations = 0;
  std::int64_t sum = 0;
  {
    const ScopedAllocationCounter counter;
    for (int i = 0; i < 100; ++i) {
      commands[1].target_torque = static_cast<std::int16_t>(i);
      const Frame rpdo = encode_master_rpdo(layout.master_rpdos[0].cob_id,
                                            OperationMode::kCyclicSynchronousTorque, commands);
      const auto slice = decode_rpdo_slice(rpdo, layout.drives[1].rpdo.mapping);
      const auto fb = decode_fd_tpdo(encode_fd_tpdo(2, {0x0637, 1, i, 2, 3}, 1), 1);
      const auto position = decode_encoder_tpdo(encode_encoder_tpdo(7, 42, true), true);
      sum += (slice ? slice->target_torque : 0) + (fb ? fb->position_actual : 0) +
             static_cast<std::int64_t>(position.value_or(0));
    }
    allocations = counter.count();
  }
  EXPECT_EQ(allocations, 0U);
  EXPECT_EQ(sum, 2 * 4950 + 100 * 42);
}

TEST(CanopenAllocationTest, TheLayoutOfTwoFdBusesReadsAndWritesWithoutAllocatingThroughATrip) {
  CanopenBusConfig c;
  c.period_s = 0.001;
  EncoderNodeConfig p1;
  p1.joint = "p1";
  p1.node_id = 6;
  CanBusConfig a;
  a.name = "a";
  a.interface = "a";
  a.fd = true;
  a.data_bit_rate = 5'000'000;
  a.max_bus_load = 0.8;
  CanBusConfig b = a;
  b.name = "b";
  b.interface = "b";
  for (std::uint8_t n = 1; n <= 3; ++n) {
    DriveConfig d;
    d.name = "j" + std::to_string(n);
    d.node_id = n;
    (n < 3 ? a : b).drives.push_back(d);
  }
  b.encoders = {p1};
  c.buses = {a, b};
  testing::Rig rig(c);
  rig.boot();
  std::uint64_t allocations = 0;
  for (auto& cmd : rig.cmd) cmd = {0.1, hal::DriveRequest::kEnable};
  for (int i = 0; i < 600; ++i) {
    if (i == 300) {
      Frame e;
      e.error = true;
      e.id = 0x40;  // CAN_ERR_BUSOFF on bus b: the layout trips
      e.length = 8;
      rig.buses[1]->master->push(e);
    }
    if (i == 400) {
      for (auto& cmd : rig.cmd) cmd.request = hal::DriveRequest::kFaultReset;
    }
    {
      const ScopedAllocationCounter counter;
      static_cast<void>(rig.arm->read(rig.fb));
      static_cast<void>(rig.arm->write(rig.cmd));
      allocations += counter.count();
    }
    for (auto& bus : rig.buses) bus->advance(testing::kPeriod);  // the emulators may allocate
    if (i == 299) {
      ASSERT_EQ(rig.fb[0].state, hal::DriveState::kEnabled);
    }
    if (i == 350) {
      ASSERT_EQ(rig.arm->tripped_bus(), 1);
    }
  }
  EXPECT_EQ(allocations, 0U);
  EXPECT_EQ(rig.arm->tripped_bus(), -1);
}

}  // namespace
}  // namespace trocar::canopen
