// The link-side encoder over CANopen: the master maps CiA 402 0x60E4 (additional position actual
// value) into TPDO2 by SDO, the drive emulator serves it from its joint's link side, and the
// feedback carries it (hal::JointFeedback::has_link_position) with the motor position's freshness
// rules. Emulator and master on the in-memory loopback bus, in simulated time.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "trocar/canopen/bus_load.hpp"
#include "trocar/canopen/canopen_bus.hpp"
#include "trocar/canopen/config_reader.hpp"
#include "trocar/canopen/drive_pdo.hpp"
#include "trocar/canopen/sdo_client.hpp"
#include "trocar/config/yaml_reader.hpp"
#include "trocar/plant/plant.hpp"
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

constexpr double kTwoPi = 6.283185307179586;
/// The plant's motor encoder: 4096 counts per motor turn behind 100:1.
constexpr double kMotorCounts = 4096.0 * 100.0 / kTwoPi;
/// A 20-bit absolute encoder on the link: 2^20 counts per link turn.
constexpr double kLinkCounts = 1048576.0 / kTwoPi;

/// Two drives with a link encoder each (0x60E4 sub 1 in kLinkCounts).
CanopenBusConfig link_config(std::uint8_t first_node = 1) {
  CanopenBusConfig c = testing::two_drive_config();
  for (std::size_t i = 0; i < 2; ++i) {
    DriveConfig& d = c.drives[i];
    d.node_id = static_cast<std::uint8_t>(first_node + i);
    d.link_encoder.enabled = true;
    d.link_encoder.counts_per_unit = kLinkCounts;
  }
  return c;
}

/// Master and emulated drives on one loopback bus, stepped one period per cycle.
struct Rig {
  Rig(CanopenBusConfig config, std::vector<std::uint8_t> nodes,
      std::unique_ptr<sim_drive::PlantArm> arm, const sim_drive::DriveEmulatorConfig& base)
      : plant(arm.get()),
        period(std::chrono::microseconds(std::lround(config.period_s * 1e6))),
        drives(hub, std::move(nodes), std::move(arm), base) {
    auto endpoint = std::make_unique<LoopbackEndpoint>(hub);
    bus = std::make_unique<CanopenBus>(std::move(config), std::move(endpoint));
    fb.assign(2, {});
    cmd.assign(2, {});
  }
  HalStatus cycle() {
    const HalStatus r = bus->read(fb);
    static_cast<void>(bus->write(cmd));
    drives.advance(period);
    return r;
  }
  void enable(double torque = 0.0) {
    for (auto& c : cmd) c = {torque, DriveRequest::kEnable};
    for (int i = 0;
         i < 20 && !(fb[0].state == DriveState::kEnabled && fb[1].state == DriveState::kEnabled);
         ++i) {
      cycle();
    }
    ASSERT_EQ(fb[0].state, DriveState::kEnabled);
    ASSERT_EQ(fb[1].state, DriveState::kEnabled);
  }

  std::shared_ptr<LoopbackHub> hub = std::make_shared<LoopbackHub>();
  sim_drive::PlantArm* plant;
  std::chrono::nanoseconds period;
  EmulatedDrives drives;
  std::unique_ptr<CanopenBus> bus;
  std::vector<hal::JointFeedback> fb;
  std::vector<hal::JointCommand> cmd;
};

sim_drive::DriveEmulatorConfig plant_scaling(double link_counts) {
  sim_drive::DriveEmulatorConfig s;
  s.counts_per_unit = s.velocity_counts_per_unit = kMotorCounts;
  s.link_counts_per_unit = link_counts;
  return s;
}

/// The emulator's default motor scaling (the master's default) and a link encoder.
sim_drive::DriveEmulatorConfig link_only(double link_counts) {
  sim_drive::DriveEmulatorConfig s;
  s.link_counts_per_unit = link_counts;
  return s;
}

CanopenBusConfig plant_master(CanopenBusConfig c) {
  c.period_s = 0.002;
  for (DriveConfig& d : c.drives) {
    d.counts_per_unit = d.velocity_counts_per_unit = kMotorCounts;
    d.max_torque_permille = 5000;
    d.position_range = 3.2;
  }
  return c;
}

