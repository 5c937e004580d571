#pragma once
/// @file
/// Latest-value handoff between one writer thread and one reader thread.
///
/// - TripleBuffer<T>: wait-free on both sides. The writer fills back() and publish()es it; the
///   reader refresh()es and reads front(). Neither side ever waits, the reader always sees a
///   complete value, and values the reader did not pick up in time are overwritten (latest wins).
///   T is constructed three times up front (e.g. a std::vector sized once), so nothing allocates
///   later as long as the caller writes into back() in place.
/// - TryLockBox<T>: a single slot behind a try-lock for trivially copyable T. Both sides only ever
///   try; the caller decides to skip (RT side) or retry later (non-RT side).

#include <atomic>
#include <cstdint>
#include <type_traits>
#include <utility>

namespace trocar::rt {

/// Wait-free triple buffer (one writer thread, one reader thread).
template <class T>
class TripleBuffer {
 public:
  /// Copies `initial` into all three buffers (non-RT: the only place T is constructed).
  explicit TripleBuffer(const T& initial = T{}) : buffers_{initial, initial, initial} {}
  TripleBuffer(const TripleBuffer&) = delete;
  TripleBuffer& operator=(const TripleBuffer&) = delete;

  /// The writer's private buffer; fill it in place, then publish(). Writer only. RT-safe.
  [[nodiscard]] T& back() noexcept { return buffers_[back_]; }

  /// Makes back() the latest value and hands the writer a free buffer. Note: the new back() holds
  /// an older value, not a copy of what was just published. Writer only. RT-safe, wait-free.
  void publish() noexcept {
    const std::uint8_t previous =
        middle_.exchange(static_cast<std::uint8_t>(back_ | kFresh), std::memory_order_acq_rel);
    back_ = static_cast<std::uint8_t>(previous & kIndexMask);
  }

  /// Convenience: copies `value` into back() and publishes. Allocation-free when T's copy
  /// assignment is (e.g. equal-sized vectors). Writer only. RT-safe.
  void write(const T& value) noexcept(std::is_nothrow_copy_assignable_v<T>) {
    back() = value;
    publish();
  }

  /// Takes the latest published value into front() if there is a new one. Reader only.
  /// @return true if front() changed. RT-safe, wait-free.
  bool refresh() noexcept {
    if ((middle_.load(std::memory_order_relaxed) & kFresh) == 0) return false;
    const std::uint8_t previous = middle_.exchange(front_, std::memory_order_acq_rel);
    front_ = static_cast<std::uint8_t>(previous & kIndexMask);
    return true;
  }

  /// The reader's current value (the initial value until the first refresh() after a publish()).
  /// Reader only. RT-safe.
  [[nodiscard]] const T& front() const noexcept { return buffers_[front_]; }

 private:
  static constexpr std::uint8_t kIndexMask = 0x3;
  static constexpr std::uint8_t kFresh = 0x4;  // set in middle_ when the writer published since

  T buffers_[3];
  std::uint8_t back_ = 0;                // writer-owned index
  std::atomic<std::uint8_t> middle_{1};  // shared: index | kFresh
  std::uint8_t front_ = 2;               // reader-owned index
};

/// One value behind a try-lock: both sides try and skip on contention (never wait).
template <class T>
class TryLockBox {
  static_assert(std::is_trivially_copyable_v<T>, "TryLockBox holds trivially copyable values only");

 public:
  explicit TryLockBox(const T& initial = T{}) noexcept : value_(initial) {}
  TryLockBox(const TryLockBox&) = delete;
  TryLockBox& operator=(const TryLockBox&) = delete;

  /// Stores `value` unless the other side holds the box. @return false if skipped. RT-safe.
  bool try_store(const T& value) noexcept {
    if (locked_.exchange(true, std::memory_order_acquire)) return false;
    value_ = value;
    fresh_ = true;
    locked_.store(false, std::memory_order_release);
    return true;
  }

  /// Copies the value into `out` unless the other side holds the box. @return false if skipped.
  /// RT-safe.
  bool try_load(T& out) noexcept {
    if (locked_.exchange(true, std::memory_order_acquire)) return false;
    out = value_;
    fresh_ = false;
    locked_.store(false, std::memory_order_release);
    return true;
  }

  /// Like try_load() but only when a value was stored since the last load.
  /// @return true if `out` was written. RT-safe.
  bool try_take(T& out) noexcept {
    if (locked_.exchange(true, std::memory_order_acquire)) return false;
    const bool fresh = fresh_;
    if (fresh) out = value_;
    fresh_ = false;
    locked_.store(false, std::memory_order_release);
    return fresh;
  }

 private:
  std::atomic<bool> locked_{false};
  bool fresh_ = false;
  T value_;
};

}  // namespace trocar::rt
