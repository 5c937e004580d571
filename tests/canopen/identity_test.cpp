// The identity check (0x1018 vendor id and product code, NodeIdentity): read after the device
// type at configure() and at every re-configuration, where the config names one.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "trocar/base/config_error.hpp"
#include "trocar/canopen/canopen_bus.hpp"
#include "trocar/canopen/config_reader.hpp"
#include "trocar/config/yaml_reader.hpp"
#include "trocar/testing/canopen/emulated_bus.hpp"

namespace trocar::canopen {
namespace {

using hal::DriveRequest;
using hal::DriveState;
using testing::EmulatedDrives;
using ::testing::HasSubstr;
using testing::LoopbackEndpoint;
using testing::LoopbackHub;

/// The emulator's own identity for a drive (DriveEmulatorConfig's defaults).
NodeIdentity emulator_drive_identity() {
  NodeIdentity id;
  id.vendor_id = sim_drive::kEmulatorVendorId;
  id.product_code = 0x402;
  return id;
}

/// Drives j10 (node 1) and j11 (node 2), emulated from one config, the master configured with
/// one identity for both; a listener records every frame on the wire.
class IdentityTest : public ::testing::Test {
 protected:
  void make(const NodeIdentity& identity, const sim_drive::DriveEmulatorConfig& drive = {},
            std::chrono::milliseconds boot_timeout = std::chrono::milliseconds(2000)) {
    CanopenBusConfig c = testing::two_drive_config();
    c.boot_timeout = boot_timeout;
    for (DriveConfig& d : c.drives) d.identity = identity;
    drives = std::make_unique<EmulatedDrives>(hub, std::vector<std::uint8_t>{1, 2}, nullptr, drive);
    listener = std::make_unique<LoopbackEndpoint>(hub);
    bus = std::make_unique<CanopenBus>(std::move(c), std::make_unique<LoopbackEndpoint>(hub));
    fb.assign(2, {});
    cmd.assign(2, {});
  }
  void record() {
    Frame f;
    while (listener->receive(f) != IoStatus::kEmpty) wire.push_back(f);
  }
  void cycle() {
    static_cast<void>(bus->read(fb));
    static_cast<void>(bus->write(cmd));
    drives->advance(std::chrono::milliseconds(1));
    record();
  }
  /// SDO requests of `kind` the master sent node `node` for object `index` (any sub-index when
  /// `sub` is negative).
  [[nodiscard]] int requests(SdoKind kind, std::uint8_t node, std::uint16_t index,
                             int sub = -1) const {
    int n = 0;
    for (const Frame& f : wire) {
      if (f.id != kSdoRxBase + node) continue;
      const SdoMessage m = decode_sdo(f, true);
      if (m.kind == kind && m.index == index && (sub < 0 || m.subindex == sub)) ++n;
    }
    return n;
  }
  /// Every SDO download the master sent node `node`.
  [[nodiscard]] int downloads(std::uint8_t node) const {
    int n = 0;
    for (const Frame& f : wire) {
      if (f.id == kSdoRxBase + node && decode_sdo(f, true).kind == SdoKind::kDownloadRequest) ++n;
    }
    return n;
  }
  /// configure()'s error, "" if it did not throw.
  std::string configure_error() {
    try {
      bus->configure();
    } catch (const std::exception& e) {
      record();
      return e.what();
    }
    record();
    return "";
  }