TEST(LinkEncoderTest, MasterMapsTheAdditionalPositionBehindTheVelocityInTpdo2) {
  Rig rig(link_config(), {1, 2}, nullptr, link_only(kLinkCounts));
  rig.bus->configure();
  LoopbackEndpoint probe(rig.hub);
  SdoClient sdo(probe, std::chrono::milliseconds(50));
  for (const std::uint8_t node : {std::uint8_t{1}, std::uint8_t{2}}) {
    EXPECT_EQ(sdo.upload(node, od::kTpdoMapping + 1, 0), 2U);
    EXPECT_EQ(sdo.upload(node, od::kTpdoMapping + 1, 1), 0x606C0020U);
    EXPECT_EQ(sdo.upload(node, od::kTpdoMapping + 1, 2), 0x60E40120U);  // 0x60E4 sub 1, 32 bits
    EXPECT_EQ(sdo.upload(node, od::kTpdoMapping, 0), 3U);  // TPDO1 as without a link encoder
  }
  rig.bus->activate();
  LoopbackEndpoint observer(rig.hub);
  rig.cycle();
  rig.cycle();
  Frame f;
  int tpdo2 = 0;
  while (observer.receive(f) == IoStatus::kOk) {
    if (f.id == kTpdo2Base + 1) {
      ++tpdo2;
      EXPECT_EQ(f.length, 8);
    }
  }
  EXPECT_GE(tpdo2, 1);
}

TEST(LinkEncoderTest, FeedbackCarriesThePlantsLinkSideScaledAndApartFromTheMotorByTheDeflection) {
  Rig rig(plant_master(link_config(10)), {10, 11}, std::make_unique<sim_drive::PlantArm>(),
          plant_scaling(kLinkCounts));
  rig.bus->configure();
  rig.bus->activate();
  rig.enable();
  rig.cmd[0].torque = 0.3;
  for (int i = 0; i < 300; ++i) EXPECT_EQ(rig.cycle(), HalStatus::kOk) << i;
  const plant::Plant& p = rig.plant->plant();
  for (int j = 0; j < 2; ++j) {
    const hal::JointFeedback& fb = rig.fb[static_cast<std::size_t>(j)];
    ASSERT_TRUE(fb.has_link_position) << j;
    EXPECT_EQ(fb.age_cycles, 0U);
    // The TPDO answers the previous SYNC: one period of link motion plus one count.
    EXPECT_NEAR(fb.link_position, p.link_position(j),
                std::abs(p.link_velocity(j)) * 0.002 + 1.0 / kLinkCounts)
        << j;
  }
  // Joint 10 lifts its link through a 30 N·m/rad transmission: the link trails the motor by
  // the deflection, which the motor encoder alone does not see.
  const double deflection = rig.fb[0].position - rig.fb[0].link_position;
  const double truth = p.motor_position(0) - p.link_position(0);
  EXPECT_GT(std::abs(truth), 1e-3);
  EXPECT_NEAR(deflection, truth, 2e-3);
}

TEST(LinkEncoderTest, ScaleAndOffsetAreTheMastersAndTheQuantisationTheDrives) {
  CanopenBusConfig c = link_config();
  for (DriveConfig& d : c.drives) {
    d.link_encoder.counts_per_unit = 1000.0;
    d.link_encoder.offset = 0.25;
  }
  // A rigid joint model: the link is where the motor is, read in 1000 counts per rad.
  Rig rig(c, {1, 2}, nullptr, link_only(1000.0));
  rig.bus->configure();
  rig.bus->activate();
  rig.enable(0.2);
  for (int i = 0; i < 200; ++i) rig.cycle();
  for (const hal::JointFeedback& fb : rig.fb) {
    ASSERT_TRUE(fb.has_link_position);
    EXPECT_GT(fb.position, 0.05);
    const double counts = (fb.link_position - 0.25) * 1000.0;
    EXPECT_NEAR(counts, std::round(counts), 1e-6) << "whole counts of the drive's encoder";
    EXPECT_NEAR(fb.link_position - 0.25, fb.position, 0.5e-3 + 1.0 / c.drives[0].counts_per_unit);
  }
}

