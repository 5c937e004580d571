#pragma once
/// @file
/// The streaming part of trocard's DDS front end: a console's servo_jp / interpolate_jp samples
/// in, the arm's StreamStatus out. Runs on the service thread (a part of DdsBridge).
///
/// Every sample is either accepted (handed to the RT side) or refused with a reason, and every
/// refusal is counted and reported: after each service cycle that refused one, a StreamStatus
/// carries the counts and the last refusal (console, sequence number, reason code and text), so
/// the console that was refused and the one that owns the stream both see it. A StreamStatus also
/// goes out on every change of the stream's state or owner and every status period.

#include <chrono>
#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <utility>

#include "trocar/bridge/dds_config.hpp"
#include "trocar/dds/convert.hpp"
#include "trocar/dds/endpoint.hpp"
#include "trocar/dds/participant.hpp"
#include "trocar/runtime/control_loop.hpp"
#include "trocar/stream/gate.hpp"

namespace trocar::bridge {

class StreamPort {
 public:
  /// Creates the readers and the status writer. @throws trocar::dds::Error
  StreamPort(const dds::Participant& participant, const BridgeConfig& config);
  StreamPort(const StreamPort&) = delete;
  StreamPort& operator=(const StreamPort&) = delete;

  /// Builds the gate for the loop's joints and limits, publishes the first status.
  void on_start(runtime::ControlLoop& loop);
  /// Takes every sample (checks, ownership, hands over), drains the RT side's events and
  /// publishes the status when due. `opts`: the incoming checks' context.
  void poll(runtime::ControlLoop& loop, const dds::IncomingOptions& opts);
  /// Blocks until a sample is waiting on either stream reader or `until_ns` (CLOCK_MONOTONIC).
  /// @return true if one is waiting. Never throws (a Cyclone failure is logged once, and the
  /// call returns false: the samples are then taken in the next cycle).
  bool wait_samples(std::int64_t until_ns) noexcept;
  /// Takes the waiting samples only (checks, ownership, hands over); poll() does the rest.
  void take_samples(runtime::ControlLoop& loop, const dds::IncomingOptions& opts);
  /// Judges one sample as those of the stream readers are judged (the wire checks, the gate's,
  /// ownership) and hands it over, for a front end that maps its own samples into JointServo
  /// (the ROS 2 profile). Call after take_samples() in the same cycle (events drained first).
  /// @return the refusal (counted and reported in StreamStatus), or nullopt when handed over.
  std::optional<dds::Rejection> offer(runtime::ControlLoop& loop,
                                      const dds::JointServoSample& sample, stream::StreamKind kind,
                                      const dds::IncomingOptions& opts);
  /// A sample refused before it could be mapped into a JointServo: counted and reported as the
  /// wire refusals are.
  void refuse_unmapped(const std::string& console, std::uint64_t sequence,
                       const dds::Rejection& rejection);
  /// A further reader whose samples wake wait_samples() (the ROS 2 profile's stream readers).
  void wake_on(dds_entity_t reader);
  /// The last status published (or to be published), for tests and the log.
  [[nodiscard]] const dds::StreamState& state() const noexcept { return state_; }

 private:
  void take(runtime::ControlLoop& loop, dds::Reader<dds::JointServoSample>& reader,
            stream::StreamKind kind, const dds::IncomingOptions& opts);
  std::optional<dds::Rejection> handle(runtime::ControlLoop& loop,
                                       const dds::JointServoSample& sample, stream::StreamKind kind,
                                       const dds::IncomingOptions& opts, bool torque_on);
  void refuse(const std::string& console, std::uint64_t sequence, std::uint16_t code,
              const std::string& text);
  void drain(runtime::ControlLoop& loop);
  void publish(runtime::ControlLoop& loop, bool force);
  [[nodiscard]] std::string console_of(std::uint32_t stream) const;

  BridgeConfig config_;
  dds::Topic<dds::JointServoSample> servo_topic_;
  dds::Topic<dds::JointServoSample> interpolate_topic_;
  dds::Topic<dds::StreamStatusSample> status_topic_;
  dds::Reader<dds::JointServoSample> servo_reader_;
  dds::Reader<dds::JointServoSample> interpolate_reader_;
  dds::Writer<dds::StreamStatusSample> status_writer_;
  dds::WaitSet waitset_;
  bool wait_failed_ = false;
  dds::Sample<dds::StreamStatusSample> status_sample_;

  std::unique_ptr<stream::StreamGate> gate_;
  dds::StreamState state_;
  std::uint64_t wire_refused_ = 0;  // refused before the gate (malformed on the wire)
  std::uint64_t rt_refused_ = 0;    // accepted by the gate, refused at the tick
  std::deque<std::pair<std::uint32_t, std::string>> consoles_;  // stream number → console
  bool dirty_ = false;
  std::uint64_t refusals_logged_ = 0;
  std::uint64_t refusals_unlogged_ = 0;
  std::chrono::steady_clock::time_point last_publish_{};
  std::chrono::steady_clock::time_point last_refusal_log_{};
};

}  // namespace trocar::bridge
