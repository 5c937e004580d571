// Two-thread stress tests of the RT primitives, bounded iterations. Built without
// trocar::test_alloc (its malloc interposition does not mix with sanitizer runtimes), so this
// executable runs under -DTROCAR_SANITIZE=thread to check the memory ordering.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <thread>

#include "trocar/rt/spsc_ring.hpp"
#include "trocar/rt/triple_buffer.hpp"

namespace trocar::rt {
namespace {

struct Record {
  std::uint64_t sequence = 0;
  double value = 0.0;
  std::uint32_t check = 0;
};

struct Pair {
  std::uint64_t value = 0;
  std::uint64_t complement = ~std::uint64_t{0};
};

// Two threads, bounded iterations; run it under -DTROCAR_SANITIZE=thread to check the memory
// ordering. The consumer checks order and content of every record.
TEST(SpscRingTest, TransfersEveryRecordInOrderBetweenTwoThreads) {
  constexpr std::uint64_t kCount = 200'000;
  SpscRing<Record> ring(64);
  std::uint64_t producer_retries = 0;
  std::thread producer([&] {
    for (std::uint64_t i = 0; i < kCount; ++i) {
      const Record r{i, static_cast<double>(i) * 0.25, static_cast<std::uint32_t>(i * 2654435761u)};
      while (!ring.try_push(r)) {
        ++producer_retries;
        std::this_thread::yield();
      }
    }
  });
  std::uint64_t expected = 0;
  std::uint64_t bad = 0;
  Record r;
  while (expected < kCount) {
    if (!ring.try_pop(r)) {
      std::this_thread::yield();
      continue;
    }
    if (r.sequence != expected || r.value != static_cast<double>(expected) * 0.25 ||
        r.check != static_cast<std::uint32_t>(expected * 2654435761u)) {
      ++bad;
    }
    ++expected;
  }
  producer.join();
  EXPECT_EQ(bad, 0u);
  EXPECT_EQ(expected, kCount);
  EXPECT_TRUE(ring.empty());
  EXPECT_EQ(ring.dropped(), producer_retries);  // every refused push was counted
}

TEST(TripleBufferTest, ReaderNeverSeesATornValueAcrossTwoThreads) {
  constexpr std::uint64_t kCount = 200'000;
  TripleBuffer<Pair> buffer;
  std::atomic<bool> done{false};
  std::thread writer([&] {
    for (std::uint64_t i = 1; i <= kCount; ++i) {
      Pair& p = buffer.back();
      p.value = i;
      p.complement = ~i;
      buffer.publish();
    }
    done.store(true, std::memory_order_release);
  });
  std::uint64_t torn = 0;
  std::uint64_t backwards = 0;
  std::uint64_t last = 0;
  while (true) {
    const bool finished = done.load(std::memory_order_acquire);
    if (buffer.refresh()) {
      const Pair& p = buffer.front();
      if (p.complement != ~p.value) ++torn;
      if (p.value < last) ++backwards;
      last = p.value;
    }
    if (finished) {
      buffer.refresh();
      break;
    }
  }
  writer.join();
  EXPECT_EQ(torn, 0u);
  EXPECT_EQ(backwards, 0u);
  EXPECT_EQ(buffer.front().value, kCount);  // the last value always arrives
}

TEST(TryLockBoxTest, BothSidesSkipInsteadOfWaitingAndNeverTear) {
  constexpr std::uint64_t kCount = 100'000;
  TryLockBox<Pair> box;
  std::atomic<bool> done{false};
  std::uint64_t store_skips = 0;
  std::thread writer([&] {
    for (std::uint64_t i = 1; i <= kCount; ++i) {
      if (!box.try_store({i, ~i})) ++store_skips;
    }
    done.store(true, std::memory_order_release);
  });
  std::uint64_t torn = 0;
  std::uint64_t loads = 0;
  Pair out;
  while (!done.load(std::memory_order_acquire)) {
    if (box.try_load(out)) {
      ++loads;
      if (out.complement != ~out.value) ++torn;
    }
    std::this_thread::yield();  // a non-RT reader polls; it does not spin on the lock
  }
  writer.join();
  EXPECT_EQ(torn, 0u);
  EXPECT_LT(store_skips, kCount);  // stores went through between the reader's polls
  ASSERT_TRUE(box.try_load(out));
  EXPECT_EQ(out.complement, ~out.value);
  EXPECT_GT(out.value, 0u);
}

}  // namespace
}  // namespace trocar::rt