TEST(LinkEncoderTest, WithoutALinkEncoderTpdo2StaysFourBytesAndTheFlagFalse) {
  Rig rig(plant_master(testing::two_drive_config()), {1, 2}, nullptr, plant_scaling(kLinkCounts));
  rig.bus->configure();
  rig.bus->activate();
  LoopbackEndpoint observer(rig.hub);
  rig.enable(0.2);
  for (int i = 0; i < 20; ++i) rig.cycle();
  for (const hal::JointFeedback& fb : rig.fb) EXPECT_FALSE(fb.has_link_position);
  Frame f;
  int tpdo2 = 0;
  while (observer.receive(f) == IoStatus::kOk) {
    if (f.id == kTpdo2Base + 1) {
      ++tpdo2;
      EXPECT_EQ(f.length, 4);
    }
  }
  EXPECT_GT(tpdo2, 10);
}

TEST(LinkEncoderTest, AMissingLinkTpdoAgesTheFeedbackAndThenFaultsLikeAMissingMotorTpdo) {
  Rig rig(link_config(), {1, 2}, nullptr, link_only(kLinkCounts));
  rig.bus->configure();
  rig.bus->activate();
  rig.enable();
  // Drive 1 stops its TPDO2 (COB-ID invalid): TPDO1 keeps coming, the link position does not.
  LoopbackEndpoint probe(rig.hub);
  SdoClient sdo(probe, std::chrono::milliseconds(50));
  sdo.download(1, od::kTpdoCommunication + 1, 1, (kTpdo2Base + 1) | kPdoInvalid, 4);
  std::vector<std::uint32_t> ages;
  std::vector<HalStatus> status;
  for (int i = 0; i < 14; ++i) {
    status.push_back(rig.cycle());
    ages.push_back(rig.fb[0].age_cycles);
  }
  // The first read still gets the TPDO2 sent before the SDO write took effect.
  EXPECT_EQ(status[0], HalStatus::kOk);
  EXPECT_EQ(ages[0], 0U);
  EXPECT_EQ(status[1], HalStatus::kStale);
  EXPECT_EQ(ages[1], 1U);
  EXPECT_EQ(ages[10], 10U);
  EXPECT_TRUE(rig.fb[0].has_link_position);  // the last reading, as old as age_cycles says
  EXPECT_EQ(rig.fb[0].fault_code, kEmcyRpdoTimeout);
  EXPECT_EQ(rig.fb[0].state, DriveState::kFault);
  EXPECT_EQ(rig.fb[1].age_cycles, 0U);
  EXPECT_EQ(rig.fb[1].fault_code, 0);
}

TEST(LinkEncoderTest, ADriveWithoutTheAdditionalPositionObjectIsRefusedAtConfigureNamingTheStep) {
  Rig rig(link_config(), {1, 2}, nullptr, link_only(0.0));  // no 0x60E4 on the drives
  try {
    rig.bus->configure();
    FAIL() << "configured a link encoder on drives without 0x60E4";
  } catch (const SdoError& e) {
    EXPECT_THAT(e.what(), HasSubstr("drive 'j10' (node 1)"));
    EXPECT_THAT(e.what(), HasSubstr("PDO mapping entry"));
    EXPECT_EQ(e.index(), od::kTpdoMapping + 1);
    EXPECT_EQ(e.abort_code(), sdo_abort::kNoObject);
  }
}

TEST(LinkEncoderTest, RefusesLinkEncoderSettingsNamingKeyAndValue) {
  auto expect_refused = [](CanopenBusConfig c, const std::string& text) {
    try {
      validate(c);
      ADD_FAILURE() << "accepted; expected: " << text;
    } catch (const std::invalid_argument& e) {
      EXPECT_THAT(e.what(), HasSubstr(text));
    }
  };
  CanopenBusConfig c = link_config();
  c.drives[1].link_encoder.tpdo = 1;
  expect_refused(c,
                 "drives[1].link_encoder.tpdo: 1 cannot carry 0x60E4 sub 1 (4 bytes): TPDO1 "
                 "holds statusword, torque and position actual (8 of 8 bytes of a classic CAN "
                 "frame); use tpdo 2");
  c = link_config();
  c.drives[0].link_encoder.tpdo = 3;
  expect_refused(c, "drives[0].link_encoder.tpdo: 3 is neither 1 nor 2");
  c = link_config();
  c.drives[0].link_encoder.counts_per_unit = 0.0;
  expect_refused(c, "drives[0].link_encoder.counts_per_unit: 0 must be positive");
  c = link_config();
  c.drives[0].link_encoder.counts_per_unit = NAN;
  expect_refused(c, "drives[0].link_encoder.counts_per_unit: nan must be positive");
  c = link_config();
  c.drives[0].link_encoder.counts_per_unit = 1e7;  // × position_range 1000 > 2^31
  expect_refused(c, "drives[0].link_encoder.counts_per_unit: 1e+07 × (position_range 1000");
  c = link_config();
  c.drives[1].link_encoder.offset = INFINITY;
  expect_refused(c, "drives[1].link_encoder.offset: inf must be finite");
  c = link_config();
  c.drives[1].link_encoder.subindex = 0;
  expect_refused(c, "drives[1].link_encoder.subindex: 0 is outside 1..254");
  // The same settings without `link_encoder` are not looked at.
  c = link_config();
  c.drives[0].link_encoder.enabled = false;
  c.drives[0].link_encoder.tpdo = 1;
  EXPECT_NO_THROW(validate(c));
  EXPECT_NO_THROW(validate(link_config()));
}

