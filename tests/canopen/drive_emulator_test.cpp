#include "trocar/sim_drive/drive_emulator.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "trocar/canopen/canopen_bus.hpp"
#include "trocar/canopen/drive_pdo.hpp"
#include "trocar/canopen/sdo_client.hpp"
#include "trocar/plant/plant.hpp"
#include "trocar/testing/canopen/emulated_bus.hpp"

namespace trocar::sim_drive {
namespace {

using canopen::testing::EmulatedDrives;
using canopen::testing::LoopbackEndpoint;
using canopen::testing::LoopbackHub;
namespace od = canopen::od;
namespace sdo_abort = canopen::sdo_abort;

class DriveEmulatorTest : public ::testing::Test {
 protected:
  std::uint32_t abort_of(std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                         std::uint8_t size) {
    try {
      sdo.download(3, index, sub, value, size);
    } catch (const canopen::SdoError& e) {
      return e.abort_code();
    }
    return 0;
  }
  /// Receives everything queued for the master side.
  std::vector<Frame> take() {
    std::vector<Frame> out;
    Frame f;
    while (master.receive(f) != canopen::IoStatus::kEmpty) out.push_back(f);
    return out;
  }
  void send(const Frame& f) {
    static_cast<void>(master.send(f));
    drives.advance(std::chrono::microseconds(100));
  }

