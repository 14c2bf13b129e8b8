// Counts every way a program takes heap memory: the global operator new and, where the C library
// allows replacing it (glibc, no sanitizer), malloc, calloc, realloc, posix_memalign, aligned_alloc
// and memalign, which AlignedBuffer and the libraries below the SDK call directly.
//
// It replaces those functions for the whole program: include it from exactly one source of a test
// program. allocations() counts every thread's, allocations_on_this_thread() the caller's.
#pragma once

#include <atomic>
#include <cerrno>
#include <cstddef>
#include <cstdlib>
#include <new>

namespace remapdp::test {

inline std::atomic<long> g_heap_allocations{0};
inline thread_local long t_heap_allocations = 0;

inline void count_heap_allocation() {
  g_heap_allocations.fetch_add(1, std::memory_order_relaxed);
  ++t_heap_allocations;
}
inline long allocations() { return g_heap_allocations.load(std::memory_order_relaxed); }
inline long allocations_on_this_thread() { return t_heap_allocations; }

}  // namespace remapdp::test

#if defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || __has_feature(memory_sanitizer)
#define REMAPDP_TEST_SANITIZED 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define REMAPDP_TEST_SANITIZED 1
#endif

// The sanitizers own malloc; under them only operator new is counted.
#if defined(__GLIBC__) && !defined(REMAPDP_TEST_SANITIZED)
#define REMAPDP_TEST_COUNTS_MALLOC 1
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
void __libc_free(void*);

void* malloc(std::size_t size) {
  remapdp::test::count_heap_allocation();
  return __libc_malloc(size);
}
void* calloc(std::size_t count, std::size_t size) {
  remapdp::test::count_heap_allocation();
  return __libc_calloc(count, size);
}
void* realloc(void* p, std::size_t size) {
  remapdp::test::count_heap_allocation();
  return __libc_realloc(p, size);
}
void* memalign(std::size_t alignment, std::size_t size) {
  remapdp::test::count_heap_allocation();
  return __libc_memalign(alignment, size);
}
void* aligned_alloc(std::size_t alignment, std::size_t size) { return memalign(alignment, size); }
int posix_memalign(void** out, std::size_t alignment, std::size_t size) {
  void* p = memalign(alignment, size);
  if (p == nullptr) return ENOMEM;
  *out = p;
  return 0;
}
void free(void* p) { __libc_free(p); }
}
#endif

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"  // GCC pairs the inlined free() with new, wrongly
#endif

// operator new is counted itself: with malloc counted too, one new counts twice, which is still
// "not zero".
void* operator new(std::size_t size) {
  remapdp::test::count_heap_allocation();
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return operator new(size); }
void* operator new(std::size_t size, std::align_val_t align) {
  remapdp::test::count_heap_allocation();
  const std::size_t a = static_cast<std::size_t>(align);
  if (void* p = std::aligned_alloc(a, (size + a - 1) / a * a)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size, std::align_val_t align) { return operator new(size, align); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
