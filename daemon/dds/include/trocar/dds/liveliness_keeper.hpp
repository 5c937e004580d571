#pragma once
/// @file
/// A client's liveliness, asserted four times per lease.
///
/// With automatic liveliness Cyclone asserts a participant's liveliness at 80 % of the shortest
/// lease its writers offer, so a client whose process is kept off the CPU for more than a fifth
/// of its lease (50 ms of a 0.25 s lease on a loaded machine) is declared lost by the daemon while
/// it is alive. A thread of its own that asserts every quarter lease leaves three quarters of the
/// lease as slack, and a process that really died is still noticed within one lease.
///
/// Non-RT (a client's own thread).

#include <dds/dds.h>

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>

namespace trocar::dds {

class LivelinessKeeper {
 public:
  /// Starts asserting `participant`'s liveliness every lease / 4.
  LivelinessKeeper(dds_entity_t participant, std::chrono::nanoseconds lease);
  /// Stops the thread (joins it).
  ~LivelinessKeeper();
  LivelinessKeeper(const LivelinessKeeper&) = delete;
  LivelinessKeeper& operator=(const LivelinessKeeper&) = delete;

  /// Assertions made so far.
  [[nodiscard]] std::uint64_t asserted();

 private:
  void run();

  dds_entity_t participant_;
  std::chrono::nanoseconds interval_;
  std::mutex mutex_;
  std::condition_variable wake_;
  bool stop_ = false;
  std::uint64_t asserted_ = 0;
  std::thread thread_;
};

}  // namespace trocar::dds