  std::shared_ptr<LoopbackHub> hub = std::make_shared<LoopbackHub>();
  EmulatedDrives drives{hub, {3}};
  LoopbackEndpoint master{hub};
  canopen::SdoClient sdo{master, std::chrono::milliseconds(10)};
};

TEST_F(DriveEmulatorTest, AnnouncesBootUpAndEntersPreOperational) {
  auto shared = std::make_shared<LoopbackHub>();
  LoopbackEndpoint observer(shared);
  EmulatedDrives d(shared, {5});
  Frame f;
  ASSERT_EQ(observer.receive(f), canopen::IoStatus::kOk);
  EXPECT_EQ(f.id, 0x705U);
  EXPECT_EQ(f.data[0], 0x00);
  EXPECT_EQ(d.drive(0).nmt_state(), NmtState::kPreOperational);
}

TEST_F(DriveEmulatorTest, RefusesInvalidSdoWritesWithTheRightAbortCodes) {
  EXPECT_EQ(abort_of(od::kModesOfOperation, 0, 3, 1), sdo_abort::kInvalidValue);
  EXPECT_EQ(abort_of(od::kModesOfOperation, 0, 10, 2), sdo_abort::kLengthMismatch);
  EXPECT_EQ(abort_of(od::kPositionActual, 0, 1, 4), sdo_abort::kReadOnly);
  EXPECT_EQ(abort_of(0x2000, 0, 1, 4), sdo_abort::kNoObject);
  EXPECT_EQ(abort_of(od::kConsumerHeartbeatTime, 2, 1, 4), sdo_abort::kNoSubindex);
  // RPDO1 is valid by default: its mapping cannot change until it is invalidated.
  EXPECT_EQ(abort_of(od::kRpdoMapping, 0, 0, 1), sdo_abort::kDeviceState);
  EXPECT_EQ(abort_of(od::kRpdoCommunication, 1, 0x210, 4), sdo_abort::kInvalidValue);
  EXPECT_EQ(abort_of(od::kRpdoCommunication, 1, 0x203 | canopen::kPdoInvalid, 4), 0U);
  EXPECT_EQ(abort_of(od::kRpdoMapping, 0, 0, 1), 0U);
  EXPECT_EQ(abort_of(od::kRpdoMapping, 1, 0x60720010, 4), sdo_abort::kNotMappable);
  EXPECT_EQ(abort_of(od::kRpdoMapping, 1, 0x60400020, 4),
            sdo_abort::kNotMappable);  // 32 ≠ 16 bits.
  for (std::uint8_t s = 1; s <= 3; ++s) EXPECT_EQ(abort_of(od::kRpdoMapping, s, 0x607A0020, 4), 0U);
  EXPECT_EQ(abort_of(od::kRpdoMapping, 0, 3, 1), sdo_abort::kPdoLengthExceeded);  // 96 bits.
}

TEST_F(DriveEmulatorTest, SendsTpdosOnlyOnSyncAndOnlyWhenOperational) {
  ASSERT_EQ(abort_of(od::kTpdoCommunication, 1, 0x183 | canopen::kPdoInvalid, 4), 0U);
  ASSERT_EQ(abort_of(od::kTpdoMapping, 1, 0x60410010, 4), 0U);
  ASSERT_EQ(abort_of(od::kTpdoMapping, 0, 1, 1), 0U);
  ASSERT_EQ(abort_of(od::kTpdoCommunication, 2, 1, 1), 0U);
  ASSERT_EQ(abort_of(od::kTpdoCommunication, 1, 0x183, 4), 0U);
  take();
  send(canopen::encode_sync());
  EXPECT_TRUE(take().empty());  // pre-operational: no PDOs.
  send(canopen::encode_nmt(canopen::NmtCommand::kStart, 3));
  take();
  send(canopen::encode_sync());
  const auto frames = take();
  ASSERT_EQ(frames.size(), 1U);
  EXPECT_EQ(frames[0].id, 0x183U);
  ASSERT_EQ(frames[0].length, 2);
  EXPECT_EQ(frames[0].data[0], 0x40);  // switch on disabled
  EXPECT_EQ(frames[0].data[1], 0x02);  // + remote
}

TEST_F(DriveEmulatorTest, DelayedTpdosLeaveTheirDelayAfterTheSyncInOrder) {
  ASSERT_EQ(abort_of(od::kTpdoCommunication, 1, 0x183 | canopen::kPdoInvalid, 4), 0U);
  ASSERT_EQ(abort_of(od::kTpdoMapping, 1, 0x60410010, 4), 0U);
  ASSERT_EQ(abort_of(od::kTpdoMapping, 0, 1, 1), 0U);
  ASSERT_EQ(abort_of(od::kTpdoCommunication, 2, 1, 1), 0U);
  ASSERT_EQ(abort_of(od::kTpdoCommunication, 1, 0x183, 4), 0U);
  send(canopen::encode_nmt(canopen::NmtCommand::kStart, 3));
  take();
  drives.drive(0).delay_tpdos(std::chrono::milliseconds(5));
  send(canopen::encode_sync());  // + 0.1 ms
  drives.advance(std::chrono::milliseconds(2));
  send(canopen::encode_sync());
  drives.advance(std::chrono::milliseconds(2));  // 4.2 ms after the first SYNC
  EXPECT_TRUE(take().empty());
  drives.advance(std::chrono::milliseconds(1));  // 5.2 ms: the first one is due
  EXPECT_EQ(take().size(), 1U);
  drives.advance(std::chrono::milliseconds(2));  // 7.2 ms: the second (SYNC at 2.1 ms)
  EXPECT_EQ(take().size(), 1U);
  EXPECT_EQ(drives.drive(0).counters().tpdos_delayed, 2U);
  drives.drive(0).delay_tpdos(std::chrono::microseconds(0));
  send(canopen::encode_sync());
  EXPECT_EQ(take().size(), 1U);  // at once again
}

TEST_F(DriveEmulatorTest, AppliesSynchronousRpdoOnlyAtTheNextSync) {
  // Map RPDO1 as the master does: 0x6040, 0x6071.
  ASSERT_EQ(abort_of(od::kRpdoCommunication, 1, 0x203 | canopen::kPdoInvalid, 4), 0U);
  ASSERT_EQ(abort_of(od::kRpdoMapping, 1, 0x60400010, 4), 0U);
  ASSERT_EQ(abort_of(od::kRpdoMapping, 2, 0x60710010, 4), 0U);
  ASSERT_EQ(abort_of(od::kRpdoMapping, 0, 2, 1), 0U);
  ASSERT_EQ(abort_of(od::kRpdoCommunication, 2, 1, 1), 0U);
  ASSERT_EQ(abort_of(od::kRpdoCommunication, 1, 0x203, 4), 0U);
  send(canopen::encode_nmt(canopen::NmtCommand::kStart, 3));
  send(Frame::classic(0x203, {0x06, 0x00, 0x10, 0x00}));
  EXPECT_EQ(drives.drive(0).controlword(), 0);
  send(canopen::encode_sync());
  EXPECT_EQ(drives.drive(0).controlword(), 0x06);
  EXPECT_EQ(drives.drive(0).target_torque(), 16);
  EXPECT_EQ(drives.drive(0).state(), State::kReadyToSwitchOn);
}

TEST_F(DriveEmulatorTest, ProducesHeartbeatsAtTheConfiguredPeriod) {
  ASSERT_EQ(abort_of(od::kProducerHeartbeatTime, 0, 10, 2), 0U);
  take();
  for (int i = 0; i < 100; ++i) drives.advance(std::chrono::milliseconds(1));
  int heartbeats = 0;
  for (const Frame& f : take()) heartbeats += f.id == 0x703U ? 1 : 0;
  EXPECT_EQ(heartbeats, 10);
}

TEST_F(DriveEmulatorTest, AbortConnectionOptionOneFaultsTheDriveOnMasterLoss) {
  ASSERT_EQ(abort_of(od::kAbortConnectionOption, 0, 1, 2), 0U);
  ASSERT_EQ(abort_of(od::kConsumerHeartbeatTime, 1, (127U << 16) | 20U, 4), 0U);
  send(canopen::encode_nmt(canopen::NmtCommand::kStart, 3));
  send(canopen::encode_heartbeat(127, NmtState::kOperational));
  for (int i = 0; i < 19; ++i) drives.advance(std::chrono::milliseconds(1));
  EXPECT_FALSE(drives.drive(0).master_heartbeat_lost());
  drives.advance(std::chrono::milliseconds(2));
  EXPECT_TRUE(drives.drive(0).master_heartbeat_lost());
  EXPECT_EQ(drives.drive(0).state(), State::kFault);
  bool emcy = false;
  for (const Frame& f : take()) {
    if (f.id == 0x083U) emcy = f.data[0] == 0x30 && f.data[1] == 0x81;
  }
  EXPECT_TRUE(emcy);
}

/// Master side of one emulated drive: configured, started, enabled in CST with `torque` ‰.
class EmulatedDriveOnBusTest : public ::testing::Test {
 protected:
  void SetUp() override {
    bus->configure();
    bus->activate();
  }
  void cycle() {
    static_cast<void>(bus->read(fb));
    static_cast<void>(bus->write(cmd));
    drives.advance(std::chrono::milliseconds(1));
  }
  std::shared_ptr<LoopbackHub> hub = std::make_shared<LoopbackHub>();
  EmulatedDrives drives{hub, {1, 2}};
  std::unique_ptr<canopen::CanopenBus> bus = std::make_unique<canopen::CanopenBus>(
      canopen::testing::two_drive_config(), std::make_unique<LoopbackEndpoint>(hub));
  std::vector<hal::JointFeedback> fb = std::vector<hal::JointFeedback>(2);
  std::vector<hal::JointCommand> cmd =
      std::vector<hal::JointCommand>(2, {0.3, hal::DriveRequest::kEnable});
};

TEST_F(EmulatedDriveOnBusTest, NmtStopMakesAPoweredDriveQuickStopByItsAbortConnectionOption) {
  for (int i = 0; i < 100; ++i) cycle();
  ASSERT_EQ(drives.drive(0).state(), State::kOperationEnabled);
  ASSERT_GT(drives.drive(0).joint().velocity(), 1.0);
  // 0x6007 = 3 (the master's default): quick stop, then switch on disabled, braked.
  drives.deliver(0, canopen::encode_nmt(canopen::NmtCommand::kStop, 1));
  EXPECT_EQ(drives.drive(0).nmt_state(), NmtState::kStopped);
  EXPECT_EQ(drives.drive(0).state(), State::kQuickStopActive);
  EXPECT_EQ(drives.drive(0).counters().quick_stops, 1U);
  int n = 0;
  while (drives.drive(0).state() != State::kSwitchOnDisabled && n < 200) {
    cycle();
    ++n;
  }
  EXPECT_EQ(drives.drive(0).state(), State::kSwitchOnDisabled);
  EXPECT_LT(n, 60);  // ~1.5 rad/s braked by 1 N·m on 0.01 kg·m²: ~20 ms.
  EXPECT_EQ(drives.drive(0).joint().velocity(), 0.0);
  EXPECT_EQ(drives.drive(1).state(), State::kOperationEnabled);
}

TEST_F(EmulatedDriveOnBusTest, ResetNodeAnnouncesBootUpAndComesUpPoweredOffAndUnconfigured) {
  for (int i = 0; i < 100; ++i) cycle();
  LoopbackEndpoint observer(hub);
  drives.deliver(1, canopen::encode_nmt(canopen::NmtCommand::kResetNode, 2));
  Frame f;
  ASSERT_EQ(observer.receive(f), canopen::IoStatus::kOk);
  EXPECT_EQ(f.id, 0x702U);
  EXPECT_EQ(f.length, 1);
  EXPECT_EQ(f.data[0], 0x00);  // boot-up
  EXPECT_EQ(drives.drive(1).state(), State::kSwitchOnDisabled);
  EXPECT_EQ(drives.drive(1).nmt_state(), NmtState::kPreOperational);
  EXPECT_EQ(drives.drive(1).mode(), 0);
  EXPECT_EQ(drives.drive(1).joint().velocity(), 0.0);  // braked
}

// The whole qemu guest froze for 200 ms (master and emulator alike): the master sent nothing,
// and neither did the emulator run. Its consumer timer resumes where it stood, so the master's
// next heartbeat in time keeps the connection; a master that stays silent afterwards is lost
// after the rest of the consumer time, as without the stall.
TEST_F(DriveEmulatorTest, TheEmulatorsOwnStallDoesNotCountAgainstTheMastersHeartbeat) {
  ASSERT_EQ(abort_of(od::kAbortConnectionOption, 0, 1, 2), 0U);
  ASSERT_EQ(abort_of(od::kConsumerHeartbeatTime, 1, (127U << 16) | 20U, 4), 0U);
  send(canopen::encode_nmt(canopen::NmtCommand::kStart, 3));
  send(canopen::encode_heartbeat(127, NmtState::kOperational));
  for (int i = 0; i < 5; ++i) drives.advance(std::chrono::milliseconds(1));
  drives.advance(std::chrono::milliseconds(200));  // the freeze: one tick 200 ms after the last
  EXPECT_FALSE(drives.drive(0).master_heartbeat_lost());
  EXPECT_EQ(drives.drive(0).counters().own_stalls, 1U);
  // The master wakes up and goes on.
  send(canopen::encode_heartbeat(127, NmtState::kOperational));
  for (int i = 0; i < 10; ++i) drives.advance(std::chrono::milliseconds(1));
  EXPECT_FALSE(drives.drive(0).master_heartbeat_lost());
  // Then it falls silent: lost after the consumer time (20 ms), not later.
  for (int i = 0; i < 9; ++i) drives.advance(std::chrono::milliseconds(1));
  EXPECT_FALSE(drives.drive(0).master_heartbeat_lost());
  drives.advance(std::chrono::milliseconds(2));
  EXPECT_TRUE(drives.drive(0).master_heartbeat_lost());
  EXPECT_EQ(drives.drive(0).counters().master_heartbeat_losses, 1U);
}

TEST_F(DriveEmulatorTest, AMasterSilentThroughTheEmulatorsStallIsLostAfterTheRestOfItsTime) {
  ASSERT_EQ(abort_of(od::kConsumerHeartbeatTime, 1, (127U << 16) | 20U, 4), 0U);
  send(canopen::encode_nmt(canopen::NmtCommand::kStart, 3));
  send(canopen::encode_heartbeat(127, NmtState::kOperational));
  for (int i = 0; i < 15; ++i) drives.advance(std::chrono::milliseconds(1));
  drives.advance(std::chrono::milliseconds(100));  // stall: 15 ms of the 20 had passed
  EXPECT_FALSE(drives.drive(0).master_heartbeat_lost());
  for (int i = 0; i < 4; ++i) drives.advance(std::chrono::milliseconds(1));
  EXPECT_FALSE(drives.drive(0).master_heartbeat_lost());
  drives.advance(std::chrono::milliseconds(2));
  EXPECT_TRUE(drives.drive(0).master_heartbeat_lost());
}

TEST_F(DriveEmulatorTest, NoMasterHeartbeatEventBeforeTheFirstMasterHeartbeat) {
  ASSERT_EQ(abort_of(od::kConsumerHeartbeatTime, 1, (127U << 16) | 20U, 4), 0U);
  for (int i = 0; i < 100; ++i) drives.advance(std::chrono::milliseconds(1));
  EXPECT_FALSE(drives.drive(0).master_heartbeat_lost());
}

TEST(InertiaFrictionJointTest, AcceleratesUnderTorqueAndCoastsDownWithFriction) {
  InertiaFrictionJoint j;
  for (int i = 0; i < 100; ++i) j.step(0.1, 0.001);
  const double v = j.velocity();
  EXPECT_GT(v, 0.5);
  EXPECT_LT(v, 0.1 / 0.01 * 0.1);  // below the frictionless a·t.
  for (int i = 0; i < 2000; ++i) j.step(0.0, 0.001);
  EXPECT_LT(j.velocity(), 0.05 * v);
  j.brake();
  EXPECT_EQ(j.velocity(), 0.0);
}

TEST(DriveGroupTest, DrivesOfOnePlantStepItOncePerSyncAndReportItsEncoders) {
  auto hub = std::make_shared<LoopbackHub>();
  auto arm = std::make_unique<PlantArm>();
  PlantArm* plant = arm.get();
  ASSERT_EQ(plant->joint_count(), 2);
  const double counts = 4096.0 * 100.0 / 6.283185307179586;  // the plant's encoder (j10, j11)
  DriveEmulatorConfig scaling;
  scaling.counts_per_unit = scaling.velocity_counts_per_unit = counts;
  canopen::testing::EmulatedDrives drives(hub, {10, 11}, std::move(arm), scaling);
  auto config = canopen::testing::two_drive_config();
  config.period_s = 0.002;  // the plant follows the master's 0x1006
  for (std::size_t i = 0; i < 2; ++i) {
    config.drives[i].node_id = static_cast<std::uint8_t>(10 + i);
    config.drives[i].counts_per_unit = counts;
    config.drives[i].velocity_counts_per_unit = counts;
    config.drives[i].max_torque_permille = 5000;
  }
  auto endpoint = std::make_unique<LoopbackEndpoint>(hub);
  canopen::CanopenBus bus(config, std::move(endpoint));
  bus.configure();
  bus.activate();
  std::vector<hal::JointFeedback> fb(2);
  std::vector<hal::JointCommand> cmd(2, {0.0, hal::DriveRequest::kEnable});
  const auto cycle = [&] {
    static_cast<void>(bus.read(fb));
    static_cast<void>(bus.write(cmd));
    drives.advance(std::chrono::milliseconds(2));
  };
  for (int i = 0; i < 10; ++i) cycle();
  ASSERT_EQ(fb[0].state, hal::DriveState::kEnabled);
  const std::uint64_t steps_before = plant->steps();
  cmd[0].torque = 0.3;
  for (int i = 0; i < 100; ++i) cycle();
  EXPECT_EQ(plant->steps() - steps_before, 100U) << "one plant step per SYNC for both drives";
  EXPECT_DOUBLE_EQ(plant->period(), 0.002);
  EXPECT_GT(fb[0].position, 0.05);
  for (int j = 0; j < 2; ++j) {
    // The TPDO (read one cycle after the SYNC that produced it) carries the plant's encoder.
    EXPECT_NEAR(fb[static_cast<std::size_t>(j)].position, plant->plant().measured_position(j),
                std::abs(plant->plant().measured_velocity(j)) * 0.002 + 2.0 / counts);
  }
  // Disabled: the brake holds the joint where it was.
  for (auto& c : cmd) c = {0.0, hal::DriveRequest::kDisable};
  for (int i = 0; i < 100; ++i) cycle();
  const double held = fb[0].position;
  for (int i = 0; i < 100; ++i) cycle();
  EXPECT_EQ(fb[0].state, hal::DriveState::kDisabled);
  EXPECT_NEAR(fb[0].position, held, 5e-3);  // link held; the motor side moves with the spring
  bus.shutdown();
}

TEST(DriveGroupTest, QuickStopOnMasterLossCompletesForDrivesOfACoupledPlant) {
  // The coupled plant is stepped after the drives decide their torque, so a quick-stop ramp sees
  // its overshoot through zero only at its next decision. Regression: with 1 N·m on 0.03 kg·m²
  // (0.13 rad/s per 4 ms step, > 2 × stop_velocity) the ramp cycled around zero for ever and the
  // drive stayed in "quick stop active" after the master was SIGKILLed (HIL, 2026-12-12).
  auto hub = std::make_shared<LoopbackHub>();
  auto arm = std::make_unique<PlantArm>();
  const double counts = 4096.0 * 100.0 / 6.283185307179586;
  DriveEmulatorConfig scaling;
  scaling.counts_per_unit = scaling.velocity_counts_per_unit = counts;
  canopen::testing::EmulatedDrives drives(hub, {10, 11}, std::move(arm), scaling);
  auto config = canopen::testing::two_drive_config();
  config.period_s = 0.004;
  config.abort_connection_option = 3;  // 0x6007 = 3: quick stop on master loss
  config.quick_stop_option = 2;        // ramp, then switch on disabled
  config.master_heartbeat_ms = 20;
  config.drive_consumer_timeout_ms = 100;
  for (std::size_t i = 0; i < 2; ++i) {
    config.drives[i].node_id = static_cast<std::uint8_t>(10 + i);
    config.drives[i].counts_per_unit = counts;
    config.drives[i].velocity_counts_per_unit = counts;
    config.drives[i].max_torque_permille = 5000;
  }
  canopen::CanopenBus bus(config, std::make_unique<LoopbackEndpoint>(hub));
  bus.configure();
  bus.activate();
  std::vector<hal::JointFeedback> fb(2);
  std::vector<hal::JointCommand> cmd(2, {0.0, hal::DriveRequest::kEnable});
  for (int i = 0; i < 10; ++i) {
    static_cast<void>(bus.read(fb));
    static_cast<void>(bus.write(cmd));
    drives.advance(std::chrono::milliseconds(4));
  }
  ASSERT_EQ(fb[0].state, hal::DriveState::kEnabled);
  cmd[0].torque = 0.5;
  cmd[1].torque = -0.3;
  for (int i = 0; i < 50; ++i) {
    static_cast<void>(bus.read(fb));
    static_cast<void>(bus.write(cmd));
    drives.advance(std::chrono::milliseconds(4));
  }
  ASSERT_GT(std::abs(fb[0].velocity), 0.5);
  // The master goes silent (no SYNC, no heartbeat): consumer timeout, quick stop, ramp.
  int ms = 0;
  for (; ms < 3000; ++ms) {
    drives.advance(std::chrono::milliseconds(1));
    if (drives.drive(0).state() == State::kSwitchOnDisabled &&
        drives.drive(1).state() == State::kSwitchOnDisabled) {
      break;
    }
  }
  EXPECT_EQ(drives.drive(0).state(), State::kSwitchOnDisabled)
      << canopen::to_string(drives.drive(0).state());
  EXPECT_EQ(drives.drive(1).state(), State::kSwitchOnDisabled)
      << canopen::to_string(drives.drive(1).state());
  EXPECT_TRUE(drives.drive(0).master_heartbeat_lost());
  EXPECT_EQ(drives.drive(0).counters().quick_stops, 1U);
  // Consumer timeout (100 ms) plus the ramp: 0.5 rad/s·0.03 kg·m² / 1 N·m ≈ 15 ms at most here.
  EXPECT_LT(ms, 100 + 200);
}

/// Two drives on the default plant (joints 10, 11) behind a CanopenBus at `period_s`.
struct PlantOnBus {
  explicit PlantOnBus(double period_s) {
    const double counts = 4096.0 * 100.0 / 6.283185307179586;  // the plant's encoder
    DriveEmulatorConfig scaling;
    scaling.counts_per_unit = scaling.velocity_counts_per_unit = counts;
    auto a = std::make_unique<PlantArm>();
    arm = a.get();
    drives = std::make_unique<canopen::testing::EmulatedDrives>(
        hub, std::vector<std::uint8_t>{10, 11}, std::move(a), scaling);
    auto config = canopen::testing::two_drive_config();
    config.period_s = period_s;
    for (std::size_t i = 0; i < 2; ++i) {
      config.drives[i].node_id = static_cast<std::uint8_t>(10 + i);
      config.drives[i].counts_per_unit = counts;
      config.drives[i].velocity_counts_per_unit = counts;
      config.drives[i].max_torque_permille = 5000;
    }
    bus = std::make_unique<canopen::CanopenBus>(config, std::make_unique<LoopbackEndpoint>(hub));
    bus->configure();
    bus->activate();
  }
  /// One master cycle (read, write + SYNC), then `gap` of time before the next.
  void cycle(std::chrono::nanoseconds gap) {
    static_cast<void>(bus->read(fb));
    static_cast<void>(bus->write(cmd));
    drives->advance(gap);
  }
  std::shared_ptr<LoopbackHub> hub = std::make_shared<LoopbackHub>();
  PlantArm* arm = nullptr;
  std::unique_ptr<canopen::testing::EmulatedDrives> drives;
  std::unique_ptr<canopen::CanopenBus> bus;
  std::vector<hal::JointFeedback> fb = std::vector<hal::JointFeedback>(2);
  std::vector<hal::JointCommand> cmd =
      std::vector<hal::JointCommand>(2, {0.0, hal::DriveRequest::kEnable});
};

TEST(DriveGroupTest, ALateSyncStepsThePlantByTheWallClockTimeSinceThePreviousSync) {
  PlantOnBus p(0.004);
  for (int i = 0; i < 10; ++i) p.cycle(std::chrono::milliseconds(4));
  ASSERT_EQ(p.fb[0].state, hal::DriveState::kEnabled);
  p.cmd[0].torque = 0.3;
  std::uint64_t steps = p.arm->steps();
  for (int i = 0; i < 20; ++i) p.cycle(std::chrono::milliseconds(4));
  EXPECT_EQ(p.arm->steps() - steps, 20U) << "on time: one period per SYNC";
  EXPECT_EQ(p.drives->group().catch_up_steps(), 0U);
  // A period stretched to 12 ms (a late master): the next SYNC steps the 3 periods that really
  // elapsed, with the torque the drives held over the gap.
  p.cycle(std::chrono::milliseconds(12));
  steps = p.arm->steps();
  p.cycle(std::chrono::milliseconds(4));
  EXPECT_EQ(p.arm->steps() - steps, 3U);
  EXPECT_EQ(p.drives->group().catch_up_steps(), 2U);
  // Jitter below half a period is not a period: 5.9 ms rounds to one.
  p.cycle(std::chrono::microseconds(5900));
  steps = p.arm->steps();
  p.cycle(std::chrono::milliseconds(4));
  EXPECT_EQ(p.arm->steps() - steps, 1U);
  // A stall of 1 s (250 periods) is caught up by at most kMaxCatchUpPeriods (4) before the
  // drives answer; the other 246 are dropped, and counted.
  EXPECT_EQ(p.drives->group().dropped_periods(), 0U);
  p.cycle(std::chrono::seconds(1));
  steps = p.arm->steps();
  p.cycle(std::chrono::milliseconds(4));
  EXPECT_EQ(p.arm->steps() - steps, static_cast<std::uint64_t>(DriveGroup::kMaxCatchUpPeriods));
  EXPECT_EQ(p.drives->group().catch_up_steps(), 2U + DriveGroup::kMaxCatchUpPeriods - 1U);
  EXPECT_EQ(p.drives->group().dropped_periods(), 250U - DriveGroup::kMaxCatchUpPeriods);
  p.bus->shutdown();
}

TEST(DriveGroupTest, JitteredSyncsStepThePlantByTheElapsedPeriodsNotOnceMorePerLateSync) {
  PlantOnBus p(0.004);
  for (int i = 0; i < 10; ++i) p.cycle(std::chrono::milliseconds(4));
  ASSERT_EQ(p.fb[0].state, hal::DriveState::kEnabled);
  // A master that wakes 2.5 ms late every other cycle (a loaded guest): SYNC gaps of 6.5 and
  // 1.5 ms, 4 ms on average. 100 SYNCs span 100 periods; the plant steps as many (give or take
  // the one it runs ahead after a late SYNC), not one more per late SYNC (150).
  const std::uint64_t steps = p.arm->steps();
  for (int i = 0; i < 50; ++i) {
    p.cycle(std::chrono::microseconds(6500));
    p.cycle(std::chrono::microseconds(1500));
  }
  EXPECT_LE(p.arm->steps() - steps, 101U);
  EXPECT_GE(p.arm->steps() - steps, 100U);
  EXPECT_EQ(p.drives->group().dropped_periods(), 0U);
  p.bus->shutdown();
}

TEST(DriveGroupTest, TheBrakeHoldsBothLinksAfterDisableAgainstGravity) {
  PlantOnBus p(0.004);
  for (int i = 0; i < 10; ++i) p.cycle(std::chrono::milliseconds(4));
  ASSERT_EQ(p.fb[0].state, hal::DriveState::kEnabled);
  // Move both joints off their rest pose, then take the torque away.
  p.cmd[0].torque = 0.5;
  p.cmd[1].torque = -0.5;
  for (int i = 0; i < 100; ++i) p.cycle(std::chrono::milliseconds(4));
  for (auto& c : p.cmd) c = {0.0, hal::DriveRequest::kDisable};
  p.cycle(std::chrono::milliseconds(4));
  p.cycle(std::chrono::milliseconds(4));
  ASSERT_EQ(p.fb[0].state, hal::DriveState::kDisabled);
  ASSERT_EQ(p.fb[1].state, hal::DriveState::kDisabled);
  // The brake clamps the rotor where it engaged; the link settles on the elastic transmission
  // (joint 11's spring is 2 N·m/rad) within 1 s, then stays.
  const double m10 = p.arm->plant().motor_position(0);
  const double m11 = p.arm->plant().motor_position(1);
  for (int i = 0; i < 250; ++i) p.cycle(std::chrono::milliseconds(4));
  const double q10 = p.arm->plant().link_position(0);
  const double q11 = p.arm->plant().link_position(1);
  for (int i = 0; i < 1250; ++i) p.cycle(std::chrono::milliseconds(4));  // 5 s braked
  EXPECT_NEAR(p.arm->plant().motor_position(0), m10, 0.05);  // the rotor's give under the load
  EXPECT_NEAR(p.arm->plant().motor_position(1), m11, 0.05);
  EXPECT_NEAR(p.arm->plant().link_position(0), q10, 1e-4);
  EXPECT_NEAR(p.arm->plant().link_position(1), q11, 1e-4);
  EXPECT_NEAR(p.arm->plant().link_velocity(0), 0.0, 1e-3);
  EXPECT_NEAR(p.arm->plant().link_velocity(1), 0.0, 1e-3);
  // The master gone (no SYNC at all): the brake holds the links still.
  p.bus->shutdown();
  for (int i = 0; i < 2000; ++i) p.drives->advance(std::chrono::milliseconds(1));
  EXPECT_NEAR(p.arm->plant().link_position(0), q10, 1e-4);
  EXPECT_NEAR(p.arm->plant().link_position(1), q11, 1e-4);
}

TEST(PlantArmTest, SixteenRk4SubstepsPerFourMsFollowTwentyThroughTrackingHoldingAndRest) {
  // The HIL emulator's --max-substep 2.5e-4 (16 substeps per 4 ms) against 2e-4 (20): the same
  // trajectory through PD tracking, holding still and rest, where joint 11's smoothed Coulomb
  // seal friction is stiffest (RK4 bound h < 2.8e-4 s). 14 substeps (2.86e-4 s) chatter at rest.
  const auto make = [](int substeps) {
    plant::PlantConfig c = plant::laparoscopic_arm_defaults();
    c.integration.control_period = 0.004;
    c.integration.substeps = substeps;
    auto p = std::make_unique<plant::Plant>(c);
    p->reset();
    return p;
  };
  auto ref = make(20);
  auto fast = make(16);
  double max_dq = 0.0;
  for (int i = 0; i < 5000; ++i) {
    const double t = i * 0.004;
    const double ts = std::min(t, 5.0);
    const double target0 = t < 10.0 ? 0.3 * std::sin(ts) : 0.0;
    const double target1 = t < 10.0 ? -0.2 * std::sin(1.3 * ts) : 0.0;
    for (plant::Plant* p : {ref.get(), fast.get()}) {
      std::vector<double> u{
          20.0 * (target0 - p->measured_position(0)) - p->measured_velocity(0),
          8.0 * (target1 - p->measured_position(1)) - 0.3 * p->measured_velocity(1)};
      if (t >= 15.0) u = {0.0, 0.0};  // rest: friction alone
      static_cast<void>(p->step(u));
    }
    for (int j = 0; j < 2; ++j) {
      max_dq = std::max(max_dq, std::abs(fast->link_position(j) - ref->link_position(j)));
    }
  }
  EXPECT_LT(max_dq, 2e-5);
  EXPECT_NEAR(fast->link_velocity(1), ref->link_velocity(1), 1e-4);
}

}  // namespace
}  // namespace trocar::sim_drive
