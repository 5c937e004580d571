#include "trocar/view/dds_source.hpp"

#include <chrono>
#include <optional>
#include <utility>

#include "trocar/bridge/dds_bridge.hpp"
#include "trocar/dds/endpoint.hpp"
#include "trocar/dds/loopback_config.hpp"
#include "trocar/dds/participant.hpp"
#include "trocar/dds/qos.hpp"
#include "trocar/view/payloads.hpp"

namespace trocar::view {

namespace {

enum Token : dds_attach_t { kTelemetry = 1, kReliableTelemetry, kArm, kStream, kTrajectory };

/// Longest a wait for samples lasts (how soon run() sees `stop`).
constexpr std::chrono::milliseconds kWaitTimeout{100};

}  // namespace

struct DdsSource::Impl {
  Impl(const ViewConfig& c, Sink s)
      : sink(std::move(s)),
        participant(dds::ParticipantOptions{
            static_cast<dds_domainid_t>(c.domain_id),
            c.dds_config.empty() ? dds::loopback_config_xml() : c.dds_config}),
        telemetry_topic(participant),
        telemetry(participant, telemetry_topic, dds::stream_qos(c.arm_id)),
        reliable_topic(participant, bridge::kReliableTelemetryTopic),
        reliable(participant, reliable_topic,
                 // The writer's QoS (trocar::bridge): reliable, keep-last of its depth.
                 dds::stream_qos(c.arm_id).reliable().keep_last(bridge::kReliableTelemetryDepth)),
        arm_topic(participant),
        arm(participant, arm_topic, dds::arm_status_qos(c.arm_id)),
        stream_topic(participant),
        stream(participant, stream_topic, dds::stream_status_qos(c.arm_id)),
        trajectory_topic(participant),
        trajectory(participant, trajectory_topic, dds::reply_qos(c.arm_id)),
        waitset(participant) {
    waitset.attach_data(telemetry.get(), kTelemetry);
    waitset.attach_data(reliable.get(), kReliableTelemetry);
    waitset.attach_data(arm.get(), kArm);
    waitset.attach_data(stream.get(), kStream);
    waitset.attach_data(trajectory.get(), kTrajectory);
  }

  void on_telemetry(const dds::JointTelemetrySample& s) {
    // Both streams carry the same ticks when trocard publishes the reliable one: forward each
    // tick once, in order (a best-effort sample that arrives after its reliable twin is skipped).
    if (last_tick && s.tick <= *last_tick) return;
    last_tick = s.tick;
    std::string json = telemetry_json(s, ++telemetry_seq);
    if (s.tick % kDisplayDecimation == 0)
      sink(ChannelId::kTelemetryDisplay, time_ns(s.stamp), json);
    sink(ChannelId::kTelemetry, time_ns(s.stamp), std::move(json));
  }

  void on_arm(const dds::ArmStatusSample& s) {
    const std::uint64_t ts = time_ns(s.stamp);
    sink(ChannelId::kArmStatus, ts, arm_status_json(s, ++arm_seq));
    if (!last_arm || !same_faults(**last_arm, s)) {
      sink(ChannelId::kFaults, ts, faults_json(s, ++faults_seq));
    }
    // Keep a copy for the next comparison (the loaned sample goes back to Cyclone).
    auto copy = std::make_unique<dds::Sample<dds::ArmStatusSample>>();
    dds::resize_sequence((*copy)->faults, s.faults._length);
    for (std::uint32_t i = 0; i < s.faults._length; ++i)
      (*copy)->faults._buffer[i] = s.faults._buffer[i];
    last_arm = std::move(copy);
  }

  Sink sink;
  dds::Participant participant;
  dds::Topic<dds::JointTelemetrySample> telemetry_topic;
  dds::Reader<dds::JointTelemetrySample> telemetry;
  dds::Topic<dds::JointTelemetrySample> reliable_topic;
  dds::Reader<dds::JointTelemetrySample> reliable;
  dds::Topic<dds::ArmStatusSample> arm_topic;
  dds::Reader<dds::ArmStatusSample> arm;
  dds::Topic<dds::StreamStatusSample> stream_topic;
  dds::Reader<dds::StreamStatusSample> stream;
  dds::Topic<dds::TrajectoryStatusSample> trajectory_topic;
  dds::Reader<dds::TrajectoryStatusSample> trajectory;
  dds::WaitSet waitset;
  std::optional<std::uint64_t> last_tick;
  std::unique_ptr<dds::Sample<dds::ArmStatusSample>> last_arm;  // null before the first
  std::uint64_t telemetry_seq = 0, arm_seq = 0, faults_seq = 0, stream_seq = 0, trajectory_seq = 0;
};

DdsSource::DdsSource(const ViewConfig& config, Sink sink)
    : impl_(std::make_unique<Impl>(config, std::move(sink))) {}
DdsSource::~DdsSource() = default;

void DdsSource::run(const std::atomic<bool>& stop) {
  Impl& m = *impl_;
  constexpr std::size_t kMax = 4096;
  while (!stop.load()) {
    (void)m.waitset.wait(kWaitTimeout);
    // Reliable first: its ticks are complete, so the best-effort twins of the same ticks drop out.
    (void)m.reliable.take([&](const auto& s, const auto&) { m.on_telemetry(s); }, kMax);
    // While trocard publishes the reliable stream, the best-effort one is only drained: it may
    // run ahead of the reliable one and would make its next ticks look old.
    const bool reliable_live = m.reliable.subscription_matched().current_count > 0;
    (void)m.telemetry.take(
        [&](const auto& s, const auto&) {
          if (!reliable_live) m.on_telemetry(s);
        },
        kMax);
    (void)m.arm.take([&](const auto& s, const auto&) { m.on_arm(s); }, kMax);
    (void)m.stream.take(
        [&](const auto& s, const auto&) {
          m.sink(ChannelId::kStreamStatus, time_ns(s.stamp), stream_status_json(s, ++m.stream_seq));
        },
        kMax);
    (void)m.trajectory.take(
        [&](const auto& s, const auto&) {
          m.sink(ChannelId::kTrajectoryStatus, time_ns(s.stamp),
                 trajectory_status_json(s, ++m.trajectory_seq));
        },
        kMax);
  }
}

}  // namespace trocar::view
