#include "trocar/testing/loop_faults.hpp"

#include <time.h>

#include <limits>

#include "trocar/testing/control_access.hpp"

namespace trocar::testing {

using control::test_access::ControllerAccess;
using control::test_access::DrnnAccess;

namespace {

void sleep_ms(std::int64_t ms) noexcept {
  timespec pause{};
  pause.tv_sec = static_cast<time_t>(ms / 1000);
  pause.tv_nsec = static_cast<long>((ms % 1000) * 1'000'000);
  clock_nanosleep(CLOCK_MONOTONIC, 0, &pause, nullptr);
}

}  // namespace

void LoopFaults::on_tick(control::Controller& controller) noexcept {
  ++ticks_;
  // One relaxed load each when nothing is armed.
  const std::int64_t stall = stall_ms_.exchange(0, std::memory_order_relaxed);
  if (stall > 0) sleep_ms(stall);
  const std::uint64_t at = stall_at_tick_.load(std::memory_order_acquire);
  if (at > 0 && ticks_ >= at) {
    stall_at_tick_.store(0, std::memory_order_relaxed);
    sleep_ms(stall_at_ms_.load(std::memory_order_relaxed));
  }
  if (nn_nan_joint_.load(std::memory_order_relaxed) >= 0) {
    const int j = nn_nan_joint_.exchange(-1, std::memory_order_acquire);
    if (j >= 0 && j < controller.joint_count()) {
      DrnnAccess::state(controller.network(j)).w3[0] = std::numeric_limits<double>::quiet_NaN();
    }
  }
  if (poison_joint_.load(std::memory_order_relaxed) >= 0) {
    const int j = poison_joint_.exchange(-1, std::memory_order_acquire);
    if (poisoned_joint_ >= 0) ControllerAccess::poison_training(controller, poisoned_joint_, 1.0);
    poisoned_joint_ = j;
    poison_left_ = poison_cycles_.load(std::memory_order_relaxed);
    ControllerAccess::poison_training(controller, j, poison_gain_.load(std::memory_order_relaxed));
  }
  if (poisoned_joint_ >= 0) {
    if (poison_left_ == 0) {
      ControllerAccess::poison_training(controller, poisoned_joint_, 1.0);
      poisoned_joint_ = -1;
    } else {
      --poison_left_;
    }
  }
}

}  // namespace trocar::testing
