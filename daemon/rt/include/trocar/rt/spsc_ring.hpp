#pragma once
/// @file
/// A wait-free single-producer single-consumer ring of trivially copyable records.
///
/// The storage is allocated once at construction (capacity rounded to nothing: it must be a power
/// of two so the index wrap is a mask). try_push() and try_pop() never allocate, lock, block or
/// throw: the producer skips (and counts a drop) when the ring is full, the consumer gets false
/// when it is empty. One thread may push and one (other) thread may pop at the same time.

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <new>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>

namespace trocar::rt {

/// Size of a cache line, used to keep the producer's and consumer's indices apart (false sharing).
inline constexpr std::size_t kCacheLine = 64;

/// True when n is a power of two (and not 0).
constexpr bool is_power_of_two(std::size_t n) noexcept { return n != 0 && (n & (n - 1)) == 0; }

/// Wait-free SPSC ring of POD records.
/// @tparam T a trivially copyable record (telemetry, log event, outcome, command).
template <class T>
class SpscRing {
  static_assert(std::is_trivially_copyable_v<T>, "SpscRing holds trivially copyable records only");

 public:
  /// Preallocates `capacity` records (non-RT).
  /// @throws std::invalid_argument if capacity is not a power of two.
  explicit SpscRing(std::size_t capacity)
      : capacity_(capacity), mask_(capacity - 1), slots_(make_slots(capacity)) {}

  SpscRing(const SpscRing&) = delete;
  SpscRing& operator=(const SpscRing&) = delete;

  /// Appends one record; false (and the drop counter advances) if the ring is full.
  /// Producer thread only. RT-safe, wait-free.
  bool try_push(const T& record) noexcept {
    return try_push_with([&record](T& slot) noexcept { slot = record; });
  }

  /// Appends one record built in place: `fill(T&)` writes the free slot, which holds the record
  /// last stored there (or a value-initialised T), so a large record is written once instead of
  /// built elsewhere and copied in. If the ring is full, fill is not called and the push is
  /// refused (false, the drop counter advances) as try_push's. Producer thread only. RT-safe and
  /// wait-free when fill is.
  template <class Fill>
  bool try_push_with(Fill&& fill) noexcept(noexcept(fill(std::declval<T&>()))) {
    const std::uint64_t head = head_.load(std::memory_order_relaxed);
    if (head - tail_cache_ >= capacity_) {
      // The cached tail says full; refresh it once from the consumer's index.
      tail_cache_ = tail_.load(std::memory_order_acquire);
      if (head - tail_cache_ >= capacity_) {
        dropped_.store(dropped_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
        return false;
      }
    }
    fill(slots_[static_cast<std::size_t>(head) & mask_]);
    head_.store(head + 1, std::memory_order_release);
    return true;
  }

  /// Removes the oldest record into `out`; false if the ring is empty.
  /// Consumer thread only. RT-safe, wait-free.
  bool try_pop(T& out) noexcept {
    const std::uint64_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_cache_) {
      head_cache_ = head_.load(std::memory_order_acquire);
      if (tail == head_cache_) return false;
    }
    out = slots_[static_cast<std::size_t>(tail) & mask_];
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }

  /// Records currently queued (exact when called from either side while the other is idle, else a
  /// snapshot). RT-safe.
  [[nodiscard]] std::size_t size() const noexcept {
    const std::uint64_t tail = tail_.load(std::memory_order_acquire);
    const std::uint64_t head = head_.load(std::memory_order_acquire);
    return static_cast<std::size_t>(head - tail);
  }
  [[nodiscard]] bool empty() const noexcept { return size() == 0; }
  [[nodiscard]] std::size_t capacity() const noexcept { return capacity_; }
  /// Pushes refused because the ring was full, since construction. RT-safe.
  [[nodiscard]] std::uint64_t dropped() const noexcept {
    return dropped_.load(std::memory_order_relaxed);
  }

 private:
  static std::unique_ptr<T[]> make_slots(std::size_t capacity) {
    if (!is_power_of_two(capacity)) {
      throw std::invalid_argument("SpscRing capacity must be a power of two, got " +
                                  std::to_string(capacity));
    }
    return std::make_unique<T[]>(capacity);
  }

  const std::size_t capacity_;
  const std::size_t mask_;
  std::unique_ptr<T[]> slots_;

  // Producer side: its index, and its (possibly stale) copy of the consumer's index.
  alignas(kCacheLine) std::atomic<std::uint64_t> head_{0};
  std::uint64_t tail_cache_ = 0;
  std::atomic<std::uint64_t> dropped_{0};
  // Consumer side.
  alignas(kCacheLine) std::atomic<std::uint64_t> tail_{0};
  std::uint64_t head_cache_ = 0;
};

}  // namespace trocar::rt
