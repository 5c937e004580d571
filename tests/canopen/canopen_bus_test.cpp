#include "trocar/canopen/canopen_bus.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "trocar/canopen/bus_load.hpp"
#include "trocar/canopen/fd_pdo.hpp"
#include "trocar/canopen/sdo_client.hpp"
#include "trocar/testing/canopen/emulated_bus.hpp"

namespace trocar::canopen {
namespace {

using hal::DriveRequest;
using hal::DriveState;
using hal::HalStatus;
using testing::EmulatedDrives;
using ::testing::HasSubstr;
using testing::LoopbackEndpoint;
using testing::LoopbackHub;

class CanopenBusTest : public ::testing::Test {
 protected:
  void make(CanopenBusConfig config, std::vector<std::uint8_t> nodes = {1, 2}) {
    drives = std::make_unique<EmulatedDrives>(hub, nodes);
    auto endpoint = std::make_unique<LoopbackEndpoint>(hub);
    master_endpoint = endpoint.get();
    bus = std::make_unique<CanopenBus>(std::move(config), std::move(endpoint));
    fb.assign(bus->config().drives.size(), {});
    cmd.assign(bus->config().drives.size(), {});
  }
  /// One control cycle: read, command, write, then the drives run for one period.
  HalStatus cycle() {
    const HalStatus r = bus->read(fb);
    last_write = bus->write(cmd);
    drives->advance(std::chrono::milliseconds(1));
    return r;
  }
  /// One period in which the master stays silent (no SYNC, no heartbeat), still reading.
  HalStatus silent_cycle() {
    const HalStatus r = bus->read(fb);
    drives->advance(std::chrono::milliseconds(1));
    return r;
  }
  void request(DriveRequest r, double torque = 0.0) {
    for (auto& c : cmd) c = {torque, r};
  }
  int cycles_until(DriveState s, int limit) {
    for (int i = 1; i <= limit; ++i) {
      cycle();
      bool all = true;
      for (const auto& f : fb) all = all && f.state == s;
      if (all) return i;
    }
    return -1;
  }
  void boot() {
    bus->configure();
    bus->activate();
  }

