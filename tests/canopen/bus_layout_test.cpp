// The multi-bus CAN layout: the FD PDO codecs and the shared master RPDO's slicing, the mapping
// objects each node is given, the bus-load computation (classic and FD) against hand-computed
// frames, the layout's validation and its config reader.
#include "trocar/canopen/bus_layout.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <string>
#include <vector>

#include "trocar/canopen/bus_load.hpp"
#include "trocar/canopen/config_reader.hpp"
#include "trocar/canopen/fd_pdo.hpp"
#include "trocar/config/yaml_reader.hpp"
#include "trocar/testing/canopen/emulated_bus.hpp"

namespace trocar::canopen {
namespace {

using ::testing::ElementsAre;
using ::testing::ElementsAreArray;
using ::testing::HasSubstr;

std::vector<std::uint8_t> bytes_of(const Frame& f) {
  return {f.data.begin(), f.data.begin() + f.length};
}

std::vector<std::uint32_t> entries_of(const FdPdoMapping& m) {
  std::vector<std::uint32_t> v;
  for (std::size_t i = 0; i < m.count(); ++i) v.push_back(encode_mapping_entry(m[i]));
  return v;
}

DriveConfig drive(const std::string& joint, std::uint8_t node, bool link = false) {
  DriveConfig d;
  d.name = joint;
  d.node_id = node;
  d.link_encoder.enabled = link;
  return d;
}

EncoderNodeConfig encoder(const std::string& joint, std::uint8_t node) {
  EncoderNodeConfig e;
  e.joint = joint;
  e.node_id = node;
  return e;
}

CanBusConfig fd_bus(const std::string& name, const std::string& interface,
                    std::vector<DriveConfig> drives, std::vector<EncoderNodeConfig> encoders = {}) {
  CanBusConfig b;
  b.name = name;
  b.interface = interface;
  b.fd = true;
  b.bit_rate = 1'000'000;
  b.data_bit_rate = 5'000'000;
  b.drives = std::move(drives);
  b.encoders = std::move(encoders);
  return b;
}

CanBusConfig classic_bus(const std::string& name, const std::string& interface,
                         std::vector<DriveConfig> drives,
                         std::vector<EncoderNodeConfig> encoders = {}) {
  CanBusConfig b = fd_bus(name, interface, std::move(drives), std::move(encoders));
  b.fd = false;
  b.data_bit_rate = 0;
  return b;
}

std::vector<DriveConfig> cst_drives(std::size_t n) {
  std::vector<DriveConfig> d;
  for (std::size_t i = 0; i < n; ++i) {
    d.push_back(drive("j" + std::to_string(i + 1), static_cast<std::uint8_t>(i + 1)));
  }
  return d;
}

// The whole arm on two FD buses at 1 kHz, as in drivers/canopen/config/arm-fd-2bus.layout.yaml
// (Table 1's η column: drives on the active joints 1-3, 7-11, encoders on the passive 4-6): the
// split with the lowest highest load (one end-effector drive on each bus).
CanopenBusConfig whole_arm_fd() {
  CanopenBusConfig c;
  c.buses = {fd_bus("bus_a", "can0",
                    {drive("joint_1", 1), drive("joint_2", 2), drive("joint_3", 3),
                     drive("joint_7", 7), drive("joint_10", 10, true)}),
             fd_bus("bus_b", "can1",
                    {drive("joint_8", 8), drive("joint_9", 9), drive("joint_11", 11, true)},
                    {encoder("joint_4", 4), encoder("joint_5", 5), encoder("joint_6", 6)})};
  return c;
}

void expect_refused(const CanopenBusConfig& c, const std::string& text) {
  try {
    validate_layout(c);
    ADD_FAILURE() << "accepted; expected: " << text;
  } catch (const base::ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr(text));
  }
}

// ------------------------------------------------------------------------------ FD PDO codecs

TEST(FdPdoTest, EncodesEveryCstDriveInOneMasterRpdo) {
  const std::array<DriveCommand, 3> commands = {
      DriveCommand{0x000F, 250, 0}, DriveCommand{0x0007, -2, 0}, DriveCommand{0x008F, -1000, 0}};
  const Frame f = encode_master_rpdo(master_rpdo_cob_id(127),
                                     OperationMode::kCyclicSynchronousTorque, commands);
  EXPECT_EQ(f.id, 0x27FU);
  EXPECT_TRUE(f.fd);
  EXPECT_TRUE(f.bit_rate_switch);
  // Per drive controlword then target torque, little endian: 12 bytes, a valid FD length.
  EXPECT_THAT(bytes_of(f),
              ElementsAre(0x0F, 0x00, 0xFA, 0x00, 0x07, 0x00, 0xFE, 0xFF, 0x8F, 0x00, 0x18, 0xFC));
}

TEST(FdPdoTest, PadsTheMasterRpdoUpToTheNextFdLength) {
  // CSP: 3 × 6 = 18 bytes → 20.
  const std::array<DriveCommand, 3> csp = {DriveCommand{0x000F, 0, 0x12345678},
                                           DriveCommand{0x001F, 0, -1},
                                           DriveCommand{0x0006, 0, -65536}};
  const Frame f = encode_master_rpdo(0x27F, OperationMode::kCyclicSynchronousPosition, csp);
  EXPECT_THAT(bytes_of(f), ElementsAre(0x0F, 0x00, 0x78, 0x56, 0x34, 0x12, 0x1F, 0x00, 0xFF, 0xFF,
                                       0xFF, 0xFF, 0x06, 0x00, 0x00, 0x00, 0xFF, 0xFF, 0x00, 0x00));
  // CST: 7 × 4 = 28 bytes → 32, the last 4 zero.
  std::array<DriveCommand, 7> cst{};
  for (std::size_t i = 0; i < cst.size(); ++i) {
    cst[i] = {static_cast<std::uint16_t>(i + 1), static_cast<std::int16_t>(0x0100 * (i + 1)), 0};
  }
  const Frame g = encode_master_rpdo(0x27F, OperationMode::kCyclicSynchronousTorque, cst);
  ASSERT_EQ(g.length, 32U);
  EXPECT_THAT(std::vector<std::uint8_t>(g.data.begin() + 24, g.data.begin() + 32),
              ElementsAre(0x07, 0x00, 0x00, 0x07, 0x00, 0x00, 0x00, 0x00));
  // 17 CST slices are 68 bytes: the 17th does not fit a 64-byte frame and is left out.
  const std::array<DriveCommand, 17> too_many{};
  EXPECT_EQ(encode_master_rpdo(0x27F, OperationMode::kCyclicSynchronousTorque, too_many).length,
            64U);
}

TEST(FdPdoTest, EachDriveMapsItsSliceBehindDummies) {
  CanopenBusConfig c;
  const BusPdoLayout l = pdo_layout(fd_bus("a", "can0", cst_drives(3)), c.mode, 127);
  ASSERT_EQ(l.master_rpdos.size(), 1U);
  EXPECT_EQ(l.master_rpdos[0].cob_id, 0x27FU);
  EXPECT_THAT(entries_of(l.master_rpdos[0].mapping),
              ElementsAre(0x60400010, 0x60710010, 0x60400010, 0x60710010, 0x60400010, 0x60710010));
  ASSERT_EQ(l.drives.size(), 3U);
  // Drive 0 and 2: its slice, then (before) 8 bytes of UNSIGNED32 dummies (0x0007, 32 bits).
  EXPECT_THAT(entries_of(l.drives[0].rpdo.mapping),
              ElementsAre(0x60400010, 0x60710010, 0x00070020, 0x00070020));
  EXPECT_THAT(entries_of(l.drives[1].rpdo.mapping),
              ElementsAre(0x00070020, 0x60400010, 0x60710010, 0x00070020));
  EXPECT_THAT(entries_of(l.drives[2].rpdo.mapping),
              ElementsAre(0x00070020, 0x00070020, 0x60400010, 0x60710010));
  EXPECT_EQ(l.drives[1].slice_offset, 4U);
  for (const DrivePdos& d : l.drives) EXPECT_EQ(d.rpdo.cob_id, 0x27FU);

  // CSP, 3 drives in 20 bytes: drive 1's 6-byte offset takes a 32- and a 16-bit dummy, the 8 bytes
  // after its slice (the third slice and the padding) two 32-bit ones.
  const BusPdoLayout p = pdo_layout(fd_bus("a", "can0", cst_drives(3)),
                                    OperationMode::kCyclicSynchronousPosition, 127);
  EXPECT_THAT(entries_of(p.drives[1].rpdo.mapping),
              ElementsAre(0x00070020, 0x00060010, 0x60400010, 0x607A0020, 0x00070020, 0x00070020));
  EXPECT_THAT(entries_of(p.master_rpdos[0].mapping),
              ElementsAre(0x60400010, 0x607A0020, 0x60400010, 0x607A0020, 0x60400010, 0x607A0020,
                          0x00060010));
  // 7 CST drives in 32 bytes: the last drive maps 6 dummies, its slice, 1 dummy: 9 entries, more
  // than a classic PdoMapping holds.
  const BusPdoLayout seven = pdo_layout(fd_bus("a", "can0", cst_drives(7)), c.mode, 127);
  EXPECT_EQ(seven.drives[6].rpdo.mapping.count(), 9U);
  EXPECT_EQ(seven.drives[6].rpdo.mapping.size_bytes(), 32U);
}

TEST(FdPdoTest, DecodesADrivesSliceByItsMapping) {
  const std::array<DriveCommand, 3> commands = {
      DriveCommand{0x000F, 250, 0}, DriveCommand{0x0007, -2, 0}, DriveCommand{0x008F, -1000, 0}};
  const Frame f = encode_master_rpdo(0x27F, OperationMode::kCyclicSynchronousTorque, commands);
  const BusPdoLayout l =
      pdo_layout(fd_bus("a", "can0", cst_drives(3)), OperationMode::kCyclicSynchronousTorque, 127);
  for (std::size_t i = 0; i < 3; ++i) {
    const auto c = decode_rpdo_slice(f, l.drives[i].rpdo.mapping);
    ASSERT_TRUE(c.has_value()) << i;
    EXPECT_EQ(c->controlword, commands[i].controlword);
    EXPECT_EQ(c->target_torque, commands[i].target_torque);
  }
  const std::array<DriveCommand, 3> csp = {DriveCommand{0x000F, 0, 0x12345678},
                                           DriveCommand{0x001F, 0, -1},
                                           DriveCommand{0x0006, 0, -65536}};
  const Frame g = encode_master_rpdo(0x27F, OperationMode::kCyclicSynchronousPosition, csp);
  const BusPdoLayout p = pdo_layout(fd_bus("a", "can0", cst_drives(3)),
                                    OperationMode::kCyclicSynchronousPosition, 127);
  const auto c2 = decode_rpdo_slice(g, p.drives[2].rpdo.mapping);
  ASSERT_TRUE(c2.has_value());
  EXPECT_EQ(c2->controlword, 0x0006);
  EXPECT_EQ(c2->target_position, -65536);
  // Not the frame the mapping describes: refused.
  Frame classic = f;
  classic.fd = false;
  EXPECT_FALSE(decode_rpdo_slice(classic, l.drives[0].rpdo.mapping).has_value());
  EXPECT_FALSE(decode_rpdo_slice(g, l.drives[0].rpdo.mapping).has_value());  // 20 B, maps 12
}

TEST(FdPdoTest, EncodesTheDriveFdTpdoWithAndWithoutTheLinkPosition) {
  const FdDriveFeedback fb{0x0637, -150, 123456, -2000, -7};
  const Frame f = encode_fd_tpdo(10, fb, 1);
  EXPECT_EQ(f.id, 0x18AU);
  EXPECT_TRUE(f.fd);
  EXPECT_TRUE(f.bit_rate_switch);
  EXPECT_THAT(bytes_of(f), ElementsAre(0x37, 0x06, 0x6A, 0xFF, 0x40, 0xE2, 0x01, 0x00, 0x30, 0xF8,
                                       0xFF, 0xFF, 0xF9, 0xFF, 0xFF, 0xFF));
  const Frame g = encode_fd_tpdo(10, fb);
  const std::vector<std::uint8_t> with_link = bytes_of(f);
  EXPECT_THAT(bytes_of(g), ElementsAreArray(with_link.begin(), with_link.begin() + 12));

  const auto back = decode_fd_tpdo(f, 1);
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(back->statusword, 0x0637);
  EXPECT_EQ(back->torque_actual, -150);
  EXPECT_EQ(back->position_actual, 123456);
  EXPECT_EQ(back->velocity_actual, -2000);
  EXPECT_EQ(back->link_position, -7);
  const auto no_link = decode_fd_tpdo(g);
  ASSERT_TRUE(no_link.has_value());
  EXPECT_EQ(no_link->velocity_actual, -2000);
  EXPECT_EQ(no_link->link_position, 0);
  EXPECT_FALSE(decode_fd_tpdo(g, 1).has_value());  // 12 bytes where 16 are mapped
  Frame classic = g;
  classic.fd = false;
  EXPECT_FALSE(decode_fd_tpdo(classic).has_value());
  Frame wrong_id = g;
  wrong_id.id = 0x28A;
  EXPECT_FALSE(decode_fd_tpdo(wrong_id).has_value());
}

TEST(FdPdoTest, EncodesTheEncoderPositionInFourBytes) {
  const Frame f = encode_encoder_tpdo(7, 0x000ABCDE, true);
  EXPECT_EQ(f.id, 0x187U);
  EXPECT_TRUE(f.fd);
  EXPECT_THAT(bytes_of(f), ElementsAre(0xDE, 0xBC, 0x0A, 0x00));
  EXPECT_EQ(decode_encoder_tpdo(f, true), 0x000ABCDEU);
  EXPECT_FALSE(decode_encoder_tpdo(f, false).has_value());
  const Frame c = encode_encoder_tpdo(7, 0xFFFFFFFE, false);
  EXPECT_FALSE(c.fd);
  EXPECT_EQ(decode_encoder_tpdo(c, false), 0xFFFFFFFEU);
}

TEST(FdPdoTest, DummyEntriesAreTheUnsignedDataTypes) {
  EXPECT_EQ(encode_mapping_entry(dummy_entry(8)), 0x00050008U);
  EXPECT_EQ(encode_mapping_entry(dummy_entry(16)), 0x00060010U);
  EXPECT_EQ(encode_mapping_entry(dummy_entry(32)), 0x00070020U);
  EXPECT_TRUE(is_dummy_entry({0x0002, 0, 8}));
  EXPECT_FALSE(is_dummy_entry({0x0008, 0, 32}));
  EXPECT_FALSE(is_dummy_entry({od::kControlword, 0, 16}));
}

// ------------------------------------------------------------------------- mapping by SDO

TEST(FdPdoTest, GivesAnFdDriveItsSliceItsTpdoAndDisablesTpdo2) {
  CanopenBusConfig c;
  const BusPdoLayout l = pdo_layout(fd_bus("a", "can0", cst_drives(3)), c.mode, 127);
  const std::vector<SdoWrite> w = drive_pdo_writes(l, 1);  // node 2
  const std::vector<SdoWrite> expected = {
      {"", 0x1400, 1, 0x8000027F, 4}, {"", 0x1600, 0, 0, 1},
      {"", 0x1600, 1, 0x00070020, 4}, {"", 0x1600, 2, 0x60400010, 4},
      {"", 0x1600, 3, 0x60710010, 4}, {"", 0x1600, 4, 0x00070020, 4},
      {"", 0x1600, 0, 4, 1},          {"", 0x1400, 2, 1, 1},
      {"", 0x1400, 1, 0x27F, 4},      {"", 0x1800, 1, 0x80000182, 4},
      {"", 0x1A00, 0, 0, 1},          {"", 0x1A00, 1, 0x60410010, 4},
      {"", 0x1A00, 2, 0x60770010, 4}, {"", 0x1A00, 3, 0x60640020, 4},
      {"", 0x1A00, 4, 0x606C0020, 4}, {"", 0x1A00, 0, 4, 1},
      {"", 0x1800, 2, 1, 1},          {"", 0x1800, 1, 0x182, 4},
      {"", 0x1801, 1, 0x80000282, 4}};
  EXPECT_EQ(w, expected);
}

TEST(FdPdoTest, GivesAnEncoderItsPositionTpdo) {
  CanopenBusConfig c;
  const BusPdoLayout l = pdo_layout(fd_bus("a", "can0", {}, {encoder("joint_4", 4)}), c.mode, 127);
  const std::vector<SdoWrite> expected = {
      {"", 0x1800, 1, 0x80000184, 4}, {"", 0x1A00, 0, 0, 1}, {"", 0x1A00, 1, 0x60040020, 4},
      {"", 0x1A00, 0, 1, 1},          {"", 0x1800, 2, 1, 1}, {"", 0x1800, 1, 0x184, 4}};
  EXPECT_EQ(encoder_pdo_writes(l, 0), expected);
  EXPECT_TRUE(l.encoders[0].tpdo.fd);
}

TEST(FdPdoTest, AClassicBusKeepsThePerDriveLayout) {
  CanopenBusConfig c;
  const BusPdoLayout l =
      pdo_layout(classic_bus("a", "can0", {drive("j10", 10, true)}), c.mode, 127);
  ASSERT_EQ(l.master_rpdos.size(), 1U);
  EXPECT_EQ(l.master_rpdos[0].cob_id, 0x20AU);
  EXPECT_THAT(entries_of(l.drives[0].rpdo.mapping), ElementsAre(0x60400010, 0x60710010));
  ASSERT_EQ(l.drives[0].tpdos.size(), 2U);
  EXPECT_EQ(l.drives[0].tpdos[1].cob_id, 0x28AU);
  EXPECT_THAT(entries_of(l.drives[0].tpdos[1].mapping), ElementsAre(0x606C0020, 0x60E40120));
  const std::vector<SdoWrite> w = drive_pdo_writes(l, 0);
  ASSERT_EQ(w.size(), 3U * 5U + 2U + 3U + 2U);  // 5 fixed writes per PDO + its entries
  EXPECT_EQ(w.back(), (SdoWrite{"", 0x1801, 1, 0x28A, 4}));
}

// ----------------------------------------------------------------------------- bus load

TEST(BusLoadTest, FdFrameBitsByPhaseWithWorstCaseStuffing) {
  // Nominal: 17 arbitration + 13 end = 30, + 4 stuff. Data (n bytes): ESI + DLC 5, 8n, stuff
  // count 4, CRC 17 + 6 fixed stuff bits (n ≤ 16) or 21 + 7, + 1 + 2n dynamic stuff bits.
  EXPECT_EQ(fd_frame_bits(0, true), (FrameBits{34, 5 + 1 + 4 + 17 + 6}));
  EXPECT_EQ(fd_frame_bits(4, true), (FrameBits{34, 73}));
  EXPECT_EQ(fd_frame_bits(12, true), (FrameBits{34, 153}));
  EXPECT_EQ(fd_frame_bits(16, true), (FrameBits{34, 193}));
  EXPECT_EQ(fd_frame_bits(20, true), (FrameBits{34, 238}));  // CRC-21 from 20 bytes on
  EXPECT_EQ(fd_frame_bits(64, true), (FrameBits{34, 678}));
  EXPECT_EQ(fd_frame_bits(12, false), (FrameBits{30, 128}));
  EXPECT_EQ(fd_frame_bits(64, false), (FrameBits{30, 549}));
  // Lengths between the FD steps are padded up: 9 → 12, 28 → 32.
  EXPECT_EQ(fd_frame_bits(9, true), fd_frame_bits(12, true));
  EXPECT_EQ(fd_frame_bits(28, true), (FrameBits{34, 5 + 256 + 65 + 4 + 21 + 7}));
  // 12 bytes at 1 / 5 Mbit/s: 34 µs + 30.6 µs.
  EXPECT_NEAR(frame_seconds(fd_frame_bits(12, true), 1e6, 5e6), 64.6e-6, 1e-12);
}

TEST(BusLoadTest, CountsAnFdBusFrameByFrame) {
  // 2 CST drives (one with a link encoder) and 1 encoder at 1 kHz, 1 / 5 Mbit/s:
  //   SYNC classic 55 | master RPDO 8 B 34 + 113 | TPDO 12 B 34 + 153 | TPDO 16 B 34 + 193 |
  //   encoder 4 B 34 + 73: 191 nominal + 532 data bits = 191 µs + 106.4 µs = 297.4 µs;
  //   heartbeats 100 (master) + 3 × 50 per s × 65 bits = 16250 bit/s.
  CanopenBusConfig c;
  const CanBusConfig b =
      fd_bus("a", "can0", {drive("j1", 1), drive("j2", 2, true)}, {encoder("j3", 3)});
  const BusLoad l = bus_load(b, c);
  EXPECT_EQ(l.frames_per_cycle, 5U);
  EXPECT_EQ(l.master_rpdo_frames, 1U);
  EXPECT_EQ(l.master_rpdo_bytes, 8U);
  EXPECT_EQ(l.tpdo_frames, 2U);
  EXPECT_EQ(l.encoder_frames, 1U);
  EXPECT_EQ(l.bits_per_cycle, (FrameBits{191, 532}));
  EXPECT_DOUBLE_EQ(l.heartbeats_per_s, 250.0);
  EXPECT_NEAR(l.load, 0.2974 + 0.01625, 1e-9);
  // No dynamic stuff bits: 47 + 4 × 30 nominal, 96 + 128 + 160 + 64 data; heartbeats 55 bits.
  EXPECT_EQ(l.bits_per_cycle_best_case, (FrameBits{167, 448}));
  EXPECT_NEAR(l.load_best_case, 0.2566 + 0.01375, 1e-9);
}

TEST(BusLoadTest, TheSingleBusFormIsOneClassicBusWithTheSameBudget) {
  const CanopenBusConfig c = testing::two_drive_config();
  const std::vector<BusLoad> loads = layout_loads(c);
  ASSERT_EQ(loads.size(), 1U);
  const BusBudget budget = bus_budget(c);
  EXPECT_FALSE(loads[0].fd);
  EXPECT_EQ(loads[0].name, c.interface);
  EXPECT_EQ(loads[0].frames_per_cycle, budget.frames_per_cycle);
  EXPECT_EQ(loads[0].bits_per_cycle, (FrameBits{budget.bits_per_cycle, 0}));
  EXPECT_DOUBLE_EQ(loads[0].load, budget.load);
  EXPECT_DOUBLE_EQ(loads[0].load_best_case, budget.load_best_case);
  EXPECT_DOUBLE_EQ(loads[0].max_bus_load, 0.8);  // the single form's ceiling, unchanged
}

TEST(BusLoadTest, WholeArmOnTwoFdBusesAt1kHz) {
  // bus_a, drives 1-3, 7 and 10 (link): SYNC 55 + RPDO 20 B (34 + 238) + 4 × (34 + 153)
  //   + (34 + 193) = 259 nominal + 1043 data bits: 259 µs + 208.6 µs = 467.6 µs; heartbeats
  //   (100 + 5 × 50) × 65 bit/s = 2.275 %.
  // bus_b, drives 8, 9, 11 (link) and encoders 4-6: 55 + RPDO 12 B (34 + 153) + 2 × (34 + 153)
  //   + (34 + 193) + 3 × (34 + 73) = 293 + 871 bits: 293 µs + 174.2 µs = 467.2 µs; heartbeats
  //   (100 + 6 × 50) × 65 bit/s = 2.6 %.
  const std::vector<BusLoad> l = layout_loads(whole_arm_fd());
  ASSERT_EQ(l.size(), 2U);
  EXPECT_EQ(l[0].bits_per_cycle, (FrameBits{259, 1043}));
  EXPECT_EQ(l[0].frames_per_cycle, 7U);
  EXPECT_NEAR(l[0].load, 0.4676 + 0.02275, 1e-9);
  EXPECT_EQ(l[1].bits_per_cycle, (FrameBits{293, 871}));
  EXPECT_EQ(l[1].frames_per_cycle, 8U);
  EXPECT_NEAR(l[1].load, 0.4672 + 0.026, 1e-9);
  EXPECT_NO_THROW(validate_layout(whole_arm_fd()));

  // Both end-effector drives on one bus (drives 1-3, 7, 8 | 9, 10, 11 and the encoders): the
  // second bus goes over 50 %. SYNC 55 + (34 + 238) + 5 × (34 + 153) = 259 + 1003 bits → 459.6 µs;
  // 55 + (34 + 153) + (34 + 153) + 2 × (34 + 193) + 3 × (34 + 73) = 293 + 911 bits → 475.2 µs.
  CanopenBusConfig together;
  together.buses = {
      fd_bus("proximal", "can0",
             {drive("joint_1", 1), drive("joint_2", 2), drive("joint_3", 3), drive("joint_7", 7),
              drive("joint_8", 8)}),
      fd_bus("distal", "can1",
             {drive("joint_9", 9), drive("joint_10", 10, true), drive("joint_11", 11, true)},
             {encoder("joint_4", 4), encoder("joint_5", 5), encoder("joint_6", 6)})};
  const std::vector<BusLoad> t = layout_loads(together);
  ASSERT_EQ(t.size(), 2U);
  EXPECT_EQ(t[0].bits_per_cycle, (FrameBits{259, 1003}));
  EXPECT_NEAR(t[0].load, 0.4596 + 0.02275, 1e-9);
  EXPECT_EQ(t[1].bits_per_cycle, (FrameBits{293, 911}));
  EXPECT_NEAR(t[1].load, 0.4752 + 0.026, 1e-9);
}

TEST(BusLoadTest, TheShippedFdSplitHasTheLowestHighestLoad) {
  // Every split of the whole arm's 11 nodes over two FD buses: none has a lower highest load.
  const CanopenBusConfig shipped = whole_arm_fd();
  std::vector<DriveConfig> drives = shipped.buses[0].drives;
  for (const DriveConfig& d : shipped.buses[1].drives) drives.push_back(d);
  const std::vector<EncoderNodeConfig>& encoders = shipped.buses[1].encoders;
  const std::size_t nodes = drives.size() + encoders.size();
  double lowest = 1e9;
  for (std::uint32_t mask = 0; mask < (1U << nodes); ++mask) {
    std::array<CanBusConfig, 2> b = {fd_bus("a", "can0", {}), fd_bus("b", "can1", {})};
    for (std::size_t i = 0; i < nodes; ++i) {
      CanBusConfig& bus = b[(mask >> i) & 1U];
      if (i < drives.size()) {
        bus.drives.push_back(drives[i]);
      } else {
        bus.encoders.push_back(encoders[i - drives.size()]);
      }
    }
    lowest = std::min(lowest, std::max(bus_load(b[0], shipped).load, bus_load(b[1], shipped).load));
  }
  const std::vector<BusLoad> l = layout_loads(shipped);
  EXPECT_DOUBLE_EQ(std::max(l[0].load, l[1].load), lowest);
  EXPECT_NEAR(lowest, 0.4932, 1e-9);
}

TEST(BusLoadTest, WholeArmOnThreeClassicBusesAt500Hz) {
  // Per drive RPDO1 95 + TPDO1 135 + TPDO2 95 (135 with the link position), encoder 95, SYNC 55
  // bits per 2 ms cycle at 1 Mbit/s; heartbeats (100 + n × 50) × 65 bit/s.
  CanopenBusConfig c;
  c.period_s = 0.002;
  c.buses = {
      classic_bus("base", "can0", {drive("joint_1", 1), drive("joint_2", 2), drive("joint_3", 3)}),
      classic_bus("arm", "can1", {drive("joint_7", 7), drive("joint_8", 8), drive("joint_9", 9)}),
      classic_bus("tool", "can2", {drive("joint_10", 10, true), drive("joint_11", 11, true)},
                  {encoder("joint_4", 4), encoder("joint_5", 5), encoder("joint_6", 6)})};
  const std::vector<BusLoad> l = layout_loads(c);
  ASSERT_EQ(l.size(), 3U);
  EXPECT_EQ(l[0].bits_per_cycle.nominal, 55U + 3U * (95U + 135U + 95U));
  EXPECT_NEAR(l[0].load, 1030.0 / 2000.0 + 250.0 * 65.0 / 1e6, 1e-9);
  EXPECT_EQ(l[2].bits_per_cycle.nominal, 55U + 2U * (95U + 135U + 135U) + 3U * 95U);
  EXPECT_NEAR(l[2].load, 1070.0 / 2000.0 + 350.0 * 65.0 / 1e6, 1e-9);
  EXPECT_EQ(l[2].frames_per_cycle, 10U);
  EXPECT_NO_THROW(validate_layout(c));
}

TEST(BusLoadTest, PrintsEachBusWithItsFramesAndLoad) {
  const std::string text = format_layout_loads(whole_arm_fd());
  EXPECT_THAT(text, HasSubstr("bus bus_a (can0, CAN FD 1/5 Mbit/s) at 1000 Hz: 5 drives, 0 "
                              "encoders; 7 frames/cycle (SYNC, 1 master RPDO of 20 B, 5 TPDOs, "
                              "0 encoder PDOs), worst case 259 nominal + 1043 data bits per "
                              "cycle; load 49.0 % (no stuffing 42.0 %), ceiling 60 %\n"));
  EXPECT_THAT(text, HasSubstr("bus bus_b (can1, CAN FD 1/5 Mbit/s) at 1000 Hz: 3 drives, 3 "
                              "encoders; 8 frames/cycle"));
  EXPECT_THAT(text, HasSubstr("3 encoder PDOs), worst case 293 nominal + 871 data bits per cycle; "
                              "load 49.3 % (no stuffing 42.6 %), ceiling 60 %\n"));
}

// ---------------------------------------------------------------------------- validation

TEST(BusLayoutTest, RefusesADriveOnTwoBuses) {
  CanopenBusConfig c = whole_arm_fd();
  c.buses[1].drives[0] = drive("joint_3", 8);
  expect_refused(c,
                 "hal.canopen.buses[1].drives[0].joint: 'joint_3' is also on bus 'bus_a' "
                 "(buses[0].drives[2]): a drive is on one bus");
}

TEST(BusLayoutTest, RefusesTwoNodesWithOneIdOnABus) {
  CanopenBusConfig c = whole_arm_fd();
  c.buses[1].encoders[0].node_id = 11;
  expect_refused(c,
                 "hal.canopen.buses[1].encoders[0].node_id: 11 is also buses[1].drives[2]'s on "
                 "bus 'bus_b': one node per id on a bus");
  c = whole_arm_fd();
  c.buses[0].drives[1].node_id = 1;
  expect_refused(c, "hal.canopen.buses[0].drives[1].node_id: 1 is also buses[0].drives[0]'s");
  c = whole_arm_fd();
  c.buses[0].drives[1].node_id = 127;
  expect_refused(c, "hal.canopen.buses[0].drives[1].node_id: 127 is the master's node id");
  // The same id on two buses is two nodes.
  c = whole_arm_fd();
  c.buses[1].drives[0].node_id = 1;
  EXPECT_NO_THROW(validate_layout(c));
}

TEST(BusLayoutTest, RefusesAMappingLongerThanTheFrame) {
  // FD: 11 CSP drives need 66 bytes of master RPDO.
  CanopenBusConfig c;
  c.mode = OperationMode::kCyclicSynchronousPosition;
  c.period_s = 0.01;
  c.buses = {fd_bus("a", "can0", cst_drives(11))};
  expect_refused(c,
                 "hal.canopen.buses[0].drives: 11 drives need a master RPDO of 66 bytes (6 per "
                 "drive), longer than a CAN FD frame (64 bytes)");
  c.buses = {fd_bus("a", "can0", cst_drives(10))};  // 60 bytes fit
  EXPECT_NO_THROW(validate_layout(c));
  // Classic: a link position in the full TPDO1.
  c = CanopenBusConfig{};
  c.buses = {classic_bus("a", "can0", {drive("j1", 1, true)})};
  c.buses[0].drives[0].link_encoder.tpdo = 1;
  expect_refused(c,
                 "hal.canopen.buses[0].drives[0].link_encoder.tpdo: 1 cannot carry 0x60E4 sub "
                 "1 (4 bytes): TPDO1 holds statusword, torque and position actual (8 of 8 "
                 "bytes of a classic CAN frame)");
}

TEST(BusLayoutTest, RefusesFdSettingsOnAClassicBus) {
  CanopenBusConfig c;
  c.buses = {classic_bus("a", "can0", cst_drives(2))};
  c.buses[0].data_bit_rate = 5'000'000;
  expect_refused(c,
                 "hal.canopen.buses[0].data_bit_rate: 5000000 is a CAN FD setting on a "
                 "classic bus (fd: false)");
  c.buses = {fd_bus("a", "can0", cst_drives(2))};
  c.buses[0].data_bit_rate = 0;
  expect_refused(c, "hal.canopen.buses[0].data_bit_rate: 0 must be set on a CAN FD bus");
  c.buses[0].data_bit_rate = 500'000;
  expect_refused(c, "hal.canopen.buses[0].data_bit_rate: 500000 is below bit_rate 1000000");
  c.buses = {fd_bus("a", "can0", {drive("j1", 1, true)})};
  c.buses[0].drives[0].link_encoder.tpdo = 1;
  expect_refused(c,
                 "hal.canopen.buses[0].drives[0].link_encoder.tpdo: 1 is a classic-bus "
                 "setting");
}

TEST(BusLayoutTest, RefusesALayoutOverTheLoadCeilingNamingTheBusAndItsLoad) {
  // The whole arm on one FD bus at 1 kHz: 55 + 34 × 12 nominal bits, 358 (RPDO 32 B) + 6 × 153 +
  // 2 × 193 + 3 × 73 data bits: 463 µs + 376.2 µs, heartbeats (100 + 11 × 50) × 65 bit/s.
  CanopenBusConfig c = whole_arm_fd();
  CanBusConfig one = c.buses[0];
  one.name = "arm";
  for (const DriveConfig& d : c.buses[1].drives) one.drives.push_back(d);
  one.encoders = c.buses[1].encoders;
  c.buses = {one};
  EXPECT_NEAR(bus_load(one, c).load, 0.8392 + 0.04225, 1e-9);
  expect_refused(c,
                 "hal.canopen.buses[0].max_bus_load: 0.6 (bus arm) needs 88.1 % of the bus in "
                 "the worst case at 1000 Hz (13 frames per cycle), above max_bus_load 60 %");
  c.buses[0].max_bus_load = 0.9;
  EXPECT_NO_THROW(validate_layout(c));
  // The ceiling defaults to 60 %: bus_b at 49.3 % passes it, under 0.45 it is refused.
  c = whole_arm_fd();
  EXPECT_DOUBLE_EQ(c.buses[1].max_bus_load, 0.6);
  c.buses[1].max_bus_load = 0.45;
  expect_refused(c, "hal.canopen.buses[1].max_bus_load: 0.45 (bus bus_b) needs 49.3 %");
}

TEST(BusLayoutTest, RefusesAJointNamedTwice) {
  CanopenBusConfig c = whole_arm_fd();
  c.buses[1].encoders[2].joint = "joint_11";
  expect_refused(c,
                 "hal.canopen.buses[1].encoders[2].joint: 'joint_11' is named twice (also "
                 "buses[1].drives[2])");
  c = whole_arm_fd();
  c.buses[1].encoders[0].joint = "joint_2";
  expect_refused(c,
                 "hal.canopen.buses[1].encoders[0].joint: 'joint_2' is named twice (also "
                 "buses[0].drives[1])");
  c = whole_arm_fd();
  c.buses[0].drives[4].name = "joint_1";
  expect_refused(c, "hal.canopen.buses[0].drives[4].joint: 'joint_1' is named twice");
}

TEST(BusLayoutTest, RefusesBadBusAndDriveFields) {
  CanopenBusConfig c = whole_arm_fd();
  c.buses[1].name = "bus_a";
  expect_refused(c, "hal.canopen.buses[1].name: 'bus_a' is also buses[0]'s");
  c = whole_arm_fd();
  c.buses[1].interface = "can0";
  expect_refused(c, "hal.canopen.buses[1].interface: 'can0' is also buses[0]'s");
  c = whole_arm_fd();
  c.buses[0].drives[2].rated_torque = -1;
  expect_refused(c, "hal.canopen.buses[0].drives[2].rated_torque: -1 must be positive");
  c = whole_arm_fd();
  c.buses[1].encoders[1].counts_per_unit = 0;
  expect_refused(c, "hal.canopen.buses[1].encoders[1].counts_per_unit: 0 must be positive");
  c = whole_arm_fd();
  c.master_heartbeat_ms = 60;
  expect_refused(c, "hal.canopen.master_heartbeat_ms: 60 must be > 0 and below");
}

TEST(BusLayoutTest, MatchesTheControllersJointsByName) {
  const CanopenBusConfig c = whole_arm_fd();
  const std::vector<std::string> joints = {"joint_1", "joint_2", "joint_3",  "joint_7",
                                           "joint_8", "joint_9", "joint_10", "joint_11"};
  EXPECT_NO_THROW(validate_layout_joints(c, joints));
  try {
    validate_layout_joints(c, {"joint_1", "joint_2", "joint_3", "joint_7", "joint_8", "joint_9",
                               "joint_10", "joint_11", "joint_12"});
    ADD_FAILURE() << "joint_12 without a drive accepted";
  } catch (const base::ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("hal.canopen.buses: 'joint_12' has no drive on any bus"));
  }
  try {
    validate_layout_joints(c, {"joint_1"});
    ADD_FAILURE() << "drives without joints accepted";
  } catch (const base::ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("hal.canopen.buses[0].drives[1].joint: 'joint_2' is not a "
                                    "joint of the controller"));
  }
}

