#pragma once
/// @file
/// Replies that wait until they can reach their requester.
///
/// CommandReply and TrajectoryStatus are volatile: a reply written before the daemon's writer has
/// matched the requester's reader reaches nobody. Discovery is asymmetric, so a client whose
/// writer has matched the daemon (and whose request the daemon has taken) may still be unknown to
/// the daemon's reply writer. The gate holds such a reply, in order with every later reply to the
/// same participant, until the writer has matched a reader of that participant; Cyclone then
/// delivers everything written after the match. A requester that never shows a reply reader (a
/// fire-and-forget client) gets its replies written after max_wait, counted as unmatched.
///
/// The daemon's reply writers are keep-last (qos.hpp, kReplyWriterDepth): a reader that stops
/// acknowledging can then never throttle them. But keep-last also discards the oldest sample when
/// a new one arrives, acknowledged or not, so a burst of more replies than the depth, written
/// before the readers acknowledged, loses any whose datagram was dropped (it can no longer be
/// retransmitted). The gate therefore writes at most `window` replies beyond the point where every
/// reader was last seen to have acknowledged everything: any unacknowledged sample is among the
/// last `window` written, and window <= depth keeps it in the history until it is acknowledged.
/// A reader that acknowledges nothing for ack_max_wait (a stopped process, a full history) must
/// not hold every client's replies: the gate then writes without the window until all is
/// acknowledged again, and counts each reply so written (it may be lost to that reader).
///
/// Non-RT: runs on the service thread only.

#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdint>
#include <deque>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <utility>

#include "trocar/base/clock.hpp"
#include "trocar/dds/convert.hpp"
#include "trocar/dds/endpoint.hpp"
#include "trocar/dds/matching.hpp"
#include "trocar/text/printable.hpp"

namespace trocar::bridge {

/// What a gate did, since construction.
struct ReplyGateCounters {
  std::uint64_t written = 0;    ///< replies written while their requester's reader was matched
  std::uint64_t deferred = 0;   ///< replies that had to wait for discovery or acknowledgement
  std::uint64_t unmatched = 0;  ///< written after max_wait without a matched reader
  /// Written while a reader had acknowledged nothing for ack_max_wait (or past kMaxPending): may
  /// be lost to that reader.
  std::uint64_t unacknowledged = 0;
  std::uint64_t failed = 0;  ///< writes Cyclone refused (logged)
};

/// Timing of a gate.
struct ReplyGateOptions {
  /// Longest a reply waits for a reader of its requester to be matched.
  std::chrono::nanoseconds max_wait = std::chrono::seconds(5);
  /// Replies written at most beyond the last point where all was acknowledged (<= the writer's
  /// keep-last depth).
  std::uint32_t window = 64;
  /// Longest the gate waits for acknowledgements before it writes without the window.
  std::chrono::nanoseconds ack_max_wait = std::chrono::seconds(1);
};

/// Gate of one reply writer (sample type S: CommandReplySample or TrajectoryStatusSample).
template <class S>
class ReplyGate {
 public:
  /// @param what the topic's name for the log ("CommandReply").
  ReplyGate(std::string arm_id, dds::Writer<S>& writer, const ReplyGateOptions& options,
            const char* what)
      : arm_id_(std::move(arm_id)),
        writer_(writer),
        matched_(writer.get()),
        max_wait_ns_(options.max_wait.count()),
        window_(options.window),
        ack_max_wait_ns_(options.ack_max_wait.count()),
        what_(what) {}

  /// Queues `reply` behind every reply not yet written; flush() writes it. `requester` nullopt:
  /// unknown (the writer already left): it waits for no reader. `max_wait_ns` >= 0: waits at most
  /// this long for the requester's reader instead of the gate's max_wait (a ROS 2 client, which
  /// rarely reads the native replies, must not hold its replies for long).
  void send(const dds::Reply& reply, const std::optional<dds::ParticipantKey>& requester,
            std::int64_t now_ns, std::int64_t max_wait_ns = -1) {
    if (pending_.size() >= kMaxPending) {
      // Bounded: the oldest waiting reply goes out now, whoever has acknowledged.
      write(pending_.front(), pending_.front().requester.has_value(), true);
      pending_.pop_front();
    }
    pending_.push_back(Pending{reply, requester,
                               now_ns + (max_wait_ns >= 0 ? max_wait_ns : max_wait_ns_), flushes_});
  }

  /// Writes, in order, every waiting reply whose requester is matched (or whose wait for it ran
  /// out) while the acknowledgement window allows. A reply that waits for discovery holds back the
  /// later replies to the same requester only; a closed window holds back every reply.
  void flush(std::int64_t now_ns) { flush(now_ns, false); }

