#include "trocar/rt/triple_buffer.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>

#include "trocar/testing/allocation_counter.hpp"

namespace trocar::rt {
namespace {

struct Pair {
  std::uint64_t value = 0;
  std::uint64_t complement = ~std::uint64_t{0};
};

TEST(TripleBufferTest, ReaderSeesInitialValueUntilFirstPublish) {
  TripleBuffer<int> buffer(42);
  EXPECT_FALSE(buffer.refresh());
  EXPECT_EQ(buffer.front(), 42);
}

TEST(TripleBufferTest, ReaderGetsOnlyTheLatestPublishedValue) {
  TripleBuffer<int> buffer(0);
  buffer.write(1);
  buffer.write(2);
  buffer.write(3);
  EXPECT_TRUE(buffer.refresh());
  EXPECT_EQ(buffer.front(), 3);
  EXPECT_FALSE(buffer.refresh());  // nothing new: front stays
  EXPECT_EQ(buffer.front(), 3);
  buffer.write(4);
  EXPECT_TRUE(buffer.refresh());
  EXPECT_EQ(buffer.front(), 4);
}

TEST(TripleBufferTest, PublishingPreallocatedVectorsInPlaceDoesNotAllocate) {
  TripleBuffer<std::vector<double>> buffer(std::vector<double>(32, 0.0));
  testing::ScopedAllocationCounter counter;
  for (int k = 0; k < 1000; ++k) {
    std::vector<double>& back = buffer.back();
    for (std::size_t i = 0; i < back.size(); ++i) back[i] = k + static_cast<double>(i);
    buffer.publish();
    buffer.refresh();
  }
  EXPECT_EQ(counter.count(), 0u);
  EXPECT_DOUBLE_EQ(buffer.front()[5], 999.0 + 5.0);
}

TEST(TryLockBoxTest, TakeReturnsAValueOnlyOnceAfterEachStore) {
  TryLockBox<Pair> box;
  Pair out;
  EXPECT_FALSE(box.try_take(out));
  ASSERT_TRUE(box.try_store({7, ~std::uint64_t{7}}));
  EXPECT_TRUE(box.try_take(out));
  EXPECT_EQ(out.value, 7u);
  EXPECT_FALSE(box.try_take(out));
  EXPECT_TRUE(box.try_load(out));  // load always copies the last value
  EXPECT_EQ(out.value, 7u);
}

}  // namespace
}  // namespace trocar::rt
