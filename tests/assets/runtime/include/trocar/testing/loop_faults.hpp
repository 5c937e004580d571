#pragma once
/// @file
/// The fault injector of the fault matrix, the soak and the watchdog test: faults armed from any
/// thread, taken by the control loop's RT thread at its next tick (runtime::FaultInjector).

#include <atomic>
#include <cstdint>

#include "trocar/runtime/fault_injector.hpp"

namespace trocar::testing {

class LoopFaults final : public runtime::FaultInjector {
 public:
  /// The RT thread sleeps `ms` once, at its next tick (a stalled loop). Any thread.
  void stall_once(std::int64_t ms) noexcept { stall_ms_.store(ms, std::memory_order_relaxed); }
  /// The RT thread sleeps `ms` once, at the first tick whose count is >= `tick`. Any thread.
  void stall_at_tick(std::uint64_t tick, std::int64_t ms) noexcept {
    stall_at_ms_.store(ms, std::memory_order_relaxed);
    stall_at_tick_.store(tick, std::memory_order_release);
  }
  /// At its next tick the RT thread sets one output weight ω(3) of `joint`'s network to NaN, so a
  /// non-finite value reaches the network output (eq 25) and the network's guard must catch it.
  void nn_output_nan(int joint) noexcept { nn_nan_joint_.store(joint, std::memory_order_release); }
  /// For `cycles` ticks from the next one, `joint`'s network learns from ε·`gain`; then normally.
  void poison_training(int joint, double gain, std::uint32_t cycles) noexcept {
    poison_gain_.store(gain, std::memory_order_relaxed);
    poison_cycles_.store(cycles, std::memory_order_relaxed);
    poison_joint_.store(joint, std::memory_order_release);  // last: publishes gain and cycles
  }

  void on_tick(control::Controller& controller) noexcept override;

 private:
  std::atomic<std::int64_t> stall_ms_{0};
  std::atomic<std::uint64_t> stall_at_tick_{0};
  std::atomic<std::int64_t> stall_at_ms_{0};
  std::atomic<int> nn_nan_joint_{-1};
  std::atomic<int> poison_joint_{-1};
  std::atomic<double> poison_gain_{1.0};
  std::atomic<std::uint32_t> poison_cycles_{0};
  // RT-thread only.
  std::uint64_t ticks_ = 0;
  int poisoned_joint_ = -1;
  std::uint32_t poison_left_ = 0;
};

}  // namespace trocar::testing
