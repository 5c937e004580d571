// trocar-ros-tap against Cyclone on loopback (domain 220), the tap a child process: bytes it
// writes read back here as the generated C type, samples written here are captured byte for
// byte, and its usage errors name what and why.
#include <dds/dds.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>

#include "ros2.h"
#include "trocar/dds/entity.hpp"
#include "trocar/dds/malformed_samples.hpp"
#include "trocar/dds/participant.hpp"
#include "trocar/dds/qos.hpp"
#include "trocar/ros_tap/sample_file.hpp"
#include "trocar/testing/child_process.hpp"

namespace trocar::ros_tap {
namespace {

using namespace std::chrono_literals;
using trocar::testing::run;

constexpr int kDomain = 220;
const std::string kTap = TROCAR_ROS_TAP;
const std::string kLoopback = TROCAR_ROS_TAP_LOOPBACK_CONFIG;

// XCDR1 little endian by hand, from the OMG CDR rules (alignment relative to the byte after the
// 4-byte encapsulation header; a string is its length with the NUL, its bytes, the NUL): an
// encoder that is neither Cyclone's nor the tap's.
class Cdr {
 public:
  Cdr() : b_{0x00, 0x01, 0x00, 0x00} {}
  Cdr& u32(std::uint32_t v) { return put(&v, 4); }
  Cdr& i32(std::int32_t v) { return put(&v, 4); }
  Cdr& f64(double v) { return put(&v, 8); }
  Cdr& str(const std::string& s) {
    u32(static_cast<std::uint32_t>(s.size() + 1));
    b_.insert(b_.end(), s.begin(), s.end());
    b_.push_back(0);
    return *this;
  }
  [[nodiscard]] const std::vector<std::uint8_t>& bytes() const { return b_; }

