#include "trocar/testing/allocation_counter.hpp"

#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <new>

// TROCAR_TEST_ALLOC_NEW_ONLY (set by tests/assets/CMakeLists.txt when TROCAR_SANITIZE is set):
// count the operator new family only and leave malloc to the sanitizer runtime (see the header).

namespace {
std::atomic<std::uint64_t> g_total{0};
thread_local std::uint64_t t_thread = 0;

inline void count_one() noexcept {
  g_total.fetch_add(1, std::memory_order_relaxed);
  ++t_thread;
}

void* checked(void* p) {
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
}  // namespace

namespace trocar::testing {
std::uint64_t total_allocations() noexcept { return g_total.load(std::memory_order_relaxed); }
std::uint64_t thread_allocations() noexcept { return t_thread; }
#ifdef TROCAR_TEST_ALLOC_NEW_ONLY
bool malloc_counted() noexcept { return false; }
#else
bool malloc_counted() noexcept { return true; }
#endif
}  // namespace trocar::testing

#ifdef TROCAR_TEST_ALLOC_NEW_ONLY

namespace {
void* new_counted(std::size_t size) noexcept {
  count_one();
  return std::malloc(size == 0 ? 1 : size);
}
void* new_aligned_counted(std::size_t size, std::align_val_t al) noexcept {
  count_one();
  const auto alignment = static_cast<std::size_t>(al);
  // aligned_alloc wants a size that is a multiple of the alignment.
  const std::size_t n = size == 0 ? alignment : (size + alignment - 1) / alignment * alignment;
  return std::aligned_alloc(alignment, n);
}
}  // namespace

void* operator new(std::size_t size) { return checked(new_counted(size)); }
void* operator new[](std::size_t size) { return checked(new_counted(size)); }
void* operator new(std::size_t size, const std::nothrow_t&) noexcept { return new_counted(size); }
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept { return new_counted(size); }
void* operator new(std::size_t size, std::align_val_t al) {
  return checked(new_aligned_counted(size, al));
}
void* operator new[](std::size_t size, std::align_val_t al) {
  return checked(new_aligned_counted(size, al));
}
void* operator new(std::size_t size, std::align_val_t al, const std::nothrow_t&) noexcept {
  return new_aligned_counted(size, al);
}
void* operator new[](std::size_t size, std::align_val_t al, const std::nothrow_t&) noexcept {
  return new_aligned_counted(size, al);
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

#else  // count malloc & co too

// glibc's real allocator entry points; we interpose malloc & co and forward to these.
extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t n, std::size_t size);
void* __libc_realloc(void* p, std::size_t size);
void* __libc_memalign(std::size_t alignment, std::size_t size);
void __libc_free(void* p);
}

extern "C" {
void* malloc(std::size_t size) {
  count_one();
  return __libc_malloc(size);
}
void* calloc(std::size_t n, std::size_t size) {
  count_one();
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t size) {
  count_one();
  return __libc_realloc(p, size);
}
void free(void* p) { __libc_free(p); }
int posix_memalign(void** out, std::size_t alignment, std::size_t size) {
  count_one();
  void* p = __libc_memalign(alignment, size);
  if (p == nullptr) return 12;  // ENOMEM
  *out = p;
  return 0;
}
void* aligned_alloc(std::size_t alignment, std::size_t size) {
  count_one();
  return __libc_memalign(alignment, size);
}
void* memalign(std::size_t alignment, std::size_t size) {
  count_one();
  return __libc_memalign(alignment, size);
}
}

// operator new goes through malloc above (counted once there).
void* operator new(std::size_t size) { return checked(malloc(size == 0 ? 1 : size)); }
void* operator new[](std::size_t size) { return checked(malloc(size == 0 ? 1 : size)); }
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  return malloc(size == 0 ? 1 : size);
}
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept {
  return malloc(size == 0 ? 1 : size);
}
void* operator new(std::size_t size, std::align_val_t al) {
  return checked(memalign(static_cast<std::size_t>(al), size == 0 ? 1 : size));
}
void* operator new[](std::size_t size, std::align_val_t al) {
  return checked(memalign(static_cast<std::size_t>(al), size == 0 ? 1 : size));
}
void operator delete(void* p) noexcept { free(p); }
void operator delete[](void* p) noexcept { free(p); }
void operator delete(void* p, std::size_t) noexcept { free(p); }
void operator delete[](void* p, std::size_t) noexcept { free(p); }
void operator delete(void* p, std::align_val_t) noexcept { free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { free(p); }

#endif