  std::shared_ptr<LoopbackHub> hub = std::make_shared<LoopbackHub>();
  std::unique_ptr<EmulatedDrives> drives;
  LoopbackEndpoint* master_endpoint = nullptr;
  std::unique_ptr<CanopenBus> bus;
  std::vector<hal::JointFeedback> fb;
  std::vector<hal::JointCommand> cmd;
  HalStatus last_write = HalStatus::kOk;
};

TEST_F(CanopenBusTest, ConfiguresDrivesBySdoInCstModeWithMasterHeartbeatAbortOption) {
  make(testing::two_drive_config());
  bus->configure();
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(drives->drive(i).mode(), 10);
    EXPECT_EQ(drives->drive(i).nmt_state(), NmtState::kPreOperational);
  }
  // Read back what the master wrote through an independent SDO client.
  LoopbackEndpoint probe(hub);
  SdoClient sdo(probe, std::chrono::milliseconds(50));
  EXPECT_EQ(sdo.upload(2, od::kAbortConnectionOption, 0), 3U);
  EXPECT_EQ(sdo.upload(2, od::kConsumerHeartbeatTime, 1), (127U << 16) | 50U);
  EXPECT_EQ(sdo.upload(2, od::kProducerHeartbeatTime, 0), 20U);
  EXPECT_EQ(sdo.upload(2, od::kTpdoMapping, 0), 3U);
  EXPECT_EQ(sdo.upload(2, od::kTpdoMapping, 1), 0x60410010U);
  EXPECT_EQ(sdo.upload(2, od::kRpdoMapping, 2), 0x60710010U);
  EXPECT_EQ(sdo.upload(2, od::kTpdoCommunication + 1, 1), 0x282U);
}

TEST_F(CanopenBusTest, ActivateStartsNodesAndEnableSequenceReachesOperationEnabled) {
  make(testing::two_drive_config());
  boot();
  EXPECT_EQ(drives->drive(0).nmt_state(), NmtState::kOperational);
  request(DriveRequest::kEnable);
  const int n = cycles_until(DriveState::kEnabled, 20);
  ASSERT_GT(n, 0);
  EXPECT_LE(n, 6);  // 3 controlword steps + 1 cycle of PDO latency each way.
  EXPECT_EQ(drives->drive(0).state(), State::kOperationEnabled);
  EXPECT_EQ(bus->diagnostics(0).controlword, cw::kEnableOperation);
}

TEST_F(CanopenBusTest, FollowsCstTorqueAndReportsScaledFeedback) {
  make(testing::two_drive_config());
  boot();
  request(DriveRequest::kEnable);
  ASSERT_GT(cycles_until(DriveState::kEnabled, 20), 0);
  request(DriveRequest::kEnable, 0.25);
  for (int i = 0; i < 200; ++i) EXPECT_EQ(cycle(), HalStatus::kOk) << i;
  EXPECT_EQ(drives->drive(1).target_torque(), 250);  // per mille of 1 N·m rated.
  for (const auto& f : fb) {
    EXPECT_NEAR(f.effort, 0.25, 1e-9);
    EXPECT_GT(f.velocity, 0.5);
    EXPECT_GT(f.position, 0.05);
    EXPECT_EQ(f.age_cycles, 0U);
    EXPECT_EQ(f.fault_code, 0);
  }
  EXPECT_NEAR(fb[0].position, drives->drive(0).joint().position(), 2.0 / 651.9);
}

TEST_F(CanopenBusTest, ClampsTorqueToMaxTorquePermille) {
  auto c = testing::two_drive_config();
  c.drives[0].max_torque_permille = 300;
  make(c);
  boot();
  request(DriveRequest::kEnable, 5.0);
  ASSERT_GT(cycles_until(DriveState::kEnabled, 20), 0);
  cycle();
  EXPECT_EQ(drives->drive(0).target_torque(), 300);
  EXPECT_EQ(drives->drive(1).target_torque(), 1000);
}

TEST_F(CanopenBusTest, DriveQuickStopsWhenMasterHeartbeatIsLost) {
  make(testing::two_drive_config());
  boot();
  request(DriveRequest::kEnable, 0.3);
  ASSERT_GT(cycles_until(DriveState::kEnabled, 20), 0);
  for (int i = 0; i < 100; ++i) cycle();
  ASSERT_GT(drives->drive(0).joint().velocity(), 1.0);
  // The master goes silent (e.g. the daemon was killed): within the 50 ms consumer time plus one
  // heartbeat period the drives quick-stop (0x6007 = 3) and announce EMCY 0x8130.
  int n = 0;
  while (drives->drive(0).counters().quick_stops == 0 && n < 200) {
    silent_cycle();
    ++n;
  }
  EXPECT_LE(n, 50 + 10 + 2);
  EXPECT_EQ(drives->drive(1).counters().quick_stops, 1U);
  silent_cycle();
  // The drive's EMCY arrives; the master's own view is stale TPDOs (it sent no SYNC).
  EXPECT_EQ(bus->diagnostics(0).last_emcy.error_code, kEmcyHeartbeat);
  EXPECT_EQ(fb[0].fault_code, kEmcyRpdoTimeout);
  // The ramp (1 N·m on 0.01 kg·m²) stops ~1.5 rad/s within ~20 ms, then switch on disabled.
  n = 0;
  while (drives->drive(0).state() != State::kSwitchOnDisabled && n < 200) {
    silent_cycle();
    ++n;
  }
  EXPECT_EQ(drives->drive(0).state(), State::kSwitchOnDisabled);
  EXPECT_LT(n, 60);
  EXPECT_EQ(drives->drive(0).joint().velocity(), 0.0);
}

TEST_F(CanopenBusTest, ReportsHeartbeatLossOfADriveAsLatchedFault) {
  make(testing::two_drive_config());
  boot();
  request(DriveRequest::kEnable);
  ASSERT_GT(cycles_until(DriveState::kEnabled, 20), 0);
  drives->drive(1).set_silent(true);
  int n = 0;
  while (fb[1].fault_code != kEmcyHeartbeat && n < 300) {
    cycle();
    ++n;
  }
  EXPECT_EQ(fb[1].fault_code, kEmcyHeartbeat);
  EXPECT_EQ(fb[1].state, DriveState::kFault);
  EXPECT_GE(n, 100 - 20);  // heartbeat_timeout_ms after the last heartbeat (period 20 ms).
  EXPECT_LE(n, 125);
  EXPECT_EQ(fb[0].fault_code, 0);
  // While latched, kEnable is not honoured: the master quick-stops that drive.
  EXPECT_EQ(bus->diagnostics(1).controlword, cw::kQuickStop);
  // Back on the bus: the master configures it again (whatever happened while it was silent),
  // the fault stays latched until a reset, which then clears it.
  drives->drive(1).set_silent(false);
  n = 0;
  while (bus->diagnostics(1).reconfigurations == 0 && n < 200) {
    cycle();
    ++n;
  }
  EXPECT_EQ(bus->diagnostics(1).reconfigurations, 1U);
  EXPECT_LE(n, 20 + 35);  // its next heartbeat (20 ms), then the re-configuration.
  for (int i = 0; i < 5; ++i) cycle();
  EXPECT_EQ(fb[1].fault_code, kEmcyHeartbeat);  // still latched.
  cmd[1].request = DriveRequest::kFaultReset;
  cycle();
  cycle();
  EXPECT_EQ(fb[1].fault_code, 0);
}

TEST_F(CanopenBusTest, StoppedDriveIsReconfiguredAndStartedAndTracksAgainAfterReset) {
  make(testing::two_drive_config());
  boot();
  request(DriveRequest::kEnable, 0.05);
  ASSERT_GT(cycles_until(DriveState::kEnabled, 20), 0);
  for (int i = 0; i < 20; ++i) cycle();
  drives->deliver(0, encode_nmt(NmtCommand::kStop, 1));
  cycle();
  cycle();
  ASSERT_EQ(fb[0].fault_code, kEmcyNmtState | 0x04);
  // The supervisor's safe state: drives disabled; its reset: 10 cycles of fault reset.
  request(DriveRequest::kDisable);
  int n = 0;
  while (bus->diagnostics(0).reconfigurations == 0 && n < 200) {
    cycle();
    ++n;
  }
  EXPECT_EQ(drives->drive(0).nmt_state(), NmtState::kOperational);
  EXPECT_LE(n, 40);  // NMT pre-op, 28 SDO writes one cycle each, NMT start.
  EXPECT_EQ(bus->diagnostics(0).reconfiguration_failures, 0U);
  request(DriveRequest::kFaultReset);
  for (int i = 0; i < 10; ++i) cycle();
  EXPECT_EQ(fb[0].fault_code, 0);
  request(DriveRequest::kEnable, 0.05);
  const int enable = cycles_until(DriveState::kEnabled, 20);
  EXPECT_GT(enable, 0);
  EXPECT_LE(enable, 6);
  for (int i = 0; i < 20; ++i) cycle();
  EXPECT_EQ(drives->drive(0).target_torque(), 50);
  EXPECT_EQ(fb[0].age_cycles, 0U);
  EXPECT_EQ(fb[0].fault_code, 0);
}

TEST_F(CanopenBusTest, RebootedDriveGetsItsConfigurationBackAndAnEarlyResetIsHonouredOnceItIs) {
  auto c = testing::two_drive_config();
  c.mode = OperationMode::kCyclicSynchronousPosition;
  make(c);
  boot();
  request(DriveRequest::kEnable);
  ASSERT_GT(cycles_until(DriveState::kEnabled, 20), 0);
  drives->deliver(1, encode_nmt(NmtCommand::kResetNode, 2));
  ASSERT_EQ(drives->drive(1).mode(), 0);  // a reboot loses the configuration.
  cycle();
  cycle();
  ASSERT_EQ(fb[1].fault_code, kEmcyNmtState | 0x00);
  // Reset at once, before the node is back: remembered, honoured once it is.
  request(DriveRequest::kFaultReset);
  for (int i = 0; i < 10; ++i) cycle();
  EXPECT_NE(fb[1].fault_code, 0);
  request(DriveRequest::kDisable);
  int n = 0;
  while (fb[1].fault_code != 0 && n < 200) {
    cycle();
    ++n;
  }
  EXPECT_EQ(fb[1].fault_code, 0);
  EXPECT_LE(n, 40);
  EXPECT_EQ(drives->drive(1).mode(), 8);
  EXPECT_EQ(drives->drive(1).cycle_period_us(), 1000U);
  EXPECT_EQ(bus->diagnostics(1).reconfigurations, 1U);
  EXPECT_EQ(bus->diagnostics(0).reconfigurations, 0U);
  // Enable holds where the joint is (no jump), then follows the command.
  const double at = fb[1].position;
  request(DriveRequest::kEnable);
  for (auto& command : cmd) command.position = at;
  ASSERT_GT(cycles_until(DriveState::kEnabled, 20), 0);
  for (int i = 0; i < 50; ++i) cycle();
  EXPECT_NEAR(fb[1].position, at, 0.01);
}

TEST_F(CanopenBusTest, ADriveThatRebootsAsAnotherKindOfDeviceGetsNothingWrittenAndStaysFaulted) {
  auto c = testing::two_drive_config();
  c.boot_timeout = std::chrono::milliseconds(50);
  make(c);
  boot();
  request(DriveRequest::kEnable);
  ASSERT_GT(cycles_until(DriveState::kEnabled, 20), 0);
  // Node 2 comes back as a CiA 406 encoder (a replacement set to the drive's node id).
  drives->drive(1).set_device_type_after_reboot(od::kDeviceProfile406);
  drives->deliver(1, encode_nmt(NmtCommand::kResetNode, 2));
  request(DriveRequest::kFaultReset);  // at once: remembered, but no wrong device is "back"
  for (int i = 0; i < 200; ++i) cycle();
  const DriveDiagnostics& d = bus->diagnostics(1);
  EXPECT_EQ(d.reconfigurations, 0U);
  EXPECT_GE(d.reconfiguration_failures, 3U);  // identified again every boot_timeout (50 cycles)
  EXPECT_LE(d.reconfiguration_failures, 5U);
  EXPECT_EQ(d.wrong_device_type, od::kDeviceProfile406);
  EXPECT_EQ(d.last_failure_index, od::kDeviceType);
  EXPECT_EQ(d.last_failure_abort, 0U);
  // Nothing of the drive's configuration was written to it, and it was never started.
  EXPECT_EQ(drives->drive(1).mode(), 0);
  EXPECT_EQ(drives->drive(1).cycle_period_us(), 0U);
  EXPECT_EQ(drives->drive(1).nmt_state(), NmtState::kPreOperational);
  EXPECT_NE(fb[1].fault_code, 0);
  EXPECT_EQ(fb[1].state, DriveState::kFault);
  // The drive back in its place: the next attempt configures it, and the reset clears it.
  drives->drive(1).set_device_type_after_reboot(0);
  drives->deliver(1, encode_nmt(NmtCommand::kResetNode, 2));
  int n = 0;
  while (d.reconfigurations == 0 && n < 200) {
    cycle();
    ++n;
  }
  EXPECT_EQ(d.reconfigurations, 1U);
  EXPECT_EQ(d.wrong_device_type, 0U);
  EXPECT_EQ(drives->drive(1).mode(), 10);
  EXPECT_EQ(drives->drive(1).cycle_period_us(), 1000U);
  request(DriveRequest::kDisable);
  for (int i = 0; i < 10; ++i) cycle();
  EXPECT_EQ(fb[1].fault_code, 0);
  EXPECT_EQ(bus->diagnostics(0).reconfigurations, 0U);
}

TEST_F(CanopenBusTest, ARefusedReconfigurationIsCountedAndRetried) {
  auto c = testing::two_drive_config();
  c.boot_timeout = std::chrono::milliseconds(50);
  make(c);
  boot();
  drives->deliver(0, encode_nmt(NmtCommand::kStop, 1));
  for (int i = 0; i < 4; ++i) cycle();
  ASSERT_TRUE(bus->diagnostics(0).recovering);
  // The drive goes mute for 60 ms (less than the heartbeat timeout) while an SDO is in flight:
  // that answer never comes, the attempt times out (sdo_timeout) and is retried.
  drives->drive(0).set_silent(true);
  for (int i = 0; i < 60; ++i) cycle();
  drives->drive(0).set_silent(false);
  int n = 0;
  while (bus->diagnostics(0).reconfigurations == 0 && n < 400) {
    cycle();
    ++n;
  }
  EXPECT_GE(bus->diagnostics(0).reconfiguration_failures, 1U);
  EXPECT_EQ(bus->diagnostics(0).reconfigurations, 1U);
  EXPECT_EQ(drives->drive(0).nmt_state(), NmtState::kOperational);
}

/// One classic bus: drives j10 (node 1) and j11 (node 2) and the CiA 406 encoder node of the
/// passive joint p1 (node 6), emulated, with a listener that sees every frame on the wire.
class CanopenEncoderRecoveryTest : public ::testing::Test {
 protected:
  static constexpr std::uint8_t kEncoderNode = 6;
  static constexpr std::size_t kEncoder = 2;  ///< the encoder's emulator in the group.

