#include "trocar/ros_tap/sample_file.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "trocar/ros_tap/ros_types.hpp"

namespace trocar::ros_tap {
namespace {

std::string error_of(const std::string& text) {
  try {
    (void)parse_sample_file(text, "f.txt");
  } catch (const SampleFileError& e) {
    return e.what();
  }
  return "";
}

TEST(SampleFileTest, ParsesStampsAndBytesSkippingCommentsAndBlankLines) {
  const auto s =
      parse_sample_file("# header\n\n12 00010000\r\n9223372036854775807 aBcD\n", "f.txt");
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[0].stamp_ns, 12);
  EXPECT_EQ(s[0].bytes, (std::vector<std::uint8_t>{0x00, 0x01, 0x00, 0x00}));
  EXPECT_EQ(s[1].stamp_ns, 9223372036854775807);
  EXPECT_EQ(s[1].bytes, (std::vector<std::uint8_t>{0xab, 0xcd}));
}

TEST(SampleFileTest, RefusesEachMalformedLineNamingItsLineTheValueAndWhy) {
  struct Case {
    std::string text, want;
  };
  const std::vector<Case> cases{
      {"# c\n0001", "f.txt:2: \"0001\" (expected \"<stamp_ns> <hex bytes>\": no space)"},
      {"-5 00", "f.txt:1: stamp_ns: \"-5\" (a non-negative decimal integer [ns])"},
      {"1e3 00", "f.txt:1: stamp_ns: \"1e3\" (a non-negative decimal integer [ns])"},
      {"9223372036854775808 00", "f.txt:1: stamp_ns: 9223372036854775808 (beyond int64)"},
      {"1 ", "f.txt:1: bytes: none (a sample has at least one byte)"},
      {"1 000", "f.txt:1: bytes: 3 hex digits (two digits a byte: an odd count)"},
      {"1 00zz", "f.txt:1: bytes: 'z' at column 5 (not a hex digit)"},
      {"1 00 001", "f.txt:1: bytes: ' ' at column 5 (not a hex digit)"},
      {"1 " + std::string(2 * kMaxSampleBytes + 2, '0'),
       "f.txt:1: bytes: 1048577 (at most 1048576)"},
  };
  for (const Case& c : cases) EXPECT_EQ(error_of(c.text), c.want) << c.text.substr(0, 30);
}

TEST(SampleFileTest, FormattedSamplesParseBackToTheSameStampsAndBytes) {
  const std::vector<RawSample> in{{0, {0x00, 0x01, 0x00, 0x00, 0xff}}, {1'700'000'000'123, {0x7f}}};
  std::string text;
  for (const RawSample& s : in) text += format_sample(s) + "\n";
  EXPECT_EQ(text, "0 00010000ff\n1700000000123 7f\n");
  const auto out = parse_sample_file(text, "f.txt");
  ASSERT_EQ(out.size(), in.size());
  for (std::size_t i = 0; i < in.size(); ++i) {
    EXPECT_EQ(out[i].stamp_ns, in[i].stamp_ns);
    EXPECT_EQ(out[i].bytes, in[i].bytes);
  }
}

TEST(SampleFileTest, AWriteScheduleRefusesAStampBeforeThePreviousOne) {
  const auto ok = parse_sample_file("0 00\n5 00\n5 00\n", "f.txt");
  EXPECT_NO_THROW(check_write_schedule(ok, "f.txt"));
  const auto bad = parse_sample_file("0 00\n5 00\n4 00\n", "f.txt");
  try {
    check_write_schedule(bad, "f.txt");
    FAIL() << "accepted a stamp going back";
  } catch (const SampleFileError& e) {
    EXPECT_STREQ(e.what(),
                 "f.txt: sample 3: stamp_ns 4 is before sample 2's 5 (the stamps of samples to "
                 "write are send times: non-decreasing)");
  }
}

TEST(SampleFileTest, AFileThatCannotBeOpenedIsNamed) {
  try {
    (void)read_sample_file("/nonexistent/samples.txt");
    FAIL();
  } catch (const SampleFileError& e) {
    EXPECT_STREQ(e.what(), "/nonexistent/samples.txt: cannot be opened");
  }
}

TEST(RosTypesTest, FindsEveryTypeByItsRos2NameAndItsDdsName) {
  const RosType* js = find_ros_type("sensor_msgs/msg/JointState");
  ASSERT_NE(js, nullptr);
  EXPECT_STREQ(js->descriptor->m_typename, "sensor_msgs::msg::dds_::JointState_");
  EXPECT_EQ(find_ros_type("sensor_msgs::msg::dds_::JointState_"), js);
  const RosType* ss = find_ros_type("crtk_msgs/msg/StringStamped");
  ASSERT_NE(ss, nullptr);
  EXPECT_STREQ(ss->descriptor->m_typename, "crtk_msgs::msg::dds_::StringStamped_");
  for (const RosType& t : ros_types()) {
    EXPECT_EQ(find_ros_type(t.ros_name), &t);
    EXPECT_EQ(find_ros_type(t.descriptor->m_typename), &t);
  }
  EXPECT_EQ(find_ros_type("sensor_msgs/JointState"), nullptr);
  EXPECT_EQ(find_ros_type(""), nullptr);
}

}  // namespace
}  // namespace trocar::ros_tap