TEST(LinkEncoderTest, ALinkEncoderOnAJointWithoutATransmissionIsRefusedNamingDriveAndJoint) {
  const CanopenBusConfig c = link_config();
  EXPECT_NO_THROW(validate_link_encoders(c, {true, true}));
  try {
    validate_link_encoders(c, {true, false});
    FAIL() << "a link encoder on a rigid joint accepted";
  } catch (const base::ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("hal.canopen.drives[1].link_encoder: set on joint 'j11', "
                                    "which has no transmission (joints[1].transmission)"));
  }
  CanopenBusConfig one = link_config();
  one.drives[1].link_encoder.enabled = false;
  EXPECT_NO_THROW(validate_link_encoders(one, {true, false}));
}

TEST(LinkEncoderTest, ReadsTheLinkEncoderSectionStrictly) {
  const std::string yaml = R"(
interface: vcan0
drives:
  - joint: j10
    node_id: 1
    link_encoder: {counts_per_unit: 166886.05, offset: -0.01, subindex: 2}
  - joint: j11
    node_id: 2
)";
  CanopenBusConfig c;
  read_config(config::YamlReader(config::load_string(yaml), "hal.canopen"), c);
  ASSERT_EQ(c.drives.size(), 2U);
  EXPECT_TRUE(c.drives[0].link_encoder.enabled);
  EXPECT_DOUBLE_EQ(c.drives[0].link_encoder.counts_per_unit, 166886.05);
  EXPECT_DOUBLE_EQ(c.drives[0].link_encoder.offset, -0.01);
  EXPECT_EQ(c.drives[0].link_encoder.subindex, 2);
  EXPECT_EQ(c.drives[0].link_encoder.tpdo, 2);
  EXPECT_FALSE(c.drives[1].link_encoder.enabled);

  const auto refused = [](const std::string& text, const std::string& what) {
    CanopenBusConfig out;
    try {
      read_config(config::YamlReader(config::load_string(text), "hal.canopen"), out);
      ADD_FAILURE() << "accepted; expected: " << what;
    } catch (const base::ConfigError& e) {
      EXPECT_THAT(e.what(), HasSubstr(what));
    }
  };
  refused("drives: [{joint: j, node_id: 1, link_encoder: {offset: 0.1}}]",
          "hal.canopen.drives[0].link_encoder.counts_per_unit");
  refused("drives: [{joint: j, node_id: 1, link_encoder: {counts_per_unit: 1, cpr: 4}}]",
          "hal.canopen.drives[0].link_encoder.cpr");
  refused("drives: [{joint: j, node_id: 1, link_encoder: {counts_per_unit: 1, tpdo: 300}}]",
          "hal.canopen.drives[0].link_encoder.tpdo: 300 must be <= 255");
}

TEST(LinkEncoderTest, BusBudgetCountsTheLongerTpdo2) {
  // SYNC + 2 × (RPDO1 4 B, TPDO1 8 B, TPDO2 8 B): 55 + 2 × (95 + 135 + 135) bits.
  const BusBudget b = bus_budget(link_config());
  EXPECT_EQ(b.frames_per_cycle, 7U);
  EXPECT_EQ(b.bits_per_cycle, 55U + 2U * (95U + 135U + 135U));
  EXPECT_NEAR(b.load, 0.798, 0.001);  // still under the default 80 % at 1 kHz
  CanopenBusConfig one = link_config();
  one.drives[1].link_encoder.enabled = false;
  EXPECT_EQ(bus_budget(one).bits_per_cycle, 55U + 2U * (95U + 135U) + 135U + 95U);
}

