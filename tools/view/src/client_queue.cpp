#include "trocar/view/client_queue.hpp"

#include <algorithm>
#include <utility>

#include "trocar/view/view_config.hpp"

namespace trocar::view {

ClientQueue::ClientQueue(std::size_t stream_capacity)
    : capacity_(std::max<std::size_t>(stream_capacity, 1)) {}

void ClientQueue::push_state(Frame frame) { state_.push_back(std::move(frame)); }

bool ClientQueue::offer_stream(Frame frame, std::int64_t now_ns) {
  ++counters_.offered;
  if (phase_++ % decimation_ != 0) {
    ++counters_.decimated;
    return false;
  }
  if (stream_.size() >= capacity_) {
    stream_.pop_front();
    ++counters_.dropped;
    last_drop_ns_ = now_ns;
    if (decimation_ < kMaxDecimation) {
      decimation_ *= 2;
      phase_ = 1;  // this frame is the first of the new decimation
    }
  }
  stream_.push_back(std::move(frame));
  ++counters_.queued;
  return true;
}

std::optional<Frame> ClientQueue::pop() {
  if (!state_.empty()) {
    Frame f = std::move(state_.front());
    state_.pop_front();
    ++state_sent_;
    return f;
  }
  if (!stream_.empty()) {
    Frame f = std::move(stream_.front());
    stream_.pop_front();
    return f;
  }
  return std::nullopt;
}

void ClientQueue::adapt(std::int64_t now_ns) {
  if (decimation_ > 1 && stream_.size() < capacity_ / 4 + 1 &&
      now_ns - last_drop_ns_ >= kRelaxAfterNs) {
    decimation_ /= 2;
    phase_ = 0;
    last_drop_ns_ = now_ns;  // one halving per kRelaxAfterNs
  }
}

}  // namespace trocar::view
