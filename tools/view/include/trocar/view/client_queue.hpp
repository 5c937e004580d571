#pragma once
/// @file
/// The frames waiting for one WebSocket client, in two lanes: state frames (arm status, faults,
/// stream and trajectory status, the view's own link report) are never dropped; high-rate frames
/// (telemetry) are decimated for a client that cannot keep up, and every one skipped is counted.

#include <cstddef>
#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <string>

namespace trocar::view {

/// One message ready for a client: the client's subscription it answers, its timestamp [ns,
/// CLOCK_REALTIME] and its JSON payload, shared between the clients that subscribed to it.
struct Frame {
  std::uint32_t subscription = 0;
  std::uint64_t timestamp_ns = 0;
  std::shared_ptr<const std::string> payload;
};

/// What happened to one client's high-rate frames so far.
struct StreamCounters {
  std::uint64_t offered = 0;    ///< high-rate frames of its subscriptions
  std::uint64_t queued = 0;     ///< taken into the queue
  std::uint64_t decimated = 0;  ///< skipped by the decimation
  std::uint64_t dropped = 0;    ///< queued, then pushed out by newer ones (queue full)
};

/// The two lanes of one client. Not thread-safe (the server's I/O thread owns it).
///
/// Decimation: a client whose stream lane is full gets every second high-rate frame, then every
/// fourth, … (up to kMaxDecimation); adapt() halves it again once the lane stayed below a quarter
/// full and nothing was dropped for kRelaxAfterNs.
class ClientQueue {
 public:
  /// Time without drops before the decimation is halved.
  static constexpr std::int64_t kRelaxAfterNs = 250'000'000;

  /// @param stream_capacity high-rate frames held at most (≥ 1).
  explicit ClientQueue(std::size_t stream_capacity);

  /// Queues a state frame: always, never dropped.
  void push_state(Frame frame);
  /// Offers a high-rate frame: skipped by the decimation, or queued (pushing out the oldest one
  /// when the lane is full, which doubles the decimation). @return true if queued.
  bool offer_stream(Frame frame, std::int64_t now_ns);
  /// The next frame to send: state frames first, in order; then high-rate ones, in order.
  std::optional<Frame> pop();
  /// Relaxes the decimation (see the class comment). Call periodically.
  void adapt(std::int64_t now_ns);

  [[nodiscard]] std::uint32_t decimation() const noexcept { return decimation_; }
  [[nodiscard]] const StreamCounters& stream_counters() const noexcept { return counters_; }
  [[nodiscard]] std::size_t state_backlog() const noexcept { return state_.size(); }
  [[nodiscard]] std::size_t stream_backlog() const noexcept { return stream_.size(); }
  [[nodiscard]] std::uint64_t state_sent() const noexcept { return state_sent_; }

 private:
  std::size_t capacity_;
  std::deque<Frame> state_;
  std::deque<Frame> stream_;
  std::uint32_t decimation_ = 1;
  std::uint64_t phase_ = 0;  // high-rate frames offered since the decimation last changed
  std::int64_t last_drop_ns_ = 0;
  StreamCounters counters_;
  std::uint64_t state_sent_ = 0;
};

}  // namespace trocar::view