  void make(std::chrono::milliseconds boot_timeout = std::chrono::milliseconds(2000),
            const NodeIdentity& encoder_identity = {}) {
    CanopenBusConfig c = testing::two_drive_config();
    c.boot_timeout = boot_timeout;
    CanBusConfig b;
    b.name = "bus";
    b.interface = "loopback";
    b.max_bus_load = 0.9;  // two classic drives and an encoder at 1 kHz: 81.6 %
    b.drives = c.drives;
    EncoderNodeConfig p1;
    p1.joint = "p1";
    p1.node_id = kEncoderNode;
    p1.identity = encoder_identity;
    b.encoders = {p1};
    c.drives.clear();
    c.buses = {b};
    nodes = std::make_unique<EmulatedDrives>(hub, std::vector<std::uint8_t>{1, 2});
    nodes->add_encoder(kEncoderNode).jump_encoder(0.5);  // p1 stands at 0.5 rad
    auto endpoint = std::make_unique<LoopbackEndpoint>(hub);
    bus = std::make_unique<CanopenBus>(std::move(c), std::move(endpoint));
    fb.assign(bus->joint_names().size(), {});
    cmd.assign(bus->joint_names().size(), {});
    bus->configure();
    bus->activate();
    wire.clear();
    listener = std::make_unique<LoopbackEndpoint>(hub);
    for (int i = 0; i < 20; ++i) cycle();
    ASSERT_EQ(bus->encoder_age(0), 0U);
    ASSERT_NEAR(bus->encoder_position(0), 0.5, 1.0 / 651.9);
  }
  /// One control cycle: read, write, then the nodes run for one period; the wire is recorded.
  void cycle() {
    static_cast<void>(bus->read(fb));
    static_cast<void>(bus->write(cmd));
    nodes->advance(std::chrono::milliseconds(1));
    ++cycles;
    Frame f;
    while (listener->receive(f) != IoStatus::kEmpty) wire.push_back({cycles, f});
  }
  sim_drive::DriveEmulator& encoder() { return nodes->drive(kEncoder); }
  /// Hands an NMT command to the encoder alone (the master sees only its reaction).
  void nmt(NmtCommand command) { nodes->deliver(kEncoder, encode_nmt(command, kEncoderNode)); }
  /// Cycles at which the master sent the encoder `command` (NMT).
  [[nodiscard]] std::vector<int> nmt_sent(NmtCommand command) const {
    std::vector<int> at;
    for (const auto& [k, f] : wire) {
      if (f.id == kNmtCobId && f.length == 2 && f.data[0] == static_cast<std::uint8_t>(command) &&
          f.data[1] == kEncoderNode) {
        at.push_back(k);
      }
    }
    return at;
  }
  /// SDO downloads the master sent the encoder to `index` (any sub-index).
  [[nodiscard]] int sdo_writes_to(std::uint16_t index) const {
    int n = 0;
    for (const auto& [k, f] : wire) {
      if (f.id != kSdoRxBase + kEncoderNode) continue;
      const SdoMessage m = decode_sdo(f, true);
      if (m.kind == SdoKind::kDownloadRequest && m.index == index) ++n;
    }
    return n;
  }
  /// The encoder's objects as it holds them now, read through an independent SDO client.
  [[nodiscard]] std::uint32_t upload(std::uint16_t index, std::uint8_t sub) {
    LoopbackEndpoint probe(hub);
    SdoClient sdo(probe, std::chrono::milliseconds(50));
    return sdo.upload(kEncoderNode, index, sub);
  }
  /// 300 cycles after a reset of an encoder that refuses every write to `index`: it was never
  /// configured nor started, its last failure names the abort and the object, and an attempt
  /// (NMT pre-op first) came every boot_timeout (50 cycles) after the last one failed. Repaired,
  /// the next attempt completes and its readings are fresh again.
  void expect_retried_then_repaired(std::uint16_t index) {
    const EncoderDiagnostics& d = bus->encoder_diagnostics(0);
    EXPECT_EQ(d.reconfigurations, 0U);
    EXPECT_EQ(d.last_failure_abort, sdo_abort::kGeneral);
    EXPECT_EQ(d.last_failure_index, index);
    const std::vector<int> attempts = nmt_sent(NmtCommand::kEnterPreOperational);
    ASSERT_GE(attempts.size(), 4U);
    EXPECT_LE(attempts.size(), 6U);
    for (std::size_t i = 1; i < attempts.size(); ++i) {
      EXPECT_GE(attempts[i] - attempts[i - 1], 50) << "attempt " << i;
    }
    EXPECT_TRUE(nmt_sent(NmtCommand::kStart).empty());
    encoder().refuse_sdo_writes(0);
    ASSERT_GT(cycles_until_reconfigured(100), 0);
    cycle();
    cycle();
    EXPECT_EQ(bus->encoder_age(0), 0U);
    EXPECT_EQ(bus->encoder_diagnostics(0).reconfigurations, 1U);
  }
  /// Runs cycles until the encoder's re-configuration completed (at most `limit`), checking that
  /// its reading is stale in each; returns the cycles run (-1: not within the limit).
  int cycles_until_reconfigured(int limit) {
    const std::uint64_t before = bus->encoder_diagnostics(0).reconfigurations;
    for (int i = 1; i <= limit; ++i) {
      cycle();
      if (bus->encoder_diagnostics(0).reconfigurations > before) return i;
      EXPECT_GT(bus->encoder_age(0), 0U) << "a reading taken before the encoder was configured";
    }
    return -1;
  }

