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
/// Non-RT: runs on the service thread only.

#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdint>
#include <deque>
#include <optional>
#include <set>
#include <string>
#include <utility>

#include "trocar/dds/convert.hpp"
#include "trocar/dds/endpoint.hpp"
#include "trocar/dds/matching.hpp"
#include "trocar/text/printable.hpp"

namespace trocar::bridge {

/// What a gate did, since construction.
struct ReplyGateCounters {
  std::uint64_t written = 0;    ///< replies written while their requester's reader was matched
  std::uint64_t deferred = 0;   ///< replies that had to wait for discovery (then written)
  std::uint64_t unmatched = 0;  ///< written after max_wait without a matched reader
  std::uint64_t failed = 0;     ///< writes Cyclone refused (logged)
};

/// Gate of one reply writer (sample type S: CommandReplySample or TrajectoryStatusSample).
template <class S>
class ReplyGate {
 public:
  /// @param what the topic's name for the log ("CommandReply").
  ReplyGate(std::string arm_id, dds::Writer<S>& writer, std::chrono::nanoseconds max_wait,
            const char* what)
      : arm_id_(std::move(arm_id)),
        writer_(writer),
        matched_(writer.get()),
        max_wait_ns_(max_wait.count()),
        what_(what) {}

  /// Writes `reply` now if its requester's reader is matched and nothing of that requester is
  /// waiting; else queues it. `requester` nullopt: unknown (the writer already left): written now.
  void send(const dds::Reply& reply, const std::optional<dds::ParticipantKey>& requester,
            std::int64_t now_ns) {
    if (requester && (!pending_.empty() || !reachable(*requester))) {
      if (pending_.size() >= kMaxPending) {
        // Bounded: the oldest waiting reply goes out now, counted as unmatched.
        write(pending_.front().reply, true);
        pending_.pop_front();
      }
      pending_.push_back(Pending{reply, *requester, now_ns + max_wait_ns_});
      return;
    }
    write(reply, false);
  }

  /// Writes, in order, every waiting reply whose requester is now matched or whose wait ran out.
  /// A reply that still waits holds back the later replies to the same requester only.
  void flush(std::int64_t now_ns) {
    if (pending_.empty()) return;
    matched_.refresh();
    std::set<dds::ParticipantKey> held;
    for (auto it = pending_.begin(); it != pending_.end();) {
      const bool ready = held.count(it->requester) == 0 && matched_.contains(it->requester);
      const bool expired = now_ns >= it->deadline_ns;
      if (ready || (expired && held.count(it->requester) == 0)) {
        ++counters_.deferred;
        write(it->reply, !ready);
        it = pending_.erase(it);
      } else {
        held.insert(it->requester);
        ++it;
      }
    }
  }

  [[nodiscard]] const ReplyGateCounters& counters() const noexcept { return counters_; }
  [[nodiscard]] std::size_t waiting() const noexcept { return pending_.size(); }

  /// Replies held at most (beyond it the oldest is written unmatched).
  static constexpr std::size_t kMaxPending = 4096;

 private:
  struct Pending {
    dds::Reply reply;
    dds::ParticipantKey requester;
    std::int64_t deadline_ns = 0;
  };

  bool reachable(const dds::ParticipantKey& requester) {
    matched_.refresh();
    return matched_.contains(requester);
  }

  void write(const dds::Reply& reply, bool unmatched) {
    if (unmatched) {
      ++counters_.unmatched;
      spdlog::warn(
          "DDS: {} {} written without a matched reader of its requester (none after {} ms)", what_,
          text::quoted(reply.id), max_wait_ns_ / 1'000'000);
    }
    try {
      dds::to_sample(arm_id_, reply, *sample_);
      const dds_return_t rc = writer_.write(*sample_);
      if (rc < 0) {
        ++counters_.failed;
        spdlog::warn("DDS: {} {} not sent: {}", what_, text::quoted(reply.id),
                     dds::retcode_text(rc));
        return;
      }
      if (!unmatched) ++counters_.written;
    } catch (const std::exception& e) {
      ++counters_.failed;
      spdlog::error("DDS: {} {} not sent: {}", what_, text::quoted(reply.id),
                    text::quoted(e.what()));
    }
  }

  std::string arm_id_;
  dds::Writer<S>& writer_;
  dds::MatchedParticipants matched_;
  std::int64_t max_wait_ns_;
  const char* what_;
  dds::Sample<S> sample_;
  std::deque<Pending> pending_;
  ReplyGateCounters counters_;
};

}  // namespace trocar::bridge