TEST(BusLayoutTest, TheDaemonTakesAMultiBusLayoutAndChecksItsLinkEncodersByJoint) {
  const CanopenBusConfig c = whole_arm_fd();
  const std::vector<std::string> joints = {"joint_10", "joint_11", "joint_1", "joint_2",
                                           "joint_3",  "joint_7",  "joint_8", "joint_9"};
  EXPECT_NO_THROW(validate_for_joints(c, joints));
  std::vector<bool> flexible = {true, true, false, false, false, false, false, false};
  EXPECT_NO_THROW(validate_link_encoders(c, flexible, joints));
  flexible[1] = false;  // joint_11 rigid, yet its drive has a link encoder
  try {
    validate_link_encoders(c, flexible, joints);
    ADD_FAILURE() << "a link encoder on a rigid joint accepted";
  } catch (const base::ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("hal.canopen.buses[1].drives[2].link_encoder: set on joint "
                                    "'joint_11', which has no transmission"));
  }
  // The layout's own checks still run: a bus above its ceiling names the bus and its load.
  CanopenBusConfig over = c;
  over.buses[1].max_bus_load = 0.45;
  try {
    validate_for_joints(over, joints);
    ADD_FAILURE() << "a bus over its ceiling accepted";
  } catch (const base::ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("hal.canopen.buses[1].max_bus_load: 0.45 (bus bus_b) needs "
                                    "49.3 %"));
  }
}