  std::shared_ptr<LoopbackHub> hub = std::make_shared<LoopbackHub>();
  std::unique_ptr<EmulatedDrives> nodes;
  std::unique_ptr<CanopenBus> bus;
  std::unique_ptr<LoopbackEndpoint> listener;
  std::vector<hal::JointFeedback> fb;
  std::vector<hal::JointCommand> cmd;
  std::vector<std::pair<int, Frame>> wire;
  int cycles = 0;
};

TEST_F(CanopenEncoderRecoveryTest, AnEncoderThatRebootsIsConfiguredAgainAndIsStaleUntilThen) {
  ASSERT_NO_FATAL_FAILURE(make());
  nmt(NmtCommand::kResetNode);   // a power glitch: boot-up, pre-operational, default mapping.
  encoder().jump_encoder(0.25);  // the passive joint moves meanwhile: 0.75 rad
  ASSERT_EQ(encoder().nmt_state(), NmtState::kPreOperational);
  cycle();  // takes the TPDO sent before the reboot, then the boot-up.
  EXPECT_EQ(fb[0].fault_code, kEmcyNmtState | 0x00);  // every drive of the bus: at once.
  EXPECT_EQ(fb[1].state, DriveState::kFault);
  const int n = cycles_until_reconfigured(100);
  ASSERT_GT(n, 0) << "the rebooted encoder was never configured again";
  // At once (its boot-up is its presence): NMT pre-op, the identify and 7 SDO writes one cycle
  // each, NMT start.
  EXPECT_LE(n, 12);
  // Configured as configure() did: heartbeat and the TPDO1 mapping written again, then started.
  EXPECT_EQ(nmt_sent(NmtCommand::kEnterPreOperational).size(), 1U);
  EXPECT_EQ(nmt_sent(NmtCommand::kStart).size(), 1U);
  EXPECT_EQ(sdo_writes_to(od::kProducerHeartbeatTime), 1);
  EXPECT_EQ(sdo_writes_to(od::kTpdoMapping), 3);        // clear, the 0x6004 entry, count
  EXPECT_EQ(sdo_writes_to(od::kTpdoCommunication), 3);  // disable, transmission type, enable
  EXPECT_EQ(encoder().nmt_state(), NmtState::kOperational);
  const EncoderDiagnostics& d = bus->encoder_diagnostics(0);
  EXPECT_EQ(d.reconfigurations, 1U);
  EXPECT_EQ(d.reconfiguration_failures, 0U);
  // Fresh again, and where the joint now is.
  cycle();
  cycle();
  EXPECT_FALSE(d.recovering);  // as a drive's, updated by read()
  EXPECT_EQ(bus->encoder_age(0), 0U);
  EXPECT_NEAR(bus->encoder_position(0), 0.75, 1.0 / 651.9);
  EXPECT_EQ(upload(od::kTpdoMapping, 1), 0x60040020U);
  EXPECT_EQ(upload(od::kProducerHeartbeatTime, 0), 20U);
  // The drives' fault stays latched until a reset, which then clears it.
  EXPECT_EQ(fb[0].fault_code, kEmcyNmtState | 0x00);
  EXPECT_TRUE(bus->communication_fault());
  for (auto& c : cmd) c.request = DriveRequest::kFaultReset;
  cycle();
  cycle();
  EXPECT_EQ(fb[0].fault_code, 0);
  EXPECT_EQ(fb[1].fault_code, 0);
  EXPECT_FALSE(bus->communication_fault());
  EXPECT_EQ(bus->encoder_diagnostics(0).fault_code, 0);
}

TEST_F(CanopenEncoderRecoveryTest, AnEncoderThatRebootsAsADriveGetsNothingWrittenUntilItIsBack) {
  ASSERT_NO_FATAL_FAILURE(make(std::chrono::milliseconds(50)));
  encoder().set_device_type_after_reboot(0x00020000U | od::kDeviceProfile402);
  nmt(NmtCommand::kResetNode);
  for (int i = 0; i < 300; ++i) cycle();
  const EncoderDiagnostics& d = bus->encoder_diagnostics(0);
  EXPECT_EQ(d.reconfigurations, 0U);
  EXPECT_GE(d.reconfiguration_failures, 4U);
  EXPECT_EQ(d.wrong_device_type, 0x00020192U);
  EXPECT_EQ(d.last_failure_index, od::kDeviceType);
  // Identified each time and refused: not one write, never started, no reading taken.
  EXPECT_GE(nmt_sent(NmtCommand::kEnterPreOperational).size(), 4U);
  EXPECT_EQ(sdo_writes_to(od::kProducerHeartbeatTime), 0);
  EXPECT_EQ(sdo_writes_to(od::kTpdoMapping), 0);
  EXPECT_EQ(sdo_writes_to(od::kTpdoCommunication), 0);
  EXPECT_TRUE(nmt_sent(NmtCommand::kStart).empty());
  EXPECT_GT(bus->encoder_age(0), 250U);
  EXPECT_TRUE(bus->communication_fault());
  // The encoder back in its place: configured at the next attempt, its readings fresh again.
  encoder().set_device_type_after_reboot(0);
  nmt(NmtCommand::kResetNode);
  ASSERT_GT(cycles_until_reconfigured(100), 0);
  EXPECT_EQ(d.wrong_device_type, 0U);
  EXPECT_EQ(sdo_writes_to(od::kProducerHeartbeatTime), 1);
  cycle();
  cycle();
  EXPECT_EQ(bus->encoder_age(0), 0U);
}

TEST_F(CanopenEncoderRecoveryTest,
       AnEncoderThatRebootsAsAnotherVendorsGetsNothingWrittenUntilBack) {
  NodeIdentity identity;
  identity.vendor_id = sim_drive::kEmulatorVendorId;
  identity.product_code = 0x406;
  ASSERT_NO_FATAL_FAILURE(make(std::chrono::milliseconds(50), identity));
  // A CiA 406 encoder still, of another vendor: the profile check alone would take it.
  encoder().set_identity_after_reboot(0x0000009A, 0x406);
  nmt(NmtCommand::kResetNode);
  for (int i = 0; i < 300; ++i) cycle();
  const EncoderDiagnostics& d = bus->encoder_diagnostics(0);
  EXPECT_EQ(d.reconfigurations, 0U);
  EXPECT_GE(d.reconfiguration_failures, 4U);
  EXPECT_EQ(d.wrong_device_type, 0U);
  EXPECT_EQ(d.wrong_identity, 0x0000009AU);
  EXPECT_EQ(d.wrong_identity_subindex, 1U);
  EXPECT_EQ(d.last_failure_index, od::kIdentity);
  EXPECT_EQ(d.last_failure_abort, 0U);
  EXPECT_GE(nmt_sent(NmtCommand::kEnterPreOperational).size(), 4U);
  EXPECT_EQ(sdo_writes_to(od::kProducerHeartbeatTime), 0);
  EXPECT_EQ(sdo_writes_to(od::kTpdoMapping), 0);
  EXPECT_TRUE(nmt_sent(NmtCommand::kStart).empty());
  EXPECT_GT(bus->encoder_age(0), 250U);
  EXPECT_TRUE(bus->communication_fault());
  hal::BusEvent e;
  ASSERT_TRUE(bus->poll_event(e));
  EXPECT_EQ(e.kind, hal::BusEvent::Kind::kNodeRefused);
  EXPECT_TRUE(e.passive);
  EXPECT_EQ(e.joint, 0);
  EXPECT_EQ(e.node_id, kEncoderNode);
  EXPECT_EQ(e.value, 0x9AU);
  EXPECT_EQ(e.expected, sim_drive::kEmulatorVendorId);
  EXPECT_FALSE(bus->poll_event(e)) << "the same refusal again is counted, not reported again";
  // Its own make back in its place: configured at the next attempt, fresh again.
  encoder().set_identity_after_reboot(0, 0);
  nmt(NmtCommand::kResetNode);
  ASSERT_GT(cycles_until_reconfigured(100), 0);
  EXPECT_EQ(d.wrong_identity, 0U);
  EXPECT_EQ(d.wrong_identity_subindex, 0U);
  EXPECT_EQ(sdo_writes_to(od::kProducerHeartbeatTime), 1);
  cycle();
  cycle();
  EXPECT_EQ(bus->encoder_age(0), 0U);
}

TEST_F(CanopenEncoderRecoveryTest, AFaultResetWhileTheEncoderIsNotConfiguredYetClearsNothing) {
  ASSERT_NO_FATAL_FAILURE(make());
  nmt(NmtCommand::kResetNode);
  cycle();
  for (auto& c : cmd) c.request = DriveRequest::kFaultReset;
  for (int i = 0; i < 4; ++i) cycle();  // NMT pre-op and the first SDO writes
  ASSERT_TRUE(bus->encoder_diagnostics(0).recovering);
  EXPECT_EQ(fb[0].fault_code, kEmcyNmtState | 0x00);
  EXPECT_TRUE(bus->communication_fault());
}

TEST_F(CanopenEncoderRecoveryTest,
       AnEncoderThatKeepsRefusingItsConfigurationIsRetriedAndStaysStale) {
  ASSERT_NO_FATAL_FAILURE(make(std::chrono::milliseconds(50)));
  encoder().refuse_sdo_writes(od::kTpdoMapping);
  nmt(NmtCommand::kResetNode);
  for (int i = 0; i < 300; ++i) {
    cycle();
    if (i > 0) {
      ASSERT_GT(bus->encoder_age(0), 0U) << i;
    }
  }
  const EncoderDiagnostics& d = bus->encoder_diagnostics(0);
  EXPECT_EQ(fb[0].fault_code, kEmcyNmtState | 0x00);         // first cause, still latched
  EXPECT_NE(encoder().nmt_state(), NmtState::kOperational);  // never started half-configured
  EXPECT_EQ(d.reconfiguration_failures + (d.recovering ? 1U : 0U),
            nmt_sent(NmtCommand::kEnterPreOperational).size());
  expect_retried_then_repaired(od::kTpdoMapping);
}

// After a reset its producer heartbeat is 0 and its first step writes it: refused, the encoder
// sends no heartbeat, and only its SDO abort says it is there. It is retried all the same.
TEST_F(CanopenEncoderRecoveryTest,
       AnEncoderThatRefusesItsProducerHeartbeatIsRetriedWithoutAHeartbeat) {
  ASSERT_NO_FATAL_FAILURE(make(std::chrono::milliseconds(50)));
  encoder().refuse_sdo_writes(od::kProducerHeartbeatTime);
  nmt(NmtCommand::kResetNode);
  for (int i = 0; i < 300; ++i) cycle();
  expect_retried_then_repaired(od::kProducerHeartbeatTime);  // not the first attempt alone
}

// The same encoder goes silent (no heartbeat, no SDO answer): its next attempt times out, and
// the one after waits until the node is heard again rather than polling a node that is gone.
TEST_F(CanopenEncoderRecoveryTest, ARetryThatIsNotAnsweredWaitsUntilTheEncoderIsHeardAgain) {
  ASSERT_NO_FATAL_FAILURE(make(std::chrono::milliseconds(50)));
  encoder().refuse_sdo_writes(od::kProducerHeartbeatTime);
  nmt(NmtCommand::kResetNode);
  for (int i = 0; i < 120; ++i) cycle();
  ASSERT_GE(nmt_sent(NmtCommand::kEnterPreOperational).size(), 2U);
  encoder().set_silent(true);
  // The attempt under way (or the next, 50 cycles on) times out (sdo_timeout, 100 cycles).
  for (int i = 0; i < 200; ++i) cycle();
  const std::size_t attempts = nmt_sent(NmtCommand::kEnterPreOperational).size();
  EXPECT_EQ(bus->encoder_diagnostics(0).last_failure_abort, 0U);  // a timeout, not an abort
  for (int i = 0; i < 300; ++i) cycle();
  EXPECT_EQ(nmt_sent(NmtCommand::kEnterPreOperational).size(), attempts);
  // Back and rebooted: its boot-up is heard, it is configured.
  encoder().set_silent(false);
  encoder().refuse_sdo_writes(0);
  nmt(NmtCommand::kResetNode);
  ASSERT_GT(cycles_until_reconfigured(200), 0);
  EXPECT_EQ(bus->encoder_diagnostics(0).reconfigurations, 1U);
}

TEST_F(CanopenEncoderRecoveryTest, AnEncoderStoppedOrSentToPreOperationalIsConfiguredAgain) {
  ASSERT_NO_FATAL_FAILURE(make());
  std::uint64_t done = 0;
  for (const NmtCommand c :
       {NmtCommand::kStop, NmtCommand::kEnterPreOperational, NmtCommand::kResetCommunication}) {
    const int k = static_cast<int>(c);
    nmt(c);
    cycle();
    EXPECT_NE(fb[0].fault_code, 0) << k;
    EXPECT_GT(cycles_until_reconfigured(100), 0) << k;
    EXPECT_EQ(bus->encoder_diagnostics(0).reconfigurations, ++done) << k;
    EXPECT_EQ(encoder().nmt_state(), NmtState::kOperational) << k;
    cycle();
    cycle();
    EXPECT_EQ(bus->encoder_age(0), 0U) << k;
  }
  EXPECT_EQ(bus->encoder_diagnostics(0).reconfiguration_failures, 0U);
}

TEST_F(CanopenEncoderRecoveryTest, AnEncoderWhoseHeartbeatWasLostIsConfiguredAgainOnceItIsBack) {
  ASSERT_NO_FATAL_FAILURE(make());
  encoder().set_silent(true);
  for (int i = 0; i < 150; ++i) cycle();
  EXPECT_EQ(bus->encoder_diagnostics(0).fault_code, kEmcyHeartbeat);
  EXPECT_EQ(fb[0].fault_code, kEmcyRpdoTimeout);                // its TPDOs went stale first
  EXPECT_EQ(bus->encoder_diagnostics(0).reconfigurations, 0U);  // not while it is silent
  EXPECT_TRUE(nmt_sent(NmtCommand::kEnterPreOperational).empty());
  // Back: whatever happened while it was silent, it is configured again before it counts.
  encoder().set_silent(false);
  const int n = cycles_until_reconfigured(100);
  EXPECT_GT(n, 0);
  EXPECT_LE(n, 20 + 12);  // its next heartbeat (20 ms), then the re-configuration.
  // It was operational all along: its TPDOs until then were not taken, only counted.
  EXPECT_GT(bus->encoder_diagnostics(0).tpdos_not_taken, 0U);
  cycle();
  cycle();
  EXPECT_EQ(bus->encoder_age(0), 0U);
  for (auto& c : cmd) c.request = DriveRequest::kFaultReset;
  cycle();
  cycle();
  EXPECT_EQ(fb[0].fault_code, 0);
}

TEST_F(CanopenEncoderRecoveryTest, AnEncoderThatRebootsDuringItsReconfigurationIsConfiguredAfresh) {
  ASSERT_NO_FATAL_FAILURE(make());
  nmt(NmtCommand::kResetNode);
  for (int i = 0; i < 5; ++i) cycle();  // NMT pre-op, heartbeat and the first PDO writes
  ASSERT_TRUE(bus->encoder_diagnostics(0).recovering);
  nmt(NmtCommand::kResetNode);  // loses what the attempt had written
  EXPECT_GT(cycles_until_reconfigured(100), 0);
  EXPECT_EQ(nmt_sent(NmtCommand::kEnterPreOperational).size(), 2U);
  EXPECT_EQ(sdo_writes_to(od::kProducerHeartbeatTime), 2);
  cycle();
  cycle();
  EXPECT_EQ(bus->encoder_age(0), 0U);
  EXPECT_EQ(upload(od::kProducerHeartbeatTime, 0), 20U);
  EXPECT_EQ(upload(od::kTpdoMapping, 1), 0x60040020U);
  EXPECT_EQ(bus->encoder_diagnostics(0).reconfigurations, 1U);
}

TEST_F(CanopenBusTest, ReportsStaleFeedbackAgeAndThenRpdoTimeoutFault) {
  make(testing::two_drive_config());
  boot();
  request(DriveRequest::kEnable);
  ASSERT_GT(cycles_until(DriveState::kEnabled, 20), 0);
  drives->drive(0).drop_tpdos(2 * 15);  // TPDO1 and TPDO2 of 15 SYNCs.
  std::vector<std::uint32_t> ages;
  std::vector<HalStatus> status;
  for (int i = 0; i < 14; ++i) {
    status.push_back(cycle());
    ages.push_back(fb[0].age_cycles);
  }
  // The first read still gets the TPDO sent before the drops began.
  EXPECT_EQ(status[0], HalStatus::kOk);
  EXPECT_EQ(ages[0], 0U);
  EXPECT_EQ(status[1], HalStatus::kStale);
  EXPECT_EQ(ages[1], 1U);
  EXPECT_EQ(ages[10], 10U);
  EXPECT_EQ(fb[0].fault_code, kEmcyRpdoTimeout);
  EXPECT_EQ(fb[0].state, DriveState::kFault);
  EXPECT_EQ(fb[1].age_cycles, 0U);
}

TEST_F(CanopenBusTest, DriveFaultArrivesAsEmcyCodeAndClearsWithFaultReset) {
  make(testing::two_drive_config());
  boot();
  request(DriveRequest::kEnable);
  ASSERT_GT(cycles_until(DriveState::kEnabled, 20), 0);
  drives->drive(0).inject_fault(0x2310, drives->endpoint());
  cycle();
  cycle();
  EXPECT_EQ(fb[0].state, DriveState::kFault);
  EXPECT_EQ(fb[0].fault_code, 0x2310);
  EXPECT_EQ(CanopenBus::fault_text(fb[0].fault_code),
            "0x2310 continuous over-current, device output side");
  EXPECT_EQ(fb[1].state, DriveState::kEnabled);
  cmd[0].request = DriveRequest::kFaultReset;
  const int n = [&] {
    for (int i = 1; i <= 10; ++i) {
      cycle();
      if (fb[0].state == DriveState::kDisabled) return i;
    }
    return -1;
  }();
  EXPECT_GT(n, 0);
  cycle();
  EXPECT_EQ(fb[0].fault_code, 0);  // EMCY 0x0000 (error reset) received.
  cmd[0].request = DriveRequest::kEnable;
  EXPECT_GT(cycles_until(DriveState::kEnabled, 20), 0);
}

TEST_F(CanopenBusTest, MasterCommandsQuickStopAndDisable) {
  make(testing::two_drive_config());
  boot();
  request(DriveRequest::kEnable, 0.2);
  ASSERT_GT(cycles_until(DriveState::kEnabled, 20), 0);
  for (int i = 0; i < 50; ++i) cycle();
  request(DriveRequest::kQuickStop);
  cycle();
  cycle();
  cycle();
  EXPECT_EQ(fb[0].state, DriveState::kQuickStop);
  EXPECT_GT(cycles_until(DriveState::kDisabled, 100), 0);
  EXPECT_EQ(drives->drive(0).joint().velocity(), 0.0);
}

TEST_F(CanopenBusTest, CspModeHoldsThePositionLatchedAtEnable) {
  auto c = testing::two_drive_config();
  c.mode = OperationMode::kCyclicSynchronousPosition;
  make(c);
  boot();
  EXPECT_EQ(drives->drive(0).mode(), 8);
  request(DriveRequest::kEnable);
  ASSERT_GT(cycles_until(DriveState::kEnabled, 20), 0);
  for (int i = 0; i < 100; ++i) cycle();
  EXPECT_NEAR(fb[0].position, 0.0, 0.01);
}

TEST_F(CanopenBusTest, CspModeFollowsTheCommandedPositionOnceEnabled) {
  auto c = testing::two_drive_config();
  c.mode = OperationMode::kCyclicSynchronousPosition;
  make(c);
  boot();
  request(DriveRequest::kEnable);
  cmd[0].position = 0.3;  // ignored until the drive is enabled: no jump at enable.
  ASSERT_GT(cycles_until(DriveState::kEnabled, 20), 0);
  for (int i = 0; i < 500; ++i) cycle();
  EXPECT_NEAR(fb[0].position, 0.3, 0.01);
  EXPECT_NEAR(fb[1].position, 0.0, 0.01);
}

TEST_F(CanopenBusTest, ConfigureNamesTheNodeAndStepWhenADriveDoesNotAnswer) {
  auto c = testing::two_drive_config();
  c.drives[1].node_id = 9;
  c.sdo_timeout = std::chrono::milliseconds(20);
  make(c, {1});
  try {
    bus->configure();
    FAIL() << "configure() did not throw";
  } catch (const SdoError& e) {
    EXPECT_THAT(e.what(), HasSubstr("drive 'j11' (node 9)"));
    EXPECT_THAT(e.what(), HasSubstr("identify"));
    EXPECT_THAT(e.what(), HasSubstr("0x1000:00"));
    EXPECT_THAT(e.what(), HasSubstr("no SDO response within 20 ms"));
    EXPECT_TRUE(e.timed_out());
  }
}

TEST_F(CanopenBusTest, ConfigureRefusesAnEncoderWhereADriveIsConfiguredAtTheIdentifyStep) {
  // Both nodes answer as CiA 406 encoders: a node-id or wiring mix-up on the cart.
  hub = std::make_shared<LoopbackHub>();
  sim_drive::DriveEmulatorConfig encoder;
  encoder.encoder = true;
  drives = std::make_unique<EmulatedDrives>(hub, std::vector<std::uint8_t>{1, 2}, nullptr, encoder);
  auto endpoint = std::make_unique<LoopbackEndpoint>(hub);
  bus = std::make_unique<CanopenBus>(testing::two_drive_config(), std::move(endpoint));
  try {
    bus->configure();
    FAIL() << "configure() did not throw";
  } catch (const SdoError& e) {
    FAIL() << "an SDO error instead of the profile check: " << e.what();
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(),
                HasSubstr("drive 'j10' (node 1) at step 'identify (0x1000 device type)'"));
    EXPECT_THAT(e.what(), HasSubstr("is not a CiA 402 drive"));
  }
}