  std::shared_ptr<LoopbackHub> hub = std::make_shared<LoopbackHub>();
  std::unique_ptr<EmulatedDrives> drives;
  std::unique_ptr<LoopbackEndpoint> listener;
  std::unique_ptr<CanopenBus> bus;
  std::vector<hal::JointFeedback> fb;
  std::vector<hal::JointCommand> cmd;
  std::vector<Frame> wire;
};

TEST_F(IdentityTest, ConfigureReadsTheIdentityAfterTheDeviceTypeAndConfiguresAMatchingDrive) {
  make(emulator_drive_identity());
  EXPECT_EQ(configure_error(), "");
  for (const std::uint8_t node : {std::uint8_t{1}, std::uint8_t{2}}) {
    EXPECT_EQ(requests(SdoKind::kUploadRequest, node, od::kDeviceType), 1) << int{node};
    EXPECT_EQ(requests(SdoKind::kUploadRequest, node, od::kIdentity, 1), 1) << int{node};
    EXPECT_EQ(requests(SdoKind::kUploadRequest, node, od::kIdentity, 2), 1) << int{node};
    // Neither the revision nor the serial number: a firmware update or a spare of the same
    // product is the same make and model.
    EXPECT_EQ(requests(SdoKind::kUploadRequest, node, od::kIdentity), 2) << int{node};
  }
  EXPECT_EQ(drives->drive(0).mode(), 10);
  EXPECT_EQ(drives->drive(1).cycle_period_us(), 1000U);
}

TEST_F(IdentityTest, WithoutAConfiguredIdentityTheIdentityObjectIsNotRead) {
  make(NodeIdentity{});
  EXPECT_EQ(configure_error(), "");
  EXPECT_EQ(requests(SdoKind::kUploadRequest, 1, od::kDeviceType), 1);
  EXPECT_EQ(requests(SdoKind::kUploadRequest, 1, od::kIdentity), 0);
  EXPECT_EQ(requests(SdoKind::kUploadRequest, 2, od::kIdentity), 0);
}

TEST_F(IdentityTest, ConfigureRefusesADriveOfAnotherProductBeforeWritingAnything) {
  sim_drive::DriveEmulatorConfig other;
  other.product_code = 0x999;  // a CiA 402 drive still: the profile check alone takes it
  make(emulator_drive_identity(), other);
  const std::string e = configure_error();
  EXPECT_THAT(e, HasSubstr("drive 'j10' (node 1) at step 'identify (0x1018:02 product code)'"));
  EXPECT_THAT(e, HasSubstr("reads 0x00000999, the config's identity is 0x00000402"));
  EXPECT_THAT(e, HasSubstr("another make or model of device at this node id"));
  EXPECT_EQ(downloads(1), 0);
  EXPECT_EQ(drives->drive(0).mode(), 0);
  EXPECT_EQ(drives->drive(0).cycle_period_us(), 0U);
}

TEST_F(IdentityTest, ConfigureRefusesADriveOfAnotherVendorNamingTheVendorStep) {
  NodeIdentity want = emulator_drive_identity();
  want.vendor_id = 0x0000009A;
  make(want);
  const std::string e = configure_error();
  EXPECT_THAT(e, HasSubstr("drive 'j10' (node 1) at step 'identify (0x1018:01 vendor id)'"));
  EXPECT_THAT(e, HasSubstr("reads 0x74727364, the config's identity is 0x0000009A"));
  EXPECT_EQ(requests(SdoKind::kUploadRequest, 1, od::kIdentity, 2), 0);  // stops at the first
  EXPECT_EQ(downloads(1), 0);
}

TEST_F(IdentityTest, ADriveThatRebootsAsAnotherModelGetsNothingWrittenAndStaysFaulted) {
  make(emulator_drive_identity(), {}, std::chrono::milliseconds(50));
  bus->configure();
  bus->activate();
  for (auto& c : cmd) c.request = DriveRequest::kEnable;
  for (int i = 0; i < 20; ++i) cycle();
  ASSERT_EQ(fb[1].state, DriveState::kEnabled);
  // Node 2 comes back as another model of the same vendor's CiA 402 drives.
  drives->drive(1).set_identity_after_reboot(sim_drive::kEmulatorVendorId, 0x999);
  drives->deliver(1, encode_nmt(NmtCommand::kResetNode, 2));
  for (auto& c : cmd) c.request = DriveRequest::kFaultReset;
  wire.clear();
  for (int i = 0; i < 200; ++i) cycle();
  const DriveDiagnostics& d = bus->diagnostics(1);
  EXPECT_EQ(d.reconfigurations, 0U);
  EXPECT_GE(d.reconfiguration_failures, 3U);  // identified again every boot_timeout (50 cycles)
  EXPECT_LE(d.reconfiguration_failures, 5U);
  EXPECT_EQ(d.wrong_device_type, 0U);
  EXPECT_EQ(d.wrong_identity, 0x999U);
  EXPECT_EQ(d.wrong_identity_subindex, 2U);
  EXPECT_EQ(d.last_failure_index, od::kIdentity);
  EXPECT_EQ(d.last_failure_abort, 0U);
  // Each attempt read the identity again, and nothing of the drive's was written.
  EXPECT_GE(requests(SdoKind::kUploadRequest, 2, od::kIdentity, 2), 3);
  EXPECT_EQ(downloads(2), 0);
  EXPECT_EQ(drives->drive(1).mode(), 0);
  EXPECT_EQ(drives->drive(1).nmt_state(), NmtState::kPreOperational);
  EXPECT_EQ(fb[1].state, DriveState::kFault);
  EXPECT_NE(fb[1].fault_code, 0);
  // Reported once for the journal, not once per attempt.
  std::vector<hal::BusEvent> events;
  for (hal::BusEvent e; bus->poll_event(e);) events.push_back(e);
  ASSERT_EQ(events.size(), 1U);
  EXPECT_EQ(events[0].kind, hal::BusEvent::Kind::kNodeRefused);
  EXPECT_FALSE(events[0].passive);
  EXPECT_EQ(events[0].joint, 1);
  EXPECT_EQ(events[0].node_id, 2);
  EXPECT_EQ(events[0].object, od::kIdentity);
  EXPECT_EQ(events[0].subindex, 2);
  EXPECT_EQ(events[0].value, 0x999U);
  EXPECT_EQ(events[0].expected, 0x402U);
  EXPECT_EQ(events[0].dropped_before, 0U);
  // Its own model back: configured at the next attempt, and the remembered reset clears it.
  drives->drive(1).set_identity_after_reboot(0, 0);
  drives->deliver(1, encode_nmt(NmtCommand::kResetNode, 2));
  for (int i = 0; i < 200 && d.reconfigurations == 0; ++i) cycle();
  EXPECT_EQ(d.reconfigurations, 1U);
  EXPECT_EQ(d.wrong_identity, 0U);
  EXPECT_EQ(d.wrong_identity_subindex, 0U);
  EXPECT_EQ(drives->drive(1).mode(), 10);
  events.clear();
  for (hal::BusEvent e; bus->poll_event(e);) events.push_back(e);
  ASSERT_EQ(events.size(), 1U);
  EXPECT_EQ(events[0].kind, hal::BusEvent::Kind::kNodeReconfigured);
  EXPECT_EQ(events[0].joint, 1);
  EXPECT_EQ(events[0].failures, d.reconfiguration_failures);
  for (auto& c : cmd) c.request = DriveRequest::kDisable;
  for (int i = 0; i < 10; ++i) cycle();
  EXPECT_EQ(fb[1].fault_code, 0);
  EXPECT_EQ(bus->diagnostics(0).reconfigurations, 0U);
}

CanopenBusConfig read_yaml(const std::string& text) {
  CanopenBusConfig c;
  read_config(config::YamlReader(config::load_string(text), "hal.canopen"), c);
  return c;
}

TEST(IdentityConfigTest, ReadsHexadecimalAndDecimalValuesOfDrivesAndEncoders) {
  const CanopenBusConfig c = read_yaml(R"(
buses:
  - name: b0
    interface: vcan0
    drives:
      - {joint: j10, node_id: 1, identity: {vendor_id: 0x0000009A, product_code: 1026}}
      - {joint: j11, node_id: 2, identity: {product_code: 0xffffffff}}
      - {joint: j12, node_id: 3}
    encoders:
      - {joint: p1, node_id: 6, identity: {vendor_id: 0X74727364}}
)");
  ASSERT_EQ(c.buses.size(), 1U);
  const std::vector<DriveConfig>& d = c.buses[0].drives;
  EXPECT_EQ(d[0].identity.vendor_id, 0x9AU);
  EXPECT_EQ(d[0].identity.product_code, 1026U);
  EXPECT_FALSE(d[1].identity.vendor_id.has_value());
  EXPECT_EQ(d[1].identity.product_code, 0xFFFFFFFFU);
  EXPECT_FALSE(d[2].identity.vendor_id.has_value());
  EXPECT_FALSE(d[2].identity.product_code.has_value());
  EXPECT_EQ(c.buses[0].encoders[0].identity.vendor_id, sim_drive::kEmulatorVendorId);
  EXPECT_FALSE(c.buses[0].encoders[0].identity.product_code.has_value());
}

TEST(IdentityConfigTest, RefusesIdentitySettingsNamingKeyAndValue) {
  const auto refused = [](const std::string& identity, const std::string& what) {
    try {
      read_yaml("drives: [{joint: j, node_id: 1, identity: " + identity + "}]");
      ADD_FAILURE() << identity << " accepted; expected: " << what;
    } catch (const base::ConfigError& e) {
      EXPECT_THAT(e.what(), HasSubstr(what)) << identity;
    }
  };
  refused("{}", "hal.canopen.drives[0].identity: names neither vendor_id nor product_code");
  refused("{vendor_id: 1, revision: 2}", "hal.canopen.drives[0].identity.revision");
  refused("{vendor_id: 0x1FFFFFFFF}",
          "hal.canopen.drives[0].identity.vendor_id: '0x1FFFFFFFF' is not a 32-bit value");
  refused("{vendor_id: 4294967296}",
          "hal.canopen.drives[0].identity.vendor_id: '4294967296' is more than 0xFFFFFFFF");
  refused("{product_code: -1}", "identity.product_code: '-1' is not a 32-bit value");
  refused("{product_code: 0xG1}", "identity.product_code: '0xG1' is not a 32-bit value");
  refused("{product_code: 0x}", "identity.product_code: '0x' is not a 32-bit value");
  refused("{product_code: [1]}", "identity.product_code");
  refused("402", "hal.canopen.drives[0].identity");
}

}  // namespace
}  // namespace trocar::canopen