TEST(LinkEncoderEmulatorTest, ServesTheLinkSideWhereverTheMasterMapsIt) {
  auto hub = std::make_shared<LoopbackHub>();
  auto arm = std::make_unique<sim_drive::PlantArm>();
  const sim_drive::PlantArm* plant = arm.get();
  EmulatedDrives drives(hub, {10, 11}, std::move(arm), plant_scaling(kLinkCounts));
  LoopbackEndpoint master(hub);
  SdoClient sdo(master, std::chrono::milliseconds(10));
  const auto abort_of = [&](std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                            std::uint8_t size) -> std::uint32_t {
    try {
      sdo.download(10, index, sub, value, size);
    } catch (const SdoError& e) {
      return e.abort_code();
    }
    return 0;
  };
  EXPECT_EQ(sdo.upload(10, od::kAdditionalPositionActual, 0), 1U);  // one additional encoder
  EXPECT_EQ(abort_of(od::kAdditionalPositionActual, 1, 5, 4), sdo_abort::kReadOnly);
  // TPDO1 as [0x60E4:1, statusword]: the link position first, in the order mapped.
  ASSERT_EQ(abort_of(od::kTpdoCommunication, 1, (kTpdo1Base + 10) | kPdoInvalid, 4), 0U);
  ASSERT_EQ(abort_of(od::kTpdoMapping, 0, 0, 1), 0U);
  EXPECT_EQ(abort_of(od::kTpdoMapping, 1, 0x60E40220, 4), sdo_abort::kNoObject);     // no sub 2
  EXPECT_EQ(abort_of(od::kTpdoMapping, 1, 0x60E40110, 4), sdo_abort::kNotMappable);  // 16 bits
  ASSERT_EQ(abort_of(od::kTpdoMapping, 1, 0x60E40120, 4), 0U);
  ASSERT_EQ(abort_of(od::kTpdoMapping, 2, 0x60410010, 4), 0U);
  ASSERT_EQ(abort_of(od::kTpdoMapping, 0, 2, 1), 0U);
  ASSERT_EQ(abort_of(od::kTpdoCommunication, 2, 1, 1), 0U);
  ASSERT_EQ(abort_of(od::kTpdoCommunication, 1, kTpdo1Base + 10, 4), 0U);
  static_cast<void>(master.send(encode_nmt(NmtCommand::kStart, 10)));
  drives.advance(std::chrono::milliseconds(1));
  Frame f;
  while (master.receive(f) == IoStatus::kOk) {
  }
  // Braked, the link rests on the elastic transmission away from the motor: a reading the motor
  // encoder does not give.
  for (int i = 0; i < 50; ++i) {
    static_cast<void>(master.send(encode_sync()));
    drives.advance(std::chrono::milliseconds(1));
  }
  Frame tpdo1;
  while (master.receive(f) == IoStatus::kOk) {
    if (f.id == kTpdo1Base + 10) tpdo1 = f;
  }
  ASSERT_EQ(tpdo1.length, 6);
  const auto counts = static_cast<std::int32_t>(static_cast<std::uint32_t>(tpdo1.data[0]) |
                                                (static_cast<std::uint32_t>(tpdo1.data[1]) << 8) |
                                                (static_cast<std::uint32_t>(tpdo1.data[2]) << 16) |
                                                (static_cast<std::uint32_t>(tpdo1.data[3]) << 24));
  EXPECT_EQ(counts, std::lround(plant->plant().link_position(0) * kLinkCounts));
  EXPECT_NE(counts, std::lround(plant->plant().motor_position(0) * kLinkCounts));
  EXPECT_EQ(tpdo1.data[4] | (tpdo1.data[5] << 8), drives.drive(0).statusword());
  EXPECT_EQ(sdo.upload(10, od::kAdditionalPositionActual, 1), static_cast<std::uint32_t>(counts));
}

}  // namespace
}  // namespace trocar::canopen