TEST_F(CanopenBusTest, RtCallsBeforeActivateAndWithWrongSizesDoNothing) {
  make(testing::two_drive_config());
  EXPECT_EQ(bus->read(fb), HalStatus::kNotActive);
  EXPECT_EQ(bus->write(cmd), HalStatus::kNotActive);
  boot();
  std::vector<hal::JointFeedback> one(1);
  EXPECT_EQ(bus->read(one), HalStatus::kSizeMismatch);
  const std::size_t before = master_endpoint->sent();
  std::vector<hal::JointCommand> three(3);
  EXPECT_EQ(bus->write(three), HalStatus::kSizeMismatch);
  EXPECT_EQ(master_endpoint->sent(), before);
}

TEST_F(CanopenBusTest, FullSendQueueIsABusErrorNotAStall) {
  make(testing::two_drive_config());
  boot();
  master_endpoint->set_fail_sends(true);
  EXPECT_EQ(bus->write(cmd), HalStatus::kBusError);
  EXPECT_EQ(bus->counters().send_failures, 4U);  // 2 RPDOs + SYNC + heartbeat (due at cycle 0).
  master_endpoint->set_fail_sends(false);
}

TEST_F(CanopenBusTest, BusOffErrorFrameIsReportedOnEveryJoint) {
  make(testing::two_drive_config());
  boot();
  Frame e;
  e.error = true;
  e.id = 0x40;  // CAN_ERR_BUSOFF
  e.length = 8;
  master_endpoint->push(e);
  // The samples are valid: the status tells their age, the fault travels in the feedback.
  EXPECT_NE(bus->read(fb), HalStatus::kBusError);
  EXPECT_EQ(fb[0].fault_code, kEmcyBusOff);
  EXPECT_EQ(fb[1].state, DriveState::kFault);
}

