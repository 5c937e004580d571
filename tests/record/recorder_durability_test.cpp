// trocar-record's reliable readers against both kinds of reliable writer a trocard offers:
// transient-local (this one: the ticks written before the match are handed over on matching)
// and volatile (a trocard from before that: the recorder reads it volatile instead of not at
// all). Real Cyclone DDS on loopback, the recorder and the writer in this process.

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <functional>
#include <string>
#include <thread>

#include "trocar/dds/endpoint.hpp"
#include "trocar/dds/loopback_config.hpp"
#include "trocar/dds/participant.hpp"
#include "trocar/dds/qos.hpp"
#include "trocar/dds/topics.hpp"
#include "trocar/record/recorder.hpp"

namespace trocar::record {
namespace {

using namespace std::chrono_literals;

constexpr const char* kTopic = "trocar/v1/joint_telemetry_reliable";
constexpr std::uint64_t kTicks = 200;

bool wait_until(const std::function<bool()>& done, std::chrono::seconds timeout = 10s) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (!done()) {
    if (std::chrono::steady_clock::now() > until) return false;
    std::this_thread::sleep_for(5ms);
  }
  return true;
}

class RecorderDurabilityTest : public ::testing::Test {
 protected:
  RecorderDurabilityTest()
      : domain_(static_cast<int>(10 + static_cast<unsigned>(getpid()) % 80)),
        arm_("rd" + std::to_string(getpid())),
        output_(std::filesystem::temp_directory_path() /
                ("trocar-recorder-durability-" + std::to_string(getpid()) + "-" +
                 ::testing::UnitTest::GetInstance()->current_test_info()->name() + ".mcap")),
        participant_(dds::ParticipantOptions{static_cast<dds_domainid_t>(domain_),
                                             dds::loopback_config_xml()}),
        topic_(participant_, kTopic) {
    std::filesystem::remove(output_);
  }
  ~RecorderDurabilityTest() override { std::filesystem::remove(output_); }

  RecorderOptions options() const {
    RecorderOptions o;
    o.arm = arm_;
    o.domain = domain_;
    o.output = output_.string();
    o.ros2 = false;
    return o;
  }
  /// Writes ticks first..last, as trocard's reliable telemetry writer does.
  void write_ticks(dds::Writer<dds::JointTelemetrySample>& writer, std::uint64_t first,
                   std::uint64_t last) {
    dds::Sample<dds::JointTelemetrySample> s;
    ASSERT_TRUE(dds::set_string(s->arm_id, arm_));
    for (std::uint64_t t = first; t <= last; ++t) {
      s->tick = t;
      ASSERT_EQ(writer.write(*s), DDS_RETCODE_OK) << "tick " << t;
    }
  }
  /// Stops the recorder once it took `ticks` telemetry samples (or after 10 s) and checks that
  /// it took exactly those, none missing or lost.
  void expect_every_tick_recorded(Recorder& recorder, std::uint64_t ticks) {
    EXPECT_TRUE(wait_until([&] { return recorder.telemetry_taken() >= ticks; }))
        << "the recorder took " << recorder.telemetry_taken() << " of " << ticks << " ticks";
    recorder.stop();
    const RecorderReport r = recorder.report();
    bool found = false;
    for (const ChannelReport& c : r.channels) {
      if (c.topic != kTopic) continue;
      found = true;
      EXPECT_EQ(c.taken, ticks);
      EXPECT_EQ(c.written, ticks);
    }
    EXPECT_TRUE(found) << "no " << kTopic << " channel";
    EXPECT_EQ(r.telemetry_ticks_missing, 0u);
    EXPECT_EQ(r.lost, 0u);
  }

  int domain_;
  std::string arm_;
  std::filesystem::path output_;
  dds::Participant participant_;
  dds::Topic<dds::JointTelemetrySample> topic_;
};

TEST_F(RecorderDurabilityTest, RecorderJoiningLateGetsTheTicksTheTransientLocalWriterKept) {
  // trocard's QoS (bridge::kReliableTelemetryDepth): every tick written before the recorder
  // exists is in the file.
  dds::Qos offered = dds::stream_qos(arm_);
  offered.reliable(1ms).keep_last(2000).transient_local(2000);
  dds::Writer<dds::JointTelemetrySample> writer(participant_, topic_, offered);
  write_ticks(writer, 1, kTicks);
  Recorder recorder(options());
  recorder.start();
  expect_every_tick_recorded(recorder, kTicks);
}

TEST_F(RecorderDurabilityTest, RecordsAnOlderDaemonsVolatileReliableWriterFromTheMatchOn) {
  // A trocard from before: reliable, volatile. A transient-local reader alone would never match
  // it; the recorder reads it volatile once DDS reports the refusal.
  Recorder recorder(options());
  recorder.start();
  dds::Qos offered = dds::stream_qos(arm_);
  offered.reliable(1ms).keep_last(2000);
  dds::Writer<dds::JointTelemetrySample> writer(participant_, topic_, offered);
  ASSERT_TRUE(wait_until([&] { return writer.publication_matched().current_count > 0; }))
      << "the recorder never matched a volatile reliable telemetry writer";
  write_ticks(writer, 1, kTicks);
  expect_every_tick_recorded(recorder, kTicks);
}

}  // namespace
}  // namespace trocar::record
