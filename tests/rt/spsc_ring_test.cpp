#include "trocar/rt/spsc_ring.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <stdexcept>
#include <thread>

#include "trocar/testing/allocation_counter.hpp"

namespace trocar::rt {
namespace {

struct Record {
  std::uint64_t sequence = 0;
  double value = 0.0;
  std::uint32_t check = 0;
};

TEST(SpscRingTest, RefusesCapacityThatIsNotAPowerOfTwo) {
  EXPECT_THROW(SpscRing<Record>(0), std::invalid_argument);
  EXPECT_THROW(SpscRing<Record>(3), std::invalid_argument);
  EXPECT_THROW(SpscRing<Record>(1000), std::invalid_argument);
  EXPECT_NO_THROW(SpscRing<Record>(1));
  EXPECT_NO_THROW(SpscRing<Record>(1024));
}

TEST(SpscRingTest, PopsInPushOrder) {
  SpscRing<Record> ring(8);
  for (std::uint64_t i = 0; i < 5; ++i)
    ASSERT_TRUE(ring.try_push({i, 0.5 * static_cast<double>(i), 7}));
  EXPECT_EQ(ring.size(), 5u);
  Record r;
  for (std::uint64_t i = 0; i < 5; ++i) {
    ASSERT_TRUE(ring.try_pop(r));
    EXPECT_EQ(r.sequence, i);
    EXPECT_DOUBLE_EQ(r.value, 0.5 * static_cast<double>(i));
  }
  EXPECT_FALSE(ring.try_pop(r));
  EXPECT_TRUE(ring.empty());
}

TEST(SpscRingTest, RefusesPushWhenFullAndCountsTheDrop) {
  SpscRing<Record> ring(4);
  for (std::uint64_t i = 0; i < 4; ++i) ASSERT_TRUE(ring.try_push({i, 0.0, 0}));
  EXPECT_FALSE(ring.try_push({99, 0.0, 0}));
  EXPECT_FALSE(ring.try_push({100, 0.0, 0}));
  EXPECT_EQ(ring.dropped(), 2u);
  EXPECT_EQ(ring.size(), 4u);
  Record r;
  ASSERT_TRUE(ring.try_pop(r));
  EXPECT_EQ(r.sequence, 0u);  // the oldest record survives, the refused ones never entered
  EXPECT_TRUE(ring.try_push({4, 0.0, 0}));
  for (std::uint64_t expected = 1; expected <= 4; ++expected) {
    ASSERT_TRUE(ring.try_pop(r));
    EXPECT_EQ(r.sequence, expected);
  }
}

TEST(SpscRingTest, PushWithBuildsTheRecordInItsSlotAndIsNotCalledWhenFull) {
  SpscRing<Record> ring(2);
  int calls = 0;
  auto fill = [&calls](std::uint64_t sequence) {
    return [&calls, sequence](Record& slot) noexcept {
      ++calls;
      slot.sequence = sequence;  // value and check left as the slot holds them
    };
  };
  ASSERT_TRUE(ring.try_push({7, 2.5, 9}));
  ASSERT_TRUE(ring.try_push_with(fill(1)));
  EXPECT_FALSE(ring.try_push_with(fill(2)));
  EXPECT_EQ(calls, 1) << "fill ran for a record the full ring refused";
  EXPECT_EQ(ring.dropped(), 1u);
  Record r;
  ASSERT_TRUE(ring.try_pop(r));
  EXPECT_EQ(r.sequence, 7u);
  ASSERT_TRUE(ring.try_pop(r));
  EXPECT_EQ(r.sequence, 1u);
  EXPECT_DOUBLE_EQ(r.value, 0.0);  // a slot never written holds a value-initialised record
  EXPECT_EQ(r.check, 0u);
  // The slot of {7, 2.5, 9} comes round again: fill sees the record last stored there.
  ASSERT_TRUE(ring.try_push_with(fill(3)));
  ASSERT_TRUE(ring.try_pop(r));
  EXPECT_EQ(r.sequence, 3u);
  EXPECT_DOUBLE_EQ(r.value, 2.5);
  EXPECT_EQ(r.check, 9u);
  EXPECT_EQ(calls, 2);
}

TEST(SpscRingTest, KeepsOrderAcrossManyWrapArounds) {
  SpscRing<Record> ring(4);
  Record r;
  std::uint64_t next_pop = 0;
  for (std::uint64_t i = 0; i < 10'000; ++i) {
    ASSERT_TRUE(ring.try_push({i, 0.0, 0}));
    if (i % 3 != 0) {  // drain slower than filling at times, so the fill level varies
      ASSERT_TRUE(ring.try_pop(r));
      ASSERT_EQ(r.sequence, next_pop++);
    }
    while (ring.size() >= 3) {
      ASSERT_TRUE(ring.try_pop(r));
      ASSERT_EQ(r.sequence, next_pop++);
    }
  }
  while (ring.try_pop(r)) ASSERT_EQ(r.sequence, next_pop++);
  EXPECT_EQ(next_pop, 10'000u);
  EXPECT_EQ(ring.dropped(), 0u);
}

TEST(SpscRingTest, PushAndPopDoNotAllocate) {
  SpscRing<Record> ring(256);
  Record r;
  testing::ScopedAllocationCounter counter;
  for (std::uint64_t i = 0; i < 10'000; ++i) {
    ring.try_push({i, 1.0, 2});
    if (i % 2 == 0) ring.try_pop(r);
  }
  while (ring.try_pop(r)) {
  }
  EXPECT_EQ(counter.count(), 0u);
}

}  // namespace
}  // namespace trocar::rt