TEST_F(CanopenBusTest, DeactivateLeavesDrivesDisabledAndPreOperational) {
  make(testing::two_drive_config());
  boot();
  request(DriveRequest::kEnable);
  ASSERT_GT(cycles_until(DriveState::kEnabled, 20), 0);
  hub->pump = [this] { drives->advance(std::chrono::milliseconds(1)); };
  bus->deactivate();
  drives->advance(std::chrono::milliseconds(1));
  EXPECT_EQ(drives->drive(0).state(), State::kSwitchOnDisabled);
  EXPECT_EQ(drives->drive(1).nmt_state(), NmtState::kPreOperational);
  EXPECT_EQ(bus->read(fb), HalStatus::kNotActive);
  bus->shutdown();
  bus->shutdown();
}

TEST_F(CanopenBusTest, NmtStopOfADriveIsAFaultNamingTheStateWithinTwoCycles) {
  make(testing::two_drive_config());
  boot();
  request(DriveRequest::kEnable);
  ASSERT_GT(cycles_until(DriveState::kEnabled, 20), 0);
  // Only the drive sees the NMT stop (the master's foreign-frame check is another test).
  drives->deliver(0, encode_nmt(NmtCommand::kStop, 1));
  int n = 0;
  while (fb[0].fault_code == 0 && n < 50) {
    cycle();
    ++n;
  }
  EXPECT_LE(n, 2);
  EXPECT_EQ(fb[0].fault_code, kEmcyNmtState | 0x04);
  EXPECT_EQ(fb[0].state, DriveState::kFault);
  EXPECT_EQ(CanopenBus::fault_text(fb[0].fault_code), "0xF804 node reports NMT state stopped");
  EXPECT_EQ(fb[1].fault_code, 0);
  // A reset while the node is still stopped does not clear it.
  cmd[0].request = DriveRequest::kFaultReset;
  for (int i = 0; i < 5; ++i) cycle();
  EXPECT_EQ(fb[0].fault_code, kEmcyNmtState | 0x04);
}

