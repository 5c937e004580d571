#pragma once
/// @file
/// Heap-allocation counting for tests of RT paths. Linking trocar::test_alloc replaces the global
/// operator new/delete family and malloc/calloc/realloc/free/posix_memalign/aligned_alloc, so
/// every heap allocation in the process is counted, whichever thread makes it.

#include <cstdint>

namespace trocar::testing {

/// Allocations (new, new[], malloc, calloc, realloc, aligned variants) since process start.
std::uint64_t total_allocations() noexcept;

/// Allocations made by the calling thread since it started.
std::uint64_t thread_allocations() noexcept;

/// Counts the allocations the calling thread makes between construction and count().
class ScopedAllocationCounter {
 public:
  ScopedAllocationCounter() noexcept : start_(thread_allocations()) {}
  [[nodiscard]] std::uint64_t count() const noexcept { return thread_allocations() - start_; }

 private:
  std::uint64_t start_;
};

}  // namespace trocar::testing
