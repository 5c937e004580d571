#pragma once
// An in-memory CAN bus for tests: every frame sent on one endpoint is queued on all the others.
// send()/receive() are allocation-free (fixed rings); wait_readable() runs the hub's pump (the
// emulated drives) so that blocking lifecycle code (SDO, boot) works single-threaded.

#include <array>
#include <chrono>
#include <cstddef>
#include <functional>
#include <memory>
#include <vector>

#include "trocar/canopen/transport.hpp"

namespace trocar::canopen::testing {

class LoopbackEndpoint;

struct LoopbackHub {
  std::vector<LoopbackEndpoint*> endpoints;
  std::function<void()> pump;  ///< called by wait_readable() of an empty endpoint.
};

class LoopbackEndpoint final : public Transport {
 public:
  static constexpr std::size_t kCapacity = 1024;
  explicit LoopbackEndpoint(std::shared_ptr<LoopbackHub> hub) : hub_(std::move(hub)) {
    hub_->endpoints.push_back(this);
  }
  ~LoopbackEndpoint() override {
    auto& e = hub_->endpoints;
    for (std::size_t i = 0; i < e.size(); ++i) {
      if (e[i] == this) {
        e.erase(e.begin() + static_cast<std::ptrdiff_t>(i));
        break;
      }
    }
  }
  IoStatus send(const Frame& frame) noexcept override {
    if (fail_sends_) return IoStatus::kQueueFull;
    for (LoopbackEndpoint* e : hub_->endpoints) {
      if (e != this) e->push(frame);
    }
    if (receive_own_) {  // like CAN_RAW_RECV_OWN_MSGS: the echo carries MSG_CONFIRM.
      Frame echo = frame;
      echo.own = true;
      push(echo);
    }
    ++sent_;
    return IoStatus::kOk;
  }
  IoStatus receive(Frame& frame) noexcept override {
    if (head_ == tail_) return IoStatus::kEmpty;
    frame = ring_[head_ % kCapacity];
    ++head_;
    return frame.error ? IoStatus::kErrorFrame : IoStatus::kOk;
  }
  bool wait_readable(std::chrono::microseconds) override {
    if (head_ == tail_ && hub_->pump) hub_->pump();
    return head_ != tail_;
  }
  void push(const Frame& frame) noexcept {
    if (tail_ - head_ == kCapacity) {
      ++dropped_;
      return;
    }
    ring_[tail_ % kCapacity] = frame;
    ++tail_;
  }
  [[nodiscard]] std::size_t pending() const noexcept { return tail_ - head_; }
  [[nodiscard]] std::size_t sent() const noexcept { return sent_; }
  void set_fail_sends(bool fail) noexcept { fail_sends_ = fail; }
  /// Echo every frame sent back to this endpoint, marked own (SocketCAN's receive_own option).
  void set_receive_own(bool on) noexcept { receive_own_ = on; }

 private:
  std::shared_ptr<LoopbackHub> hub_;
  std::array<Frame, kCapacity> ring_{};
  std::size_t head_ = 0;
  std::size_t tail_ = 0;
  std::size_t sent_ = 0;
  std::size_t dropped_ = 0;
  bool fail_sends_ = false;
  bool receive_own_ = false;
};

}  // namespace trocar::canopen::testing