TEST_F(CanopenBusTest, RebootAndPreOperationalOfADriveAreFaultsNamingTheStateAtOnce) {
  make(testing::two_drive_config());
  boot();
  request(DriveRequest::kEnable);
  ASSERT_GT(cycles_until(DriveState::kEnabled, 20), 0);
  drives->deliver(0, encode_nmt(NmtCommand::kResetNode, 1));
  drives->deliver(1, encode_nmt(NmtCommand::kEnterPreOperational, 2));
  cycle();
  cycle();
  EXPECT_EQ(fb[0].fault_code, kEmcyNmtState | 0x00);
  EXPECT_EQ(CanopenBus::fault_text(fb[0].fault_code),
            "0xF800 node reports NMT state boot-up (it rebooted)");
  EXPECT_EQ(fb[1].fault_code, kEmcyNmtState | 0x7F);
  EXPECT_EQ(fb[1].state, DriveState::kFault);
}

TEST_F(CanopenBusTest, ForeignSyncIsAFaultOnEveryJointNamingItsCobId) {
  make(testing::two_drive_config());
  boot();
  request(DriveRequest::kEnable);
  ASSERT_GT(cycles_until(DriveState::kEnabled, 20), 0);
  for (int i = 0; i < 20; ++i) cycle();
  ASSERT_EQ(fb[0].fault_code, 0);
  LoopbackEndpoint other(hub);  // a second SYNC producer
  ASSERT_EQ(other.send(encode_sync()), IoStatus::kOk);
  cycle();
  EXPECT_EQ(fb[0].fault_code, kEmcyForeignFrame | kSyncCobId);
  EXPECT_EQ(fb[1].fault_code, kEmcyForeignFrame | kSyncCobId);
  EXPECT_EQ(fb[1].state, DriveState::kFault);
  EXPECT_EQ(bus->counters().foreign_frames, 1U);
  EXPECT_EQ(bus->counters().last_foreign_cob_id, 0x080);
  EXPECT_EQ(CanopenBus::fault_text(fb[0].fault_code).substr(0, 7), "0xF080 ");
  EXPECT_THAT(CanopenBus::fault_text(fb[0].fault_code), HasSubstr("on COB-ID 0x080"));
  // Once the other producer is gone, a reset clears it.
  request(DriveRequest::kFaultReset);
  cycle();
  cycle();
  EXPECT_EQ(fb[0].fault_code, 0);
}

TEST_F(CanopenBusTest, ForeignRpdoAndNmtFaultTheAddressedDriveNamingTheCobId) {
  make(testing::two_drive_config());
  boot();
  request(DriveRequest::kEnable);
  ASSERT_GT(cycles_until(DriveState::kEnabled, 20), 0);
  LoopbackEndpoint other(hub);  // a second master
  DriveCommand c;
  c.controlword = cw::kEnableOperation;
  c.target_torque = 500;
  ASSERT_EQ(other.send(encode_rpdo1(2, OperationMode::kCyclicSynchronousTorque, c)), IoStatus::kOk);
  cycle();
  EXPECT_EQ(fb[1].fault_code, kEmcyForeignFrame | 0x202);
  EXPECT_EQ(bus->diagnostics(1).foreign_cob_id, 0x202);
  EXPECT_EQ(fb[0].fault_code, 0);
  ASSERT_EQ(other.send(encode_nmt(NmtCommand::kStart, 1)), IoStatus::kOk);
  cycle();
  EXPECT_EQ(fb[0].fault_code, kEmcyForeignFrame | kNmtCobId);
}

TEST_F(CanopenBusTest, OwnFramesEchoedByReceiveOwnAreNotForeign) {
  make(testing::two_drive_config());
  master_endpoint->set_receive_own(true);
  boot();
  request(DriveRequest::kEnable, 0.1);
  ASSERT_GT(cycles_until(DriveState::kEnabled, 20), 0);
  for (int i = 0; i < 100; ++i) cycle();
  EXPECT_EQ(fb[0].fault_code, 0);
  EXPECT_EQ(fb[1].fault_code, 0);
  EXPECT_EQ(bus->counters().foreign_frames, 0U);
  // Every SYNC and RPDO of the master came back: 100 + cycles to enable, 2 RPDOs each.
  EXPECT_GE(bus->counters().own_echoes, 3U * 100U);
  // And with receive_own on, a frame of another sender is still foreign.
  LoopbackEndpoint other(hub);
  ASSERT_EQ(other.send(encode_sync()), IoStatus::kOk);
  cycle();
  EXPECT_EQ(fb[0].fault_code, kEmcyForeignFrame | kSyncCobId);
}

TEST_F(CanopenBusTest, OwnFramesWithoutReceiveOwnNeverReachTheMaster) {
  make(testing::two_drive_config());
  boot();
  request(DriveRequest::kEnable, 0.1);
  ASSERT_GT(cycles_until(DriveState::kEnabled, 20), 0);
  for (int i = 0; i < 100; ++i) cycle();
  EXPECT_EQ(fb[0].fault_code, 0);
  EXPECT_EQ(bus->counters().own_echoes, 0U);
  EXPECT_EQ(bus->counters().foreign_frames, 0U);
}