  /// Writes everything still waiting, giving discovery and acknowledgements up to `max_wait`
  /// (blocks: for the daemon's stop only).
  void finish(std::chrono::nanoseconds max_wait) {
    const std::int64_t end = base::monotonic_ns() + max_wait.count();
    while (!pending_.empty() && base::monotonic_ns() < end) {
      flush(base::monotonic_ns(), false);
      if (!pending_.empty()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    flush(base::monotonic_ns(), true);
  }

  [[nodiscard]] const ReplyGateCounters& counters() const noexcept { return counters_; }
  [[nodiscard]] std::size_t waiting() const noexcept { return pending_.size(); }

  /// Replies held at most (beyond it the oldest is written at once).
  static constexpr std::size_t kMaxPending = 8192;

 private:
  struct Pending {
    dds::Reply reply;
    std::optional<dds::ParticipantKey> requester;
    std::int64_t deadline_ns = 0;
    std::uint64_t flush_seq = 0;  // flushes before it was sent
  };

  void flush(std::int64_t now_ns, bool force) {
    ++flushes_;
    if (pending_.empty()) return;
    matched_.refresh();
    std::set<dds::ParticipantKey> held;
    for (auto it = pending_.begin(); it != pending_.end();) {
      const bool blocked = it->requester && held.count(*it->requester) != 0;
      const bool ready = !it->requester || (!blocked && matched_.contains(*it->requester));
      const bool expired = force || now_ns >= it->deadline_ns;
      if (!ready && (blocked || !expired)) {
        held.insert(*it->requester);
        ++it;
        continue;
      }
      if (!force && !window_open(now_ns)) return;
      write(*it, !ready, force && in_flight_ >= window_);
      it = pending_.erase(it);
    }
  }

  /// Whether one more reply may be written now.
  bool window_open(std::int64_t now_ns) {
    if (in_flight_ < window_) return true;
    if (writer_.acknowledged()) {
      in_flight_ = 0;
      full_since_ns_ = 0;
      if (unacknowledged_) {
        unacknowledged_ = false;
        spdlog::info("DDS: {}: every reader has acknowledged again", what_);
      }
      return true;
    }
    if (unacknowledged_) return true;
    if (full_since_ns_ == 0) full_since_ns_ = now_ns;
    if (now_ns - full_since_ns_ < ack_max_wait_ns_) return false;
    unacknowledged_ = true;
    spdlog::warn(
        "DDS: {}: a matched reader has acknowledged nothing for {} ms; replies are written "
        "without waiting for it until it does (each counted: it may miss them)",
        what_, ack_max_wait_ns_ / 1'000'000);
    return true;
  }

  void write(const Pending& p, bool unmatched, bool unacknowledged) {
    if (flushes_ > p.flush_seq + 1) ++counters_.deferred;
    if (unmatched) {
      ++counters_.unmatched;
      spdlog::warn(
          "DDS: {} {} written without a matched reader of its requester (none after {} ms)", what_,
          text::quoted(p.reply.id), max_wait_ns_ / 1'000'000);
    }
    const bool unacked = unacknowledged || unacknowledged_;
    if (unacked) ++counters_.unacknowledged;
    ++in_flight_;
    try {
      dds::to_sample(arm_id_, p.reply, *sample_);
      const dds_return_t rc = writer_.write(*sample_);
      if (rc < 0) {
        ++counters_.failed;
        spdlog::warn("DDS: {} {} not sent: {}", what_, text::quoted(p.reply.id),
                     dds::retcode_text(rc));
        return;
      }
      if (!unmatched && !unacked) ++counters_.written;
    } catch (const std::exception& e) {
      ++counters_.failed;
      spdlog::error("DDS: {} {} not sent: {}", what_, text::quoted(p.reply.id),
                    text::quoted(e.what()));
    }
  }

  std::string arm_id_;
  dds::Writer<S>& writer_;
  dds::MatchedParticipants matched_;
  std::int64_t max_wait_ns_;
  std::uint32_t window_;
  std::int64_t ack_max_wait_ns_;
  const char* what_;
  dds::Sample<S> sample_;
  std::deque<Pending> pending_;
  std::uint32_t in_flight_ = 0;     // replies written since all was last acknowledged
  std::int64_t full_since_ns_ = 0;  // when the window was first found full (0: it is not)
  bool unacknowledged_ = false;     // writing without the window until all is acknowledged
  std::uint64_t flushes_ = 0;
  ReplyGateCounters counters_;
};

}  // namespace trocar::bridge