 private:
  Cdr& put(const void* v, std::size_t n) {
    while ((b_.size() - 4) % n != 0) b_.push_back(0);
    const auto* p = static_cast<const std::uint8_t*>(v);
    b_.insert(b_.end(), p, p + n);
    return *this;
  }
  std::vector<std::uint8_t> b_;
};

class TapLoopbackTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("trocar-ros-tap-" + std::to_string(getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override {
    if (!HasFailure()) std::filesystem::remove_all(dir_);
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  std::string write_file(const std::string& name, const std::string& text) const {
    std::ofstream(path(name)) << text;
    return path(name);
  }
  std::vector<std::string> tap(const std::string& mode, const std::string& topic,
                               const std::string& type, std::vector<std::string> extra) const {
    std::vector<std::string> v{kTap,  mode,     "--domain", std::to_string(kDomain), "--topic",
                               topic, "--type", type,       "--dds-config",          kLoopback};
    v.insert(v.end(), extra.begin(), extra.end());
    return v;
  }
  std::filesystem::path dir_;
};

dds::Participant participant() {
  return dds::Participant(dds::ParticipantOptions{kDomain, kLoopback});
}

dds::Qos ros_default_qos() {
  dds::Qos q;
  q.reliable().keep_last(10).volatile_durability();
  return q;
}

TEST_F(TapLoopbackTest, WritePutsTheFileBytesOnTheWireUnchangedMalformedOnesIncluded) {
  // A JointState encoded by hand, and before it the same bytes cut short (a broken peer's).
  const std::vector<std::uint8_t> good = Cdr()
                                             .i32(7)
                                             .u32(8)
                                             .str("tap_base")
                                             .u32(2)
                                             .str("j1")
                                             .str("j2")
                                             .u32(2)
                                             .f64(0.5)
                                             .f64(-0.25)
                                             .u32(2)
                                             .f64(1.0)
                                             .f64(2.0)
                                             .u32(0)
                                             .bytes();
  const RawSample cut{0, {good.begin(), good.begin() + 22}};
  const RawSample whole{1'000'000, good};
  const std::string file =
      write_file("in.txt", format_sample(cut) + "\n" + format_sample(whole) + "\n");

  const std::string topic = "rt/tap_test/servo_jp";
  dds::MalformedSampleMonitor monitor;  // before the participant: sees every drop
  dds::Participant p = participant();
  dds::Entity t(dds_create_topic(p.get(), &sensor_msgs_msg_dds__JointState__desc, topic.c_str(),
                                 nullptr, nullptr),
                "dds_create_topic");
  dds::Entity r(dds_create_reader(p.get(), t.get(), ros_default_qos().get(), nullptr),
                "dds_create_reader");

  const auto w =
      run(tap("write", topic, "sensor_msgs/msg/JointState", {"--in", file}), path("tap.log"));
  ASSERT_EQ(w.code, 0) << w.output;
  EXPECT_NE(w.output.find("wrote 2 samples of sensor_msgs/msg/JointState to " + topic),
            std::string::npos)
      << w.output;

  // The tap waited for the acknowledgements: both samples are here (the cut one dropped by this
  // process's Cyclone while deserializing, as every reader drops it).
  sensor_msgs_msg_dds__JointState_ js{};
  void* samples[1] = {&js};
  dds_sample_info_t info{};
  int got = 0;
  for (int i = 0; i < 200 && got == 0; ++i) {
    got = dds_take(r.get(), samples, &info, 1, 1);
    if (got == 0) std::this_thread::sleep_for(10ms);
  }
  ASSERT_EQ(got, 1);
  EXPECT_EQ(js.header.stamp.sec, 7);
  EXPECT_EQ(js.header.stamp.nanosec, 8u);
  EXPECT_STREQ(js.header.frame_id, "tap_base");
  ASSERT_EQ(js.name._length, 2u);
  EXPECT_STREQ(js.name._buffer[0], "j1");
  EXPECT_STREQ(js.name._buffer[1], "j2");
  ASSERT_EQ(js.position._length, 2u);
  EXPECT_EQ(js.position._buffer[0], 0.5);
  EXPECT_EQ(js.position._buffer[1], -0.25);
  ASSERT_EQ(js.velocity._length, 2u);
  EXPECT_EQ(js.velocity._buffer[1], 2.0);
  EXPECT_EQ(js.effort._length, 0u);
  dds_sample_free(&js, &sensor_msgs_msg_dds__JointState__desc, DDS_FREE_CONTENTS);
  EXPECT_EQ(dds_take(r.get(), samples, &info, 1, 1), 0) << "more than the one valid sample";
  EXPECT_EQ(monitor.count(topic), 1u) << "the cut sample did not reach this process's Cyclone";
}

TEST_F(TapLoopbackTest, CaptureRecordsTheWireBytesAndSourceTimestampOfEverySample) {
  const std::string topic = "rt/tap_test/state_command";
  const std::string out = path("cap.txt");
  trocar::testing::ChildProcess cap(
      tap("capture", topic, "crtk_msgs/msg/StringStamped",
          {"--out", out, "--count", "2", "--duration-s", "30", "--first-s", "30"}),
      path("cap.log"));

  dds::Participant p = participant();
  dds::Entity t(dds_create_topic(p.get(), &crtk_msgs_msg_dds__StringStamped__desc, topic.c_str(),
                                 nullptr, nullptr),
                "dds_create_topic");
  dds::Entity w(dds_create_writer(p.get(), t.get(), ros_default_qos().get(), nullptr),
                "dds_create_writer");
  dds_publication_matched_status_t m{};
  for (int i = 0; i < 2000 && m.current_count == 0; ++i) {
    (void)dds_get_publication_matched_status(w.get(), &m);
    std::this_thread::sleep_for(10ms);
  }
  ASSERT_EQ(m.current_count, 1u) << cap.output();

  crtk_msgs_msg_dds__StringStamped_ a{};
  a.header.stamp = {1, 2};
  a.header.frame_id = const_cast<char*>("");
  a.string = const_cast<char*>("enable");
  crtk_msgs_msg_dds__StringStamped_ b{};
  b.header.stamp = {-3, 4};
  b.header.frame_id = const_cast<char*>("f");
  b.string = const_cast<char*>("home");
  ASSERT_EQ(dds_write_ts(w.get(), &a, 1'700'000'000'000'000'001), DDS_RETCODE_OK);
  ASSERT_EQ(dds_write_ts(w.get(), &b, 1'700'000'000'000'000'002), DDS_RETCODE_OK);
  const auto code = cap.wait_exit(30000);
  ASSERT_EQ(code, 0) << cap.output();

  const auto got = read_sample_file(out);
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0].stamp_ns, 1'700'000'000'000'000'001);
  EXPECT_EQ(got[1].stamp_ns, 1'700'000'000'000'000'002);
  // Cyclone pads a sample to a multiple of 4 and says how many bytes it added in the low bits of
  // the encapsulation options (XTypes 1.3, 7.6.3.1.2): "enable" ends one byte short, "home" three.
  std::vector<std::uint8_t> want_a = Cdr().i32(1).u32(2).str("").str("enable").bytes();
  ASSERT_EQ(want_a.size(), 31u);
  want_a.push_back(0);
  want_a[3] = 1;
  std::vector<std::uint8_t> want_b = Cdr().i32(-3).u32(4).str("f").str("home").bytes();
  ASSERT_EQ(want_b.size(), 29u);
  want_b.insert(want_b.end(), 3, 0);
  want_b[3] = 3;
  EXPECT_EQ(format_sample({0, got[0].bytes}), format_sample({0, want_a}));
  EXPECT_EQ(format_sample({0, got[1].bytes}), format_sample({0, want_b}));
}

TEST_F(TapLoopbackTest, BadOptionsAndFilesExitTwoNamingWhatAndWhyAndNoReaderExitsThree) {
  const std::string good = write_file("good.txt", "0 0001000000000000\n");
  const std::string odd = write_file("odd.txt", "# c\n0 000\n");
  const std::string back = write_file("back.txt", "5 00\n4 00\n");
  const std::string empty = write_file("empty.txt", "# nothing\n");
  const std::string js = "sensor_msgs/msg/JointState";
  struct Case {
    std::vector<std::string> argv;
    std::string want;
  };
  const std::vector<Case> cases{
      {tap("write", "rt/a/servo_jp", "sensor_msgs/JointState", {"--in", good}),
       "--type: \"sensor_msgs/JointState\" is not a type of the tap (one of: "
       "builtin_interfaces/msg/Time, "},
      {tap("write", "rt/a/servo_jp", js, {"--in", path("missing.txt")}),
       "--in: " + path("missing.txt") + ": cannot be opened"},
      {tap("write", "rt/a/servo_jp", js, {"--in", odd}),
       "--in: " + odd + ":2: bytes: 3 hex digits (two digits a byte: an odd count)"},
      {tap("write", "rt/a/servo_jp", js, {"--in", back}),
       "--in: " + back + ": sample 2: stamp_ns 4 is before sample 1's 5"},
      {tap("write", "rt/a/servo_jp", js, {"--in", empty}),
       "--in: \"" + empty + "\" holds no sample"},
      {tap("write", "rt/a b", js, {"--in", good}),
       "--topic: \"rt/a b\" holds a space or non-printable character"},
      {tap("capture", "", js, {"--out", path("o.txt")}), "--topic: empty"},
      {tap("capture", "rt/a/measured_js", js, {"--out", "/nonexistent/o.txt"}),
       "--out: \"/nonexistent/o.txt\" cannot be written"},
      {tap("capture", "rt/a/measured_js", js, {"--out", path("o.txt"), "--depth", "0"}), "--depth"},
      {{kTap, "write", "--type", js, "--in", good}, "--topic is required"},
      {{kTap, "capture", "--topic", "t", "--type", js, "--out", "o", "--domain", "233"},
       "--domain"},
  };
  int i = 0;
  for (const Case& c : cases) {
    const auto r = run(c.argv, path("bad-" + std::to_string(++i) + ".log"));
    EXPECT_EQ(r.code, 2) << c.want << "\n" << r.output;
    EXPECT_NE(r.output.find(c.want), std::string::npos) << r.output;
  }
  const auto none = run(tap("write", "rt/tap_test/nobody", js, {"--in", good, "--match-s", "0.3"}),
                        path("none.log"));
  EXPECT_EQ(none.code, 3) << none.output;
  EXPECT_NE(
      none.output.find("0 of --readers 1 readers of rt/tap_test/nobody matched within --match-s "
                       "0.3 s"),
      std::string::npos)
      << none.output;
  const auto quiet =
      run(tap("capture", "rt/tap_test/quiet", js, {"--out", path("q.txt"), "--first-s", "0.3"}),
          path("quiet.log"));
  EXPECT_EQ(quiet.code, 3) << quiet.output;
  EXPECT_NE(quiet.output.find("no sample on rt/tap_test/quiet within --first-s 0.3 s"),
            std::string::npos)
      << quiet.output;
}

}  // namespace
}  // namespace trocar::ros_tap
