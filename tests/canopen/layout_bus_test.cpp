// The canopen backend over a multi-bus layout (CanopenLayoutBus): two CAN FD buses (or one FD and
// one classic), each with emulated CiA 402 drives and a CiA 406 encoder node on its own in-memory
// loopback bus, all served in one tick and stepped in simulated time.

#include "trocar/canopen/layout_bus.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "trocar/base/config_error.hpp"
#include "trocar/canopen/bus_layout.hpp"
#include "trocar/canopen/config_reader.hpp"
#include "trocar/canopen/fd_pdo.hpp"
#include "trocar/sim_drive/drive_group.hpp"
#include "trocar/testing/canopen/layout_rig.hpp"

namespace trocar::canopen {
namespace {

using hal::DriveRequest;
using hal::DriveState;
using hal::HalStatus;
using ::testing::HasSubstr;
using testing::LoopbackEndpoint;
using testing::LoopbackHub;
using testing::Rig;

DriveConfig drive(const std::string& joint, std::uint8_t node, bool link = false) {
  DriveConfig d;
  d.name = joint;
  d.node_id = node;
  d.link_encoder.enabled = link;
  return d;
}

CanBusConfig bus(const std::string& name, bool fd, std::vector<DriveConfig> drives,
                 std::vector<EncoderNodeConfig> encoders = {}) {
  CanBusConfig b;
  b.name = name;
  b.interface = name;
  b.fd = fd;
  b.bit_rate = 1'000'000;
  b.data_bit_rate = fd ? 5'000'000 : 0;
  b.max_bus_load = 0.8;
  b.drives = std::move(drives);
  b.encoders = std::move(encoders);
  return b;
}

/// bus_a: j1, j2, j3 (link encoder); bus_b: j4, j5 and the encoder node of the passive p1.
CanopenBusConfig two_bus_layout(bool b_fd = true) {
  CanopenBusConfig c;
  c.period_s = 0.001;
  EncoderNodeConfig p1;
  p1.joint = "p1";
  p1.node_id = 6;
  c.buses = {bus("bus_a", true, {drive("j1", 1), drive("j2", 2), drive("j3", 3, true)}),
             bus("bus_b", b_fd, {drive("j4", 4), drive("j5", 5)}, {p1})};
  return c;
}

TEST(CanopenLayoutBusTest, ServesEveryDriveOfTwoFdBusesInOneTickWithOneMasterRpdoPerBus) {
  Rig rig(two_bus_layout());
  rig.boot();
  ASSERT_EQ(rig.arm->joint_count(), 5);
  rig.enable(0.0);
  // Each drive its own torque: 0.1, 0.2, ... N·m = 100, 200, ... per mille.
  for (std::size_t i = 0; i < rig.cmd.size(); ++i)
    rig.cmd[i].torque = 0.1 * static_cast<double>(i + 1);
  for (auto& b : rig.buses) static_cast<void>(b->wire());
  for (int k = 0; k < 20; ++k) {
    ASSERT_EQ(rig.cycle(), HalStatus::kOk);
    // Per bus and cycle: SYNC, one FD master RPDO, one FD TPDO per drive and encoder (the
    // master's heartbeat every 10th cycle).
    for (std::size_t b = 0; b < 2; ++b) {
      std::size_t syncs = 0;
      std::size_t rpdos = 0;
      std::size_t tpdos = 0;
      for (const Frame& f : rig.buses[b]->wire()) {
        if (f.id == kSyncCobId) ++syncs;
        if (f.id == master_rpdo_cob_id(127)) {
          ++rpdos;
          EXPECT_TRUE(f.fd && f.bit_rate_switch);
          EXPECT_EQ(f.length, b == 0 ? 12 : 8);  // 3 or 2 slices of 4 bytes
        }
        if ((f.id & 0x780) == kTpdo1Base) {
          ++tpdos;
          EXPECT_TRUE(f.fd);
          const std::uint32_t node = f.id & 0x7F;
          EXPECT_EQ(f.length, node == 3 ? 16 : node == 6 ? 4 : 12) << node;
        }
        EXPECT_NE(f.id & 0x780, kTpdo2Base) << "no TPDO2 on an FD bus";
        EXPECT_FALSE((f.id & 0x780) == kRpdo1Base && f.id != master_rpdo_cob_id(127));
      }
      EXPECT_EQ(syncs, 1U);
      EXPECT_EQ(rpdos, 1U);
      EXPECT_EQ(tpdos, 3U);
    }
  }
  // Every drive took its own slice of its bus's one frame.
  EXPECT_EQ(rig.node(0, 0).target_torque(), 100);
  EXPECT_EQ(rig.node(0, 1).target_torque(), 200);
  EXPECT_EQ(rig.node(0, 2).target_torque(), 300);
  EXPECT_EQ(rig.node(1, 0).target_torque(), 400);
  EXPECT_EQ(rig.node(1, 1).target_torque(), 500);
  for (std::size_t i = 0; i < rig.fb.size(); ++i) {
    EXPECT_EQ(rig.fb[i].age_cycles, 0U);
    EXPECT_GT(rig.fb[i].velocity, 0.0) << i;
  }
  // The FD TPDO carries velocity and torque; j3's the link position too.
  EXPECT_NEAR(rig.fb[4].position, rig.node(1, 1).joint().position(), 2.0 / 651.9);
  EXPECT_NEAR(rig.fb[2].effort, 0.3, 1e-3);
  EXPECT_TRUE(rig.fb[2].has_link_position);
  EXPECT_FALSE(rig.fb[0].has_link_position);
  EXPECT_EQ(rig.arm->feedback_age(0), 0U);
  EXPECT_EQ(rig.arm->feedback_age(1), 0U);
  EXPECT_EQ(rig.arm->tripped_bus(), -1);
}

TEST(CanopenLayoutBusTest, ReadsThePassiveJointFromItsCia406Encoder) {
  Rig rig(two_bus_layout());
  rig.node(1, 2).jump_encoder(0.5);  // the passive joint stands at 0.5 rad
  rig.boot();
  for (int k = 0; k < 5; ++k) rig.cycle();
  const CanopenBus& b = rig.arm->bus(1);
  ASSERT_EQ(b.encoder_count(), 1U);
  EXPECT_NEAR(b.encoder_position(0), 0.5, 1.0 / 651.9);
  EXPECT_EQ(b.encoder_age(0), 0U);
  EXPECT_GT(b.encoder_diagnostics(0).tpdo_count, 3U);
  // The encoder is lost: the drives of its bus fault (the kinematics need it) and the arm trips.
  rig.node(1, 2).set_silent(true);
  for (int k = 0; k < 12; ++k) rig.cycle();
  EXPECT_EQ(rig.fb[3].state, DriveState::kFault);
  EXPECT_EQ(rig.fb[3].fault_code, kEmcyRpdoTimeout);
  EXPECT_EQ(rig.arm->tripped_bus(), 1);
}

/// One cycle of the loop: read(), then the passive channel, then write(); the nodes move on.
hal::HalStatus cycle_with_passive(Rig& rig, std::span<hal::PassiveFeedback> passive) {
  static_cast<void>(rig.arm->read(rig.fb));
  const hal::HalStatus s = rig.arm->read_passive(passive);
  static_cast<void>(rig.arm->write(rig.cmd));
  for (auto& b : rig.buses) b->advance(testing::kPeriod);
  return s;
}

TEST(CanopenLayoutBusTest, ThePassiveChannelReadsEveryBussEncodersFreshAndAgesASilentOne) {
  CanopenBusConfig c = two_bus_layout();
  EncoderNodeConfig p0;  // a second passive joint, on the other bus, listed first by bus order
  p0.joint = "p0";
  p0.node_id = 7;
  c.buses[0].encoders = {p0};
  Rig rig(c);
  rig.node(0, 3).jump_encoder(0.25);
  rig.node(1, 2).jump_encoder(0.5);
  ASSERT_EQ(rig.arm->passive_joint_names(), (std::vector<std::string>{"p0", "p1"}));
  std::vector<hal::PassiveFeedback> p(2);
  EXPECT_EQ(rig.arm->read_passive(p), HalStatus::kNotActive);
  rig.boot();
  std::vector<hal::PassiveFeedback> wrong(1);
  EXPECT_EQ(rig.arm->read_passive(wrong), HalStatus::kSizeMismatch);
  for (int k = 0; k < 5; ++k) cycle_with_passive(rig, p);
  // A fresh TPDO each cycle: the position it carries, age 0.
  ASSERT_EQ(cycle_with_passive(rig, p), HalStatus::kOk);
  EXPECT_NEAR(p[0].position, 0.25, 1.0 / 651.9);
  EXPECT_NEAR(p[1].position, 0.5, 1.0 / 651.9);
  EXPECT_EQ(p[0].age_cycles, 0U);
  EXPECT_EQ(p[1].age_cycles, 0U);
  // p1's node goes silent: the TPDO already on the wire is the last one, then k cycles without.
  rig.node(1, 2).set_silent(true);
  ASSERT_EQ(cycle_with_passive(rig, p), HalStatus::kOk);
  const double last = p[1].position;
  for (std::uint32_t k = 1; k <= 5; ++k) {
    ASSERT_EQ(cycle_with_passive(rig, p), HalStatus::kStale);
    EXPECT_EQ(p[1].age_cycles, k);
    EXPECT_EQ(p[1].position, last) << "the last reading, judged by its age";
    EXPECT_EQ(p[0].age_cycles, 0U) << "the other bus's encoder is fresh";
  }
}

TEST(CanopenBusPassiveTest, ThePassiveChannelOfOneBusGivesItsEncoderFreshThenItsAgeInCycles) {
  CanopenBusConfig c = two_bus_layout();
  c.buses = {c.buses[1]};  // bus_b: j4, j5 and the encoder of p1
  testing::BusRig r(c.buses[0]);
  r.hub->pump = [&r] { r.advance(std::chrono::microseconds(200)); };
  r.group.drive(2).jump_encoder(0.5);
  auto endpoint = std::make_unique<LoopbackEndpoint>(r.hub);
  {
    CanopenBus bus(c, std::move(endpoint));
    hal::JointBus& hal_bus = bus;
    ASSERT_EQ(hal_bus.passive_joint_names(), (std::vector<std::string>{"p1"}));
    hal_bus.configure();
    hal_bus.activate();
    std::vector<hal::JointFeedback> fb(2);
    std::vector<hal::JointCommand> cmd(2);
    std::vector<hal::PassiveFeedback> p(1);
    auto cycle = [&] {
      static_cast<void>(hal_bus.read(fb));
      const HalStatus s = hal_bus.read_passive(p);
      static_cast<void>(hal_bus.write(cmd));
      r.advance(testing::kPeriod);
      return s;
    };
    for (int k = 0; k < 5; ++k) cycle();
    ASSERT_EQ(cycle(), HalStatus::kOk);
    EXPECT_NEAR(p[0].position, 0.5, 1.0 / 651.9);
    EXPECT_EQ(p[0].position, bus.encoder_position(0));
    EXPECT_EQ(p[0].age_cycles, 0U);
    r.group.drive(2).set_silent(true);
    ASSERT_EQ(cycle(), HalStatus::kOk);  // the TPDO already on the wire
    for (std::uint32_t k = 1; k <= 4; ++k) {
      ASSERT_EQ(cycle(), HalStatus::kStale);
      EXPECT_EQ(p[0].age_cycles, k);
      EXPECT_EQ(p[0].age_cycles, bus.encoder_age(0));
    }
    hal_bus.deactivate();
  }
  r.hub->pump = nullptr;
}

/// Enables every drive, injects `fault` on bus `faulted`, runs the commands on (still kEnable),
/// and checks: joint `joint` (of joint_names()) reports `code`, the layout trips, and every drive
/// of both buses was sent the CiA 402 quick stop and left operation enabled.
void expect_whole_arm_stops(const std::function<void(Rig&)>& fault, std::size_t faulted,
                            std::size_t joint, std::uint16_t code, int cycles) {
  Rig rig(two_bus_layout());
  rig.boot();
  rig.enable(0.05);
  fault(rig);
  for (int k = 0; k < cycles; ++k) rig.cycle();
  EXPECT_EQ(rig.fb[joint].state, DriveState::kFault);
  EXPECT_EQ(rig.fb[joint].fault_code, code);
  EXPECT_EQ(rig.arm->tripped_bus(), static_cast<int>(faulted));
  for (std::size_t b = 0; b < 2; ++b) {
    for (std::size_t i = 0; i < rig.buses[b]->group.size(); ++i) {
      const sim_drive::DriveEmulator& d = rig.node(b, i);
      if (d.node_id() == 6) continue;  // the encoder node
      EXPECT_EQ(d.controlword() & 0x06, 0x02) << "node " << int{d.node_id()} << ": quick stop";
      EXPECT_NE(d.state(), State::kOperationEnabled) << "node " << int{d.node_id()};
    }
  }
  // The drives of the healthy bus still report (their feedback is fresh, not faulted).
  for (std::size_t i = 0; i < rig.fb.size(); ++i) {
    if (rig.arm->slot(i).bus != faulted) {
      EXPECT_EQ(rig.fb[i].age_cycles, 0U) << i;
      EXPECT_NE(rig.fb[i].state, DriveState::kEnabled) << i;
    }
  }
}

TEST(CanopenLayoutBusTest, AHeartbeatLossOnOneBusQuickStopsTheDrivesOfTheOther) {
  // Drive j2's heartbeat stops (its TPDOs go on): after heartbeat_timeout_ms (100 cycles).
  expect_whole_arm_stops([](Rig& r) { r.node(0, 1).set_heartbeat_enabled(false); }, 0, 1,
                         kEmcyHeartbeat, 130);
}

TEST(CanopenLayoutBusTest, ABusOffOnOneBusQuickStopsTheDrivesOfTheOther) {
  expect_whole_arm_stops(
      [](Rig& r) {
        Frame e;
        e.error = true;
        e.id = 0x40;  // CAN_ERR_BUSOFF
        e.length = 8;
        r.buses[1]->master->push(e);
      },
      1, 3, kEmcyBusOff, 40);
}

TEST(CanopenLayoutBusTest, ClearsTheTripOnAFaultResetOnceTheBusIsBack) {
  Rig rig(two_bus_layout());
  rig.boot();
  rig.enable(0.0);
  Frame e;
  e.error = true;
  e.id = 0x40;
  e.length = 8;
  rig.buses[0]->master->push(e);
  for (int k = 0; k < 30; ++k) rig.cycle();
  ASSERT_EQ(rig.arm->tripped_bus(), 0);
  for (auto& c : rig.cmd) c.request = DriveRequest::kFaultReset;
  for (int k = 0; k < 3; ++k) rig.cycle();
  EXPECT_EQ(rig.arm->tripped_bus(), -1);
  rig.enable(0.0);  // asserts every drive enabled again
}

TEST(CanopenLayoutBusTest, ServesAClassicBusBesideAnFdBus) {
  CanopenBusConfig c = two_bus_layout(false);
  c.buses[1].max_bus_load = 0.9;  // two classic drives and an encoder at 1 kHz: 81.6 %
  Rig rig(c);
  rig.boot();
  rig.enable(0.0);
  for (std::size_t i = 0; i < rig.cmd.size(); ++i)
    rig.cmd[i].torque = 0.1 * static_cast<double>(i + 1);
  for (auto& b : rig.buses) static_cast<void>(b->wire());
  for (int k = 0; k < 5; ++k) ASSERT_EQ(rig.cycle(), HalStatus::kOk);
  std::size_t classic_rpdos = 0;
  std::size_t classic_tpdos = 0;
  for (const Frame& f : rig.buses[1]->wire()) {
    EXPECT_FALSE(f.fd) << std::hex << f.id;
    if (f.id == kRpdo1Base + 4 || f.id == kRpdo1Base + 5) ++classic_rpdos;
    if ((f.id & 0x780) == kTpdo1Base || (f.id & 0x780) == kTpdo2Base) ++classic_tpdos;
  }
  EXPECT_EQ(classic_rpdos, 10U);      // one RPDO1 per drive per cycle
  EXPECT_EQ(classic_tpdos, 5U * 5U);  // TPDO1 + TPDO2 per drive, the encoder's TPDO1
  EXPECT_EQ(rig.node(1, 1).target_torque(), 500);
  EXPECT_EQ(rig.node(0, 2).target_torque(), 300);
  EXPECT_EQ(rig.arm->bus(1).encoder_age(0), 0U);
}

TEST(CanopenLayoutBusTest, ANodesReconfigurationIsReportedUnderItsLayoutIndex) {
  Rig rig(two_bus_layout());
  rig.boot();
  rig.enable(0.0);
  hal::BusEvent e;
  ASSERT_FALSE(rig.arm->poll_event(e));
  // j5, the second drive of bus_b (joint 4 of the layout), and p1, bus_b's encoder, reboot.
  rig.node(1, 1).nmt(NmtCommand::kResetNode, rig.buses[1]->now, rig.buses[1]->nodes);
  rig.node(1, 2).nmt(NmtCommand::kResetNode, rig.buses[1]->now, rig.buses[1]->nodes);
  std::vector<hal::BusEvent> events;
  for (int k = 0; k < 200 && events.size() < 2; ++k) {
    rig.cycle();
    while (rig.arm->poll_event(e)) events.push_back(e);
  }
  ASSERT_EQ(events.size(), 2U);
  for (const hal::BusEvent& ev : events) {
    EXPECT_EQ(ev.kind, hal::BusEvent::Kind::kNodeReconfigured);
    EXPECT_EQ(ev.failures, 0U);
    if (ev.passive) {
      EXPECT_EQ(ev.joint, 0);
      EXPECT_EQ(rig.arm->passive_joint_names()[0], "p1");
      EXPECT_EQ(ev.node_id, 6);
    } else {
      EXPECT_EQ(ev.joint, 4);
      EXPECT_EQ(rig.arm->joint_names()[4], "j5");
      EXPECT_EQ(ev.node_id, 5);
    }
  }
  EXPECT_NE(events[0].passive, events[1].passive);
}

TEST(CanopenLayoutBusTest, OrdersTheJointsAsTheController) {
  const CanopenBusConfig c = two_bus_layout();
  std::vector<std::unique_ptr<Transport>> t;
  std::vector<std::shared_ptr<LoopbackHub>> hubs = {std::make_shared<LoopbackHub>(),
                                                    std::make_shared<LoopbackHub>()};
  for (auto& h : hubs) t.push_back(std::make_unique<LoopbackEndpoint>(h));
  const CanopenLayoutBus arm(c, {"j5", "j1", "j4", "j3", "j2"}, std::move(t));
  EXPECT_EQ(arm.joint_names()[0], "j5");
  EXPECT_EQ(arm.slot(0).bus, 1);
  EXPECT_EQ(arm.slot(0).index, 1);
  EXPECT_EQ(arm.slot(3).bus, 0);
  EXPECT_EQ(arm.slot(3).index, 2);
}

TEST(CanopenLayoutBusTest, RefusesABadLayoutNamingTheKey) {
  CanopenBusConfig c = two_bus_layout();
  c.buses[1].drives[0] = drive("j1", 4);
  try {
    const CanopenLayoutBus arm(c);
    ADD_FAILURE() << "a drive on two buses accepted";
  } catch (const base::ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("hal.canopen.buses[1].drives[0].joint: 'j1' is also on bus "
                                    "'bus_a'"));
  }
  c = two_bus_layout();
  try {
    const CanopenLayoutBus arm(c, {"j1", "j2", "j3", "j4"});
    ADD_FAILURE() << "a drive without a joint accepted";
  } catch (const base::ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("hal.canopen.buses[1].drives[1].joint: 'j5' is not a joint"));
  }
}

}  // namespace
}  // namespace trocar::canopen