// ------------------------------------------------------------------------------- reader

CanopenBusConfig read(const std::string& yaml) {
  CanopenBusConfig c;
  read_config(config::YamlReader(config::load_string(yaml), "hal.canopen"), c);
  return c;
}

void expect_unreadable(const std::string& yaml, const std::string& text) {
  try {
    static_cast<void>(read(yaml));
    ADD_FAILURE() << "read; expected: " << text;
  } catch (const base::ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr(text));
  }
}

TEST(BusLayoutReaderTest, ReadsTheBusesForm) {
  const CanopenBusConfig c = read(R"(
mode: cst
buses:
  - name: proximal
    interface: can0
    fd: true
    bit_rate: 1000000
    data_bit_rate: 5000000
    drives:
      - {joint: joint_1, node_id: 1}
  - name: distal
    interface: can1
    max_bus_load: 0.55
    drives:
      - {joint: joint_10, node_id: 10, link_encoder: {counts_per_unit: 166886.05}}
    encoders:
      - {joint: joint_4, node_id: 4, counts_per_unit: 1000, offset: -0.5}
)");
  EXPECT_TRUE(c.drives.empty());
  ASSERT_EQ(c.buses.size(), 2U);
  EXPECT_EQ(c.buses[0].name, "proximal");
  EXPECT_TRUE(c.buses[0].fd);
  EXPECT_EQ(c.buses[0].data_bit_rate, 5'000'000U);
  EXPECT_DOUBLE_EQ(c.buses[0].max_bus_load, 0.6);
  EXPECT_FALSE(c.buses[1].fd);
  EXPECT_EQ(c.buses[1].data_bit_rate, 0U);
  EXPECT_DOUBLE_EQ(c.buses[1].max_bus_load, 0.55);
  ASSERT_EQ(c.buses[1].drives.size(), 1U);
  EXPECT_TRUE(c.buses[1].drives[0].link_encoder.enabled);
  ASSERT_EQ(c.buses[1].encoders.size(), 1U);
  EXPECT_EQ(c.buses[1].encoders[0].joint, "joint_4");
  EXPECT_EQ(c.buses[1].encoders[0].node_id, 4);
  EXPECT_DOUBLE_EQ(c.buses[1].encoders[0].counts_per_unit, 1000.0);
  EXPECT_DOUBLE_EQ(c.buses[1].encoders[0].offset, -0.5);
  EXPECT_NO_THROW(validate_layout(c));
}

