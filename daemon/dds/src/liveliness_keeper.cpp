#include "trocar/dds/liveliness_keeper.hpp"

#include <algorithm>

namespace trocar::dds {

LivelinessKeeper::LivelinessKeeper(dds_entity_t participant, std::chrono::nanoseconds lease)
    : participant_(participant),
      interval_(std::max<std::chrono::nanoseconds>(lease / 4, std::chrono::milliseconds(1))),
      thread_([this] { run(); }) {}

LivelinessKeeper::~LivelinessKeeper() {
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  thread_.join();
}

std::uint64_t LivelinessKeeper::asserted() {
  const std::lock_guard<std::mutex> lock(mutex_);
  return asserted_;
}

void LivelinessKeeper::run() {
  std::unique_lock<std::mutex> lock(mutex_);
  while (!stop_) {
    // A participant's assertion is a PMD message: any message from the participant renews the
    // leases of its automatic writers at every reader.
    if (dds_assert_liveliness(participant_) == DDS_RETCODE_OK) ++asserted_;
    wake_.wait_for(lock, interval_, [this] { return stop_; });
  }
}

}  // namespace trocar::dds
