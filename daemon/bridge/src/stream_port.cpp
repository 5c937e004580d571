#include "trocar/bridge/stream_port.hpp"

#include <spdlog/spdlog.h>
#include <time.h>

#include "trocar/base/clock.hpp"
#include "trocar/dds/qos.hpp"
#include "trocar/text/printable.hpp"

namespace trocar::bridge {
namespace {

using std::chrono::duration;
using Clock = std::chrono::steady_clock;

// Samples taken from one reader in one service cycle at most (a 1 kHz stream brings one or two;
// the reader's keep-last depth bounds what can wait).
constexpr std::size_t kMaxSamplesPerCycle = 256;
// Stream numbers remembered with their console (for the texts of late events).
constexpr std::size_t kRememberedStreams = 16;

std::int64_t now_ns(clockid_t clock) {
  timespec ts{};
  clock_gettime(clock, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

bool torque_on(safety::State s) noexcept {
  return s == safety::State::kEnabled || s == safety::State::kTracking;
}

}  // namespace

StreamPort::StreamPort(const dds::Participant& participant, const BridgeConfig& config)
    : config_(config),
      servo_topic_(participant),
      interpolate_topic_(participant, dds::kInterpolateTopic),
      status_topic_(participant),
      servo_reader_(
          participant, servo_topic_,
          dds::servo_qos(config.arm_id, std::chrono::duration_cast<std::chrono::nanoseconds>(
                                            duration<double>(config.dds.client_lease_s)))),
      interpolate_reader_(
          participant, interpolate_topic_,
          dds::servo_qos(config.arm_id, std::chrono::duration_cast<std::chrono::nanoseconds>(
                                            duration<double>(config.dds.client_lease_s)))),
      status_writer_(participant, status_topic_, dds::stream_status_qos(config.arm_id)),
      waitset_(participant) {
  waitset_.attach_data(servo_reader_.get(), 1);
  waitset_.attach_data(interpolate_reader_.get(), 2);
}

bool StreamPort::wait_samples(std::int64_t until_ns) noexcept {
  if (!gate_ || wait_failed_) return false;
  const std::int64_t left = until_ns - now_ns(CLOCK_MONOTONIC);
  if (left <= 0) return false;
  try {
    for (const dds_attach_t token : waitset_.wait(std::chrono::nanoseconds(left))) {
      if (token == 1 || token == 2 || token == 3) return true;
    }
  } catch (const std::exception& e) {
    wait_failed_ = true;
    spdlog::error(
        "DDS: waiting for stream samples failed ({}); they are taken every service "
        "cycle from now on",
        e.what());
  }
  return false;
}

void StreamPort::take_samples(runtime::ControlLoop& loop, const dds::IncomingOptions& opts) {
  if (!gate_) return;
  drain(loop);
  dds::IncomingOptions o = opts;
  o.now_monotonic_ns = now_ns(CLOCK_MONOTONIC);
  take(loop, servo_reader_, stream::StreamKind::kServo, o);
  take(loop, interpolate_reader_, stream::StreamKind::kInterpolate, o);
}

void StreamPort::on_start(runtime::ControlLoop& loop) {
  gate_ = std::make_unique<stream::StreamGate>(loop.config().stream, loop.config().trajectory,
                                               loop.config().period_s);
  state_.interpolate_delay_ns = std::llround(loop.config().stream.interpolate_delay_s * 1e9);
  publish(loop, true);
}

std::string StreamPort::console_of(std::uint32_t stream) const {
  for (const auto& [s, console] : consoles_) {
    if (s == stream) return console;
  }
  return {};
}

void StreamPort::refuse(const std::string& console, std::uint64_t sequence, std::uint16_t code,
                        const std::string& text) {
  state_.last_console = console;
  state_.last_sequence = sequence;
  state_.reason_code = code;
  state_.reason_text = text;
  dirty_ = true;
  // One line per refusal up to a few, then one per second with the count: a misbehaving console
  // at 1 kHz must not flood the journal (every refusal is counted in StreamStatus).
  const auto now = Clock::now();
  if (refusals_logged_ < 10 || now - last_refusal_log_ >= std::chrono::seconds(1)) {
    spdlog::warn("stream: sample {} of console {} refused: {}{}", sequence, text::quoted(console),
                 text::printable(text),
                 refusals_unlogged_ > 0
                     ? " (and " + std::to_string(refusals_unlogged_) + " more since the last line)"
                     : std::string());
    ++refusals_logged_;
    refusals_unlogged_ = 0;
    last_refusal_log_ = now;
  } else {
    ++refusals_unlogged_;
  }
}

std::optional<dds::Rejection> StreamPort::handle(runtime::ControlLoop& loop,
                                                 const dds::JointServoSample& sample,
                                                 stream::StreamKind kind,
                                                 const dds::IncomingOptions& opts, bool on) {
  auto r = dds::from_sample(sample, kind, opts);
  if (!r) {
    ++wire_refused_;
    std::string console(sample.console_id, strnlen(sample.console_id, sizeof sample.console_id));
    if (console.size() >= sizeof sample.console_id) console = "?";
    refuse(console, sample.sequence_number, r.rejection().code, r.rejection().text);
    return r.rejection();
  }
  stream::StreamSample s;
  const stream::Verdict v = gate_->check(r.value(), on, s);
  if (!v.ok()) {
    refuse(r.value().console_id, r.value().sequence, v.code, v.text);
    return dds::Rejection{v.code, v.text};
  }
  if (consoles_.empty() || consoles_.back().first != s.stream) {
    if (consoles_.size() >= kRememberedStreams) consoles_.pop_front();
    consoles_.emplace_back(s.stream, r.value().console_id);
    dirty_ = true;  // a new owner (or a new stream of it)
  }
  if (!loop.push_stream(s)) {
    gate_->unaccept();
    dds::Rejection q{stream::reason_code(stream::StreamReason::kQueueFull),
                     "queue_full: the control loop has " +
                         std::to_string(loop.config().stream.ring) +
                         " samples waiting (the service thread is late); this one is dropped"};
    refuse(r.value().console_id, s.sequence, q.code, q.text);
    return q;
  }
  return std::nullopt;
}

void StreamPort::take(runtime::ControlLoop& loop, dds::Reader<dds::JointServoSample>& reader,
                      stream::StreamKind kind, const dds::IncomingOptions& opts) {
  const bool on = torque_on(loop.status().state);
  const dds_return_t n =
      reader.take([&](const dds::JointServoSample& sample,
                      const dds_sample_info_t&) { (void)handle(loop, sample, kind, opts, on); },
                  kMaxSamplesPerCycle);
  if (n < 0)
    spdlog::warn("DDS: taking {} samples failed: {}", stream::to_string(kind),
                 dds::retcode_text(n));
}

std::optional<dds::Rejection> StreamPort::offer(runtime::ControlLoop& loop,
                                                const dds::JointServoSample& sample,
                                                stream::StreamKind kind,
                                                const dds::IncomingOptions& opts) {
  if (!gate_) {
    return dds::Rejection{stream::reason_code(stream::StreamReason::kNotEnabled),
                          "not_enabled: the daemon has not started its loop yet"};
  }
  dds::IncomingOptions o = opts;
  if (o.now_monotonic_ns == 0) o.now_monotonic_ns = now_ns(CLOCK_MONOTONIC);
  return handle(loop, sample, kind, o, torque_on(loop.status().state));
}

void StreamPort::refuse_unmapped(const std::string& console, std::uint64_t sequence,
                                 const dds::Rejection& rejection) {
  ++wire_refused_;
  refuse(console, sequence, rejection.code, rejection.text);
}

void StreamPort::wake_on(dds_entity_t reader) { waitset_.attach_data(reader, 3); }

void StreamPort::drain(runtime::ControlLoop& loop) {
  stream::StreamEvent e;
  while (loop.poll_stream_event(e)) {
    const std::string console = console_of(e.stream);
    switch (e.kind) {
      case stream::StreamEvent::Kind::kStarted:
        ++state_.started;
        spdlog::info("stream: {} stream {} of console {} started at sample {}",
                     stream::to_string(e.stream_kind), e.stream, text::quoted(console), e.sequence);
        break;
      case stream::StreamEvent::Kind::kRefused: {
        ++rt_refused_;
        std::string text = std::string(stream::to_string(e.reason)) + ": ";
        if (e.reason == stream::StreamReason::kCapture && e.joint >= 0 &&
            static_cast<std::size_t>(e.joint) < loop.joint_names().size()) {
          text += "position (" +
                  text::quoted(loop.joint_names()[static_cast<std::size_t>(e.joint)]) +
                  "): the stream's first sample is " + base::format_value(e.value) +
                  " from the arm's set point, more than the capture tolerance " +
                  base::format_value(e.limit) + "; start the stream at the set point";
        } else if (e.reason == stream::StreamReason::kVelocityCapture && e.joint >= 0 &&
                   static_cast<std::size_t>(e.joint) < loop.joint_names().size()) {
          text += "velocity (" +
                  text::quoted(loop.joint_names()[static_cast<std::size_t>(e.joint)]) +
                  "): the stream's first sample's velocity is " + base::format_value(e.value) +
                  " from the set point's, more than one tick at max_acceleration (" +
                  base::format_value(e.limit) +
                  "); start the stream with the arm and the hand "
                  "at rest, or give the set point's velocity";
        } else if (e.reason == stream::StreamReason::kNotEnabled) {
          text += "the arm's torque is off; enable it before streaming";
        } else {
          text += "stream " + std::to_string(e.stream) + " has already ended; start a new one";
        }
        refuse(console, e.sequence, stream::reason_code(e.reason), text);
        // The stream never started: its console no longer owns it.
        if (e.reason != stream::StreamReason::kStreamEnded) gate_->ended(e.stream);
        break;
      }
      case stream::StreamEvent::Kind::kEnded:
        ++state_.ended;
        if (e.reason == stream::StreamReason::kDeadline) {
          ++state_.deadline_holds;
          state_.last_hold_delay_ns = e.time_ns - e.last_received_ns;
        }
        gate_->ended(e.stream);
        state_.last_console = console;
        state_.last_sequence = e.sequence;
        state_.reason_code = stream::reason_code(e.reason);
        state_.reason_text = std::string(stream::to_string(e.reason)) + ": stream " +
                             std::to_string(e.stream) + " of console " + text::quoted(console) +
                             " ended after sample " + std::to_string(e.sequence);
        dirty_ = true;
        spdlog::info("stream: {}", text::printable(state_.reason_text));
        break;
    }
  }
}

void StreamPort::poll(runtime::ControlLoop& loop, const dds::IncomingOptions& opts) {
  if (!gate_) return;
  // Events first (in take_samples()): an ended stream releases its owner before the next samples
  // are judged.
  take_samples(loop, opts);
  publish(loop, false);
}

void StreamPort::publish(runtime::ControlLoop& loop, bool force) {
  if (!gate_) return;
  const runtime::StatusSnapshot& s = loop.status();
  const stream::GateCounters& g = gate_->counters();
  const bool active_changed = s.streaming != state_.active || s.stream_kind != state_.kind;
  const bool owner_changed = gate_->owner() != state_.owner;
  state_.active = s.streaming;
  state_.kind = s.stream_kind;
  state_.owner = gate_->owner();
  state_.applied_sequence = s.stream_sequence;
  state_.received = g.received + wire_refused_;
  state_.accepted = g.accepted - std::min(g.accepted, rt_refused_);
  state_.refused = g.refused + wire_refused_ + rt_refused_;
  state_.skipped = g.skipped;
  const auto now = Clock::now();
  const bool due = now - last_publish_ >= duration<double>(config_.dds.status_period_s);
  if (!(force || dirty_ || active_changed || owner_changed || due)) return;
  state_.stamp_realtime_ns = now_ns(CLOCK_REALTIME);
  dds::to_sample(config_.arm_id, state_, *status_sample_);
  const dds_return_t rc = status_writer_.write(*status_sample_);
  if (rc < 0) spdlog::warn("DDS: StreamStatus not written: {}", dds::retcode_text(rc));
  last_publish_ = now;
  dirty_ = false;
}

}  // namespace trocar::bridge