TEST_F(CanopenBusTest, TpdosAnsweringSyncsTheMasterDidNotSendAreFlagged) {
  make(testing::two_drive_config());
  boot();
  request(DriveRequest::kEnable);
  ASSERT_GT(cycles_until(DriveState::kEnabled, 20), 0);
  for (int i = 0; i < 20; ++i) cycle();
  // A SYNC producer the master cannot hear (e.g. behind a gateway): only the drives see it.
  int n = 0;
  while (fb[0].fault_code == 0 && n < 100) {
    drives->deliver(0, encode_sync());
    cycle();
    ++n;
  }
  EXPECT_EQ(fb[0].fault_code, kEmcyTpdoPerSync);
  EXPECT_LE(n, 4);  // 3 TPDOs more than SYNCs (2 of slack for frames in flight)
  EXPECT_EQ(fb[1].fault_code, 0);
}

TEST_F(CanopenBusTest, ADriveAnsweringQueuedSyncsInABurstIsNotTakenForASecondSyncProducer) {
  make(testing::two_drive_config());
  boot();
  request(DriveRequest::kEnable);
  ASSERT_GT(cycles_until(DriveState::kEnabled, 20), 0);
  // The drive falls 14 SYNCs behind, 2 at a time (its TPDOs still arrive every cycle, so they
  // are never stale), lags for 2000 cycles (a starved emulator working off its queue late), then
  // answers the queued SYNCs at once.
  for (int lag = 2; lag <= 14; lag += 2) {
    drives->drive(0).delay_tpdos(std::chrono::microseconds(lag * 1000 + 500));
    for (int i = 0; i < 50; ++i) cycle();
  }
  ASSERT_EQ(fb[0].fault_code, 0);
  for (int i = 0; i < 2000; ++i) cycle();
  drives->drive(0).delay_tpdos(std::chrono::microseconds(0));
  for (int i = 0; i < 50; ++i) cycle();
  EXPECT_EQ(fb[0].fault_code, 0) << CanopenBus::fault_text(fb[0].fault_code);
  EXPECT_EQ(fb[1].fault_code, 0);
}

TEST_F(CanopenBusTest, LateAndDroppedTpdosAreNotTakenForTpdosPerSync) {
  make(testing::two_drive_config());
  boot();
  request(DriveRequest::kEnable);
  ASSERT_GT(cycles_until(DriveState::kEnabled, 20), 0);
  drives->drive(0).drop_tpdos(2 * 5);
  for (int i = 0; i < 20; ++i) cycle();
  drives->drive(0).delay_tpdos(std::chrono::microseconds(2500));  // two cycles late
  for (int i = 0; i < 20; ++i) cycle();
  drives->drive(0).delay_tpdos(std::chrono::microseconds(0));  // the late ones and new ones
  for (int i = 0; i < 20; ++i) cycle();
  EXPECT_NE(fb[0].fault_code, kEmcyTpdoPerSync);
  EXPECT_EQ(bus->counters().foreign_frames, 0U);
}

TEST(CanopenConfigTest, RefusesConfigsNamingKeyAndValue) {
  auto expect_refused = [](CanopenBusConfig c, const std::string& text) {
    try {
      validate(c);
      ADD_FAILURE() << "accepted; expected: " << text;
    } catch (const std::invalid_argument& e) {
      EXPECT_THAT(e.what(), HasSubstr(text));
    }
  };
  auto c = testing::two_drive_config();
  c.drives[0].node_id = 0;
  expect_refused(c, "drives[0].node_id: 0 is outside 1..127");
  c = testing::two_drive_config();
  c.drives[1].node_id = 1;
  expect_refused(c, "drives[1].node_id: 1 is also drives[0]'s");
  c = testing::two_drive_config();
  c.drives[1].node_id = 127;
  expect_refused(c, "drives[1].node_id: 127 is the master's node id");
  c = testing::two_drive_config();
  c.drives[0].counts_per_unit = 1e7;
  expect_refused(c, "drives[0].position_range: 1000");
  c = testing::two_drive_config();
  c.drives[0].counts_per_unit = 1e7;
  expect_refused(c, "overflows the 32-bit 0x6064 field");
  c = testing::two_drive_config();
  c.drives[0].max_torque_permille = 40000;
  expect_refused(c, "drives[0].max_torque_permille: 40000");
  c = testing::two_drive_config();
  c.drives[0].rated_torque = -1;
  expect_refused(c, "drives[0].rated_torque: -1 must be positive");
  c = testing::two_drive_config();
  c.master_heartbeat_ms = 60;
  expect_refused(c, "master_heartbeat_ms: 60 must be > 0 and below drive_consumer_timeout_ms (50)");
  c = testing::two_drive_config();
  c.drives.clear();
  expect_refused(c, "drives: []");
  c = testing::two_drive_config();
  c.mode = static_cast<OperationMode>(9);
  expect_refused(c, "mode: 9 is neither 10 (CST) nor 8 (CSP)");
  EXPECT_NO_THROW(validate(testing::two_drive_config()));
}

TEST(BusLoadTest, ClassicFrameIs111To135BitsForEightBytes) {
  EXPECT_EQ(classic_frame_bits(8, false), 111U);
  EXPECT_EQ(classic_frame_bits(8, true), 135U);
  EXPECT_EQ(classic_frame_bits(0, false), 47U);
  EXPECT_EQ(classic_frame_bits(0, true), 55U);
  EXPECT_EQ(classic_frame_bits(4, true), 95U);
}

TEST(BusLoadTest, TwoCstJointsAt1kHzFitAtAbout70Percent) {
  const BusBudget b = bus_budget(testing::two_drive_config());
  EXPECT_EQ(b.frames_per_cycle, 7U);  // SYNC + 2 × (RPDO1, TPDO1, TPDO2).
  EXPECT_EQ(b.bits_per_cycle, 55U + 2U * (95U + 135U + 95U));
  EXPECT_NEAR(b.load, 0.718, 0.001);  // + 100 master and 100 drive heartbeats per second.
  EXPECT_LT(b.load_best_case, b.load);
}

TEST(BusLoadTest, RefusesAClassicConfigOver80PercentWithAHint) {
  auto c = testing::two_drive_config();
  DriveConfig third;
  third.name = "j12";
  third.node_id = 3;
  c.drives.push_back(third);
  try {
    validate(c);
    FAIL() << "3 joints at 1 kHz accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("period_s: 0.001 with 3 drives needs 105 % of 1000000 bit/s"));
    EXPECT_THAT(e.what(), HasSubstr("lower the rate"));
  }
  c.period_s = 0.002;
  EXPECT_NO_THROW(validate(c));
  EXPECT_NEAR(bus_budget(c).load, 0.53, 0.01);
}

TEST(SdoClientTest, DecodesAbortFromTheDrive) {
  auto hub = std::make_shared<LoopbackHub>();
  EmulatedDrives drives(hub, {4});
  LoopbackEndpoint client_end(hub);
  SdoClient sdo(client_end, std::chrono::milliseconds(20));
  try {
    sdo.download(4, od::kStatusword, 0, 0x0F, 2);
    FAIL() << "no abort";
  } catch (const SdoError& e) {
    EXPECT_EQ(e.abort_code(), sdo_abort::kReadOnly);
    EXPECT_THAT(e.what(), HasSubstr("node 4: write 0x6041:00 = 0xf: SDO abort 0x06010002 "
                                    "(attempt to write a read only object)"));
  }
  try {
    static_cast<void>(sdo.upload(4, 0x2000, 0));
    FAIL() << "no abort";
  } catch (const SdoError& e) {
    EXPECT_EQ(e.abort_code(), sdo_abort::kNoObject);
  }
  EXPECT_EQ(sdo.upload(4, od::kDeviceType, 0), 0x00020192U);
}

}  // namespace
}  // namespace trocar::canopen