TEST(BusLayoutReaderTest, KeepsTheSingleBusForm) {
  const CanopenBusConfig c = read(
      "interface: vcan0\nbit_rate: 500000\ndrives: [{joint: j, "
      "node_id: 3}]\n");
  EXPECT_TRUE(c.buses.empty());
  ASSERT_EQ(c.drives.size(), 1U);
  const std::vector<CanBusConfig> b = buses_of(c);
  ASSERT_EQ(b.size(), 1U);
  EXPECT_EQ(b[0].name, "vcan0");
  EXPECT_FALSE(b[0].fd);
  EXPECT_EQ(b[0].bit_rate, 500'000U);
  EXPECT_DOUBLE_EQ(b[0].max_bus_load, 0.8);
  EXPECT_EQ(b[0].drives[0].node_id, 3);
}

TEST(BusLayoutReaderTest, RefusesUnknownKeysAndMixedForms) {
  expect_unreadable("buses: [{name: a, interface: can0, bitrate: 1000000}]",
                    "hal.canopen.buses[0].bitrate: unknown key");
  expect_unreadable(
      "buses: [{name: a, interface: can0, encoders: [{joint: j, node_id: 7, "
      "subindex: 1}]}]",
      "hal.canopen.buses[0].encoders[0].subindex: unknown key");
  expect_unreadable("buses: [{name: a, interface: can0, encoders: [{joint: j}]}]",
                    "hal.canopen.buses[0].encoders[0].node_id");
  expect_unreadable("buses: [{interface: can0}]", "hal.canopen.buses[0].name");
  expect_unreadable("buses: [{name: a, interface: can0, drives: [{joint: j, node_id: 300}]}]",
                    "hal.canopen.buses[0].drives[0].node_id: 300 must be <= 127");
  expect_unreadable("interface: can0\nbuses: [{name: a, interface: can1}]",
                    "hal.canopen.interface: can0 belongs to the single-bus form");
  expect_unreadable("drives: [{joint: j, node_id: 1}]\nbuses: [{name: a, interface: can1}]",
                    "hal.canopen.drives: (a list) belongs to the single-bus form");
  expect_unreadable("buses: []", "hal.canopen.buses: [] must list at least one bus");
}

TEST(BusLayoutReaderTest, TheShippedWholeArmLayoutsGiveTheDocumentedLoads) {
  const CanopenBusConfig fd =
      read_layout_file(TROCAR_CANOPEN_CONFIG_DIR "/arm-fd-2bus.layout.yaml");
  EXPECT_NO_THROW(validate_layout(fd));
  const std::vector<BusLoad> f = layout_loads(fd);
  ASSERT_EQ(f.size(), 2U);
  EXPECT_NEAR(f[0].load, 0.49035, 0.0001);
  EXPECT_NEAR(f[1].load, 0.4932, 0.0001);
  const CanopenBusConfig classic =
      read_layout_file(TROCAR_CANOPEN_CONFIG_DIR "/arm-classic-3bus.layout.yaml");
  EXPECT_NO_THROW(validate_layout(classic));
  EXPECT_DOUBLE_EQ(classic.period_s, 0.002);
  const std::vector<BusLoad> c = layout_loads(classic);
  ASSERT_EQ(c.size(), 3U);
  EXPECT_NEAR(c[0].load, 0.5313, 0.0001);
  EXPECT_NEAR(c[1].load, 0.5313, 0.0001);
  EXPECT_NEAR(c[2].load, 0.5578, 0.0001);
}

/// "bus: drive joint/node, ...; encoder joint/node, ..." of every bus, in the layout's order.
std::vector<std::string> nodes_by_bus(const CanopenBusConfig& c) {
  std::vector<std::string> out;
  for (const CanBusConfig& b : c.buses) {
    std::string s = b.name + ":";
    for (const DriveConfig& d : b.drives) {
      s += " drive " + d.name + "/" + std::to_string(d.node_id);
    }
    for (const EncoderNodeConfig& e : b.encoders) {
      s += " encoder " + e.joint + "/" + std::to_string(e.node_id);
    }
    out.push_back(s);
  }
  return out;
}

TEST(BusLayoutReaderTest, TheShippedWholeArmLayoutsFollowTable1sActiveAndPassiveJoints) {
  // η = 1 on joints 1-3 and 7-11: CiA 402 drives; η = 0 on 4-6 (the set-up wrist): CiA 406
  // encoders; node id = joint number, as the plant (sim/plant/config/laparoscopic_arm.yaml).
  const CanopenBusConfig fd =
      read_layout_file(TROCAR_CANOPEN_CONFIG_DIR "/arm-fd-2bus.layout.yaml");
  EXPECT_EQ(nodes_by_bus(fd), nodes_by_bus(whole_arm_fd()));
  EXPECT_THAT(nodes_by_bus(fd),
              ElementsAre("bus_a: drive joint_1/1 drive joint_2/2 drive joint_3/3 drive joint_7/7 "
                          "drive joint_10/10",
                          "bus_b: drive joint_8/8 drive joint_9/9 drive joint_11/11 encoder "
                          "joint_4/4 encoder joint_5/5 encoder joint_6/6"));
  const CanopenBusConfig classic =
      read_layout_file(TROCAR_CANOPEN_CONFIG_DIR "/arm-classic-3bus.layout.yaml");
  EXPECT_THAT(nodes_by_bus(classic),
              ElementsAre("base: drive joint_1/1 drive joint_2/2 drive joint_3/3",
                          "arm: drive joint_7/7 drive joint_8/8 drive joint_9/9",
                          "tool: drive joint_10/10 drive joint_11/11 encoder joint_4/4 encoder "
                          "joint_5/5 encoder joint_6/6"));
  // The orienting wrist's drives: 1000 per mille is the plant's 10 N·m gearhead peak (j7-j9).
  for (const CanopenBusConfig* c : {&fd, &classic}) {
    for (const CanBusConfig& b : c->buses) {
      for (const DriveConfig& d : b.drives) {
        if (d.name == "joint_7" || d.name == "joint_8" || d.name == "joint_9") {
          EXPECT_DOUBLE_EQ(d.rated_torque, 10.0) << b.name << " " << d.name;
          EXPECT_EQ(d.max_torque_permille, 1000) << b.name << " " << d.name;
        }
      }
    }
  }
}

}  // namespace
}  // namespace trocar::canopen
