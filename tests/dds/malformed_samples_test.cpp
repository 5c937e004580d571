// The recogniser of Cyclone's "deserialization failed" warning, the log line built from it, and
// the monitor's sink through Cyclone's real log.
#include "trocar/dds/malformed_samples.hpp"

#include <dds/dds.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <string>

#include "dds_test_support.hpp"

namespace trocar::dds {
namespace {

// Exactly what Cyclone 0.10.2's q_receive.c logs for a Command with kind 7 (seen from trocard).
// A warning through Cyclone's global log, as its receive thread would write one (Cyclone ends a
// message at a format ending in a newline).
void cyclone_warning(std::string_view message) {
  const std::string m(message);
  dds_log(DDS_LC_WARNING, __FILE__, __LINE__, __func__, "%s\n", m.c_str());
}

constexpr std::string_view kCommandWarning =
    "data(application, vendor 1.16): 1103a3b1:c0ffee01:2a:1503 #12: deserialization "
    "trocar/v1/command/trocar::v1::Command failed (for reasons unknown)";

TEST(DeserializationWarningTest, ParsesWriterSequenceTopicTypeAndReason) {
  const auto f = parse_deserialization_failure(kCommandWarning);
  ASSERT_TRUE(f.has_value());
  EXPECT_EQ(f->writer_guid, "1103a3b1:c0ffee01:2a:1503");
  EXPECT_EQ(f->sequence, 12u);
  EXPECT_EQ(f->topic, "trocar/v1/command");
  EXPECT_EQ(f->type, "trocar::v1::Command");
  EXPECT_EQ(f->reason, "for reasons unknown");
}

TEST(DeserializationWarningTest, SplitsAtTheLastSlashAndTheLastFailedWhateverTheTopicSays) {
  // A topic name is the writer's text: slashes, " failed (" and parentheses in it do not move
  // the type or the reason, which come from the right.
  const auto f = parse_deserialization_failure(
      "data(application, vendor 1.16): 1:2:3:4 #18446744073709551615: deserialization "
      "a/b failed (x)/c/ns::T failed (no content)");
  ASSERT_TRUE(f.has_value());
  EXPECT_EQ(f->topic, "a/b failed (x)/c");
  EXPECT_EQ(f->type, "ns::T");
  EXPECT_EQ(f->reason, "no content");
  EXPECT_EQ(f->sequence, 18446744073709551615u);
  // An empty topic name (a proxy writer without one) still parses.
  const auto e = parse_deserialization_failure(
      "data(application, vendor 1.16): 1:2:3:4 #1: deserialization /ns::T failed (no content)");
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->topic, "");
}

TEST(DeserializationWarningTest, IgnoresEveryOtherMessage) {
  for (const std::string_view m : {
           std::string_view{},
           std::string_view{"malformed packet received from vendor 1.16 state parse:data"},
           // the trace line of a good sample (same prefix, no "deserialization ... failed")
           std::string_view{"data(application, vendor 1.16): 1:2:3:4 #5: ST0 "
                            "trocar/v1/command/trocar::v1::Command:{...}"},
           // cut short, guid not four hex words, sequence not a number or too large, no type
           kCommandWarning.substr(0, kCommandWarning.size() - 1),
           std::string_view{"data(application, vendor 1.16): 1:2:3 #1: deserialization "
                            "t/T failed (x)"},
           std::string_view{"data(application, vendor 1.16): 1:2:3:zz #1: deserialization "
                            "t/T failed (x)"},
           std::string_view{"data(application, vendor 1.16): 1:2:3:4 #x: deserialization "
                            "t/T failed (x)"},
           std::string_view{"data(application, vendor 1.16): 1:2:3:4 #18446744073709551616: "
                            "deserialization t/T failed (x)"},
           std::string_view{"data(application, vendor 1.16): 1:2:3:4 #1: deserialization "
                            "t failed (x)"},
           std::string_view{"data(application, vendor 1.16): 1:2:3:4 #1: deserialization "
                            "t/ failed (x)"},
           std::string_view{"data(application, vendor x): 1:2:3:4 #1: deserialization "
                            "t/T failed (x)"},
       }) {
    EXPECT_FALSE(parse_deserialization_failure(m).has_value()) << m;
  }
}

TEST(DeserializationWarningTest, LogLineNamesTopicTypeWriterAndSequenceEscaped) {
  DeserializationFailure f;
  f.writer_guid = "1:2:3:4";
  f.sequence = 7;
  f.topic = "evil\ntopic";
  f.type = "ns::T";
  f.reason = "for reasons unknown";
  const std::string line = malformed_sample_line(f, 3);
  EXPECT_EQ(line,
            "DDS: dropped a sample that Cyclone could not deserialize (for reasons unknown; e.g. "
            "an enum value out of range): topic evil\\ntopic, type ns::T, writer 1:2:3:4, "
            "sequence #7; the daemon never saw it, so it gets no reply (3 on this topic so far)");
  EXPECT_NE(malformed_sample_line(f, kMalformedLoggedInFull)
                .find("from now on logged at power-of-two counts only"),
            std::string::npos);
}

// Through Cyclone's real global log (the same path as the receive thread's warning): counted
// per topic while a monitor lives, logged by the daemon's logger (spdlog; stdout in this test)
// instead of Cyclone's default sink (stderr), and Cyclone's default sink is back once the last
// monitor is gone.
TEST(MalformedSampleMonitorTest, CountsCycloneWarningsPerTopicWhileInstalledAndRestoresTheDefault) {
  {
    MalformedSampleMonitor m;
    ::testing::internal::CaptureStdout();
    ::testing::internal::CaptureStderr();
    cyclone_warning(kCommandWarning);
    cyclone_warning(
        "data(application, vendor 1.16): 1:2:3:4 #1: deserialization "
        "trocar/v1/joint_trajectory/trocar::v1::JointTrajectory failed (for reasons unknown)");
    cyclone_warning(kCommandWarning);
    cyclone_warning("something else entirely");
    std::fflush(stdout);
    const std::string out = ::testing::internal::GetCapturedStdout();
    const std::string err = ::testing::internal::GetCapturedStderr();
    EXPECT_EQ(m.count(), 3u);
    EXPECT_EQ(m.count("trocar/v1/command"), 2u);
    EXPECT_EQ(m.count("trocar/v1/joint_trajectory"), 1u);
    EXPECT_EQ(m.count("trocar/v1/arm_status"), 0u);
    EXPECT_NE(out.find("topic trocar/v1/command, type trocar::v1::Command, writer "
                       "1103a3b1:c0ffee01:2a:1503, sequence #12; the daemon never saw it, so it "
                       "gets no reply (2 on this topic so far)"),
              std::string::npos)
        << out;
    EXPECT_NE(out.find("DDS (Cyclone): something else entirely"), std::string::npos) << out;
    EXPECT_EQ(err, "");
    {
      // A second monitor (a second bridge in one process) starts from zero and keeps the sink.
      MalformedSampleMonitor inner;
      cyclone_warning(kCommandWarning);
      EXPECT_EQ(inner.count(), 1u);
    }
    cyclone_warning(kCommandWarning);
    EXPECT_EQ(m.count(), 5u);
  }
  ::testing::internal::CaptureStdout();
  ::testing::internal::CaptureStderr();
  cyclone_warning(kCommandWarning);
  std::fflush(stdout);
  const std::string out = ::testing::internal::GetCapturedStdout();
  const std::string err = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(out, "");
  EXPECT_NE(err.find(kCommandWarning), std::string::npos) << err;
}

}  // namespace
}  // namespace trocar::dds
