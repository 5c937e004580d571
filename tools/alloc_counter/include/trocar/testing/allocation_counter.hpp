#pragma once
/// @file
/// Heap-allocation counting for tests of RT paths, whichever thread allocates.
///
/// What is counted depends on the build:
/// - Normal builds (TROCAR_SANITIZE empty): linking trocar::test_alloc replaces the global
///   operator new/delete family *and* malloc/calloc/realloc/free/posix_memalign/aligned_alloc/
///   memalign (forwarding to glibc's __libc_* entry points), so every heap allocation in the
///   process is counted, including C libraries' malloc.
/// - Sanitizer builds (TROCAR_SANITIZE set, e.g. address,undefined or thread): only the
///   operator new/delete family is replaced (forwarding to std::malloc/std::free, which the
///   sanitizer intercepts); malloc & co are left to the sanitizer runtime. Replacing malloc there
///   bypasses the sanitizer's allocator (ThreadSanitizer segfaults, AddressSanitizer reports
///   bogus frees), so it is never done. Every C++ container, std::string, std::function and
///   `new` still goes through operator new, so an RT path that starts allocating still fails
///   its allocation test; only direct malloc calls (C libraries) go uncounted.
///   malloc_counted() tells which mode is linked.

#include <cstdint>

namespace trocar::testing {

/// Allocations (new, new[], aligned new; plus malloc, calloc, realloc and the aligned variants
/// when malloc_counted()) since process start.
std::uint64_t total_allocations() noexcept;

/// Allocations made by the calling thread since it started.
std::uint64_t thread_allocations() noexcept;

/// True if malloc & co are counted too (normal builds); false in sanitizer builds, where only the
/// operator new family is (see the file comment).
bool malloc_counted() noexcept;

/// Counts the allocations the calling thread makes between construction and count().
class ScopedAllocationCounter {
 public:
  ScopedAllocationCounter() noexcept : start_(thread_allocations()) {}
  [[nodiscard]] std::uint64_t count() const noexcept { return thread_allocations() - start_; }

 private:
  std::uint64_t start_;
};

}  // namespace trocar::testing
