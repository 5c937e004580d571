// The recorder reads a telemetry sample's tick from its wire bytes (to count ticks DDS dropped)
// without decoding the rest.

#include <gtest/gtest.h>

#include <vector>

#include "trocar/record/recorder.hpp"

namespace trocar::record {
namespace {

TEST(TelemetryTick, ReadsTheTickOfAnXcdr2SampleAsCycloneWritesIt) {
  // The first 28 bytes of a JointTelemetry trocard published (arm "rectest", tick 701):
  // D_CDR2_LE, DHEADER, arm_id, then the tick aligned to 4.
  const std::vector<std::uint8_t> b{0x00, 0x09, 0x00, 0x00, 0x60, 0x01, 0x00, 0x00, 0x08, 0x00,
                                    0x00, 0x00, 'r',  'e',  'c',  't',  'e',  's',  't',  0x00,
                                    0xbd, 0x02, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00};
  EXPECT_EQ(telemetry_tick(b), 701U);
}

TEST(TelemetryTick, AlignsTheTickTo8InXcdr1) {
  // CDR_LE: no DHEADER; arm "arm0\0" (4 + 5 bytes) ends at body offset 9, the tick is at 16.
  std::vector<std::uint8_t> b{0x00, 0x01, 0x00, 0x00, 0x05, 0x00, 0x00, 0x00, 'a', 'r',
                              'm',  '0',  0x00, 0,    0,    0,    0,    0,    0,   0};
  for (int i = 0; i < 8; ++i) b.push_back(i == 1 ? 0x01 : 0x00);  // 256
  EXPECT_EQ(telemetry_tick(b), 256U);
}

TEST(TelemetryTick, RefusesWhatIsNotATelemetrySample) {
  EXPECT_EQ(telemetry_tick(std::vector<std::uint8_t>{0x00, 0x09}), std::nullopt);
  // Big-endian CDR is not what trocard writes.
  EXPECT_EQ(telemetry_tick(std::vector<std::uint8_t>(40, 0)), std::nullopt);
  // An arm id longer than the sample.
  const std::vector<std::uint8_t> cut{0x00, 0x09, 0x00, 0x00, 0x60, 0x01, 0x00,
                                      0x00, 0xff, 0x00, 0x00, 0x00, 'r',  'e'};
  EXPECT_EQ(telemetry_tick(cut), std::nullopt);
}

}  // namespace
}  // namespace trocar::record

namespace trocar::record {
namespace {

TEST(TelemetryStamp, ReadsTheStampBehindTheTickAndTheTimeDheader) {
  // As above (arm "rectest", tick 701), then Time's DHEADER (8) and sec 1765970000, nanosec 5.
  std::vector<std::uint8_t> b{0x00, 0x09, 0x00, 0x00, 0x60, 0x01, 0x00, 0x00, 0x08, 0x00,
                              0x00, 0x00, 'r',  'e',  'c',  't',  'e',  's',  't',  0x00,
                              0xbd, 0x02, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00};
  const std::vector<std::uint8_t> time{0x08, 0x00, 0x00, 0x00, 0x50, 0x90,
                                       0x42, 0x69, 0x05, 0x00, 0x00, 0x00};
  b.insert(b.end(), time.begin(), time.end());
  EXPECT_EQ(telemetry_stamp(b), 1765970000ULL * 1'000'000'000ULL + 5U);
  // One byte short. (Not resize(size - 1): GCC 12 under ASan reports a -Warray-bounds false
  // positive in the inlined memset and -Werror fails the build.)
  b.pop_back();
  EXPECT_EQ(telemetry_stamp(b), std::nullopt);
}

TEST(RosHeaderStamp, ReadsHeaderStampOfAnXcdr1Message) {
  const std::vector<std::uint8_t> b{0x00, 0x01, 0x00, 0x00, 0x50, 0x90, 0x42, 0x69,
                                    0x15, 0xcd, 0x5b, 0x07, 0x01, 0x00, 0x00, 0x00};
  EXPECT_EQ(ros_header_stamp(b), 1765970000ULL * 1'000'000'000ULL + 123456789U);
  // XCDR2 or a nanosec of 1e9 or more is not a ROS header.
  std::vector<std::uint8_t> x2 = b;
  x2[1] = 0x09;
  EXPECT_EQ(ros_header_stamp(x2), std::nullopt);
  std::vector<std::uint8_t> big = b;
  big[11] = 0xff;
  EXPECT_EQ(ros_header_stamp(big), std::nullopt);
}

}  // namespace
}  // namespace trocar::record
