#include "trocar/testing/allocation_counter.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <memory>
#include <string>
#include <thread>
#include <vector>

namespace trocar::testing {
namespace {

// Keeps the optimiser from eliding an allocation whose result is otherwise unused.
void escape(void* p) { asm volatile("" : : "g"(p) : "memory"); }

TEST(AllocationCounterTest, CountsOperatorNew) {
  ScopedAllocationCounter counter;
  auto* p = new int(7);
  escape(p);
  delete p;
  EXPECT_EQ(counter.count(), 1u);
}

TEST(AllocationCounterTest, CountsArrayAndAlignedNew) {
  struct alignas(64) Wide {
    double v[8];
  };
  ScopedAllocationCounter counter;
  auto* a = new double[3];
  escape(a);
  delete[] a;
  auto* w = new Wide();
  escape(w);
  delete w;
  EXPECT_EQ(counter.count(), 2u);
}

TEST(AllocationCounterTest, CountsContainerGrowth) {
  std::vector<int> v;
  ScopedAllocationCounter counter;
  v.reserve(100);
  escape(v.data());
  std::string s(200, 'x');
  escape(s.data());
  EXPECT_GE(counter.count(), 2u);
}

TEST(AllocationCounterTest, CountsMallocWhenMallocIsCounted) {
  ScopedAllocationCounter counter;
  void* p = std::malloc(32);
  escape(p);
  std::free(p);
  EXPECT_EQ(counter.count(), malloc_counted() ? 1u : 0u);
}

TEST(AllocationCounterTest, CountsPerThreadAndInTotal) {
  const std::uint64_t total_before = total_allocations();
  ScopedAllocationCounter counter;
  std::uint64_t other = 0;
  std::thread t([&other] {
    ScopedAllocationCounter mine;
    auto p = std::make_unique<std::vector<int>>(10);
    escape(p.get());
    other = mine.count();
  });
  t.join();
  EXPECT_GE(other, 2u);
  EXPECT_GE(total_allocations() - total_before, other + counter.count());
}

TEST(AllocationCounterTest, NoAllocationCountsZero) {
  int x = 0;
  ScopedAllocationCounter counter;
  for (int i = 0; i < 100; ++i) x += i;
  escape(&x);
  EXPECT_EQ(counter.count(), 0u);
}

}  // namespace
}  // namespace trocar::testing
