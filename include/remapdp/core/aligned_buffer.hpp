// AlignedBuffer<T>: owning, 64-byte aligned storage (one cache line, one AVX-512 register), not
// initialised, that grows but never shrinks.
#pragma once

#include <cstddef>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <new>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace remapdp {

inline constexpr std::size_t kCacheLine = 64;
inline constexpr std::size_t kHugePage = std::size_t(2) << 20;  // x86-64 transparent huge page
inline constexpr std::size_t kSmallPage = std::size_t(4) << 10;

template <typename T>
class AlignedBuffer {
 public:
  AlignedBuffer() = default;
  explicit AlignedBuffer(std::size_t count) { resize(count); }

  // Reallocates only when growing, so reusing a workspace never touches the heap.
  void resize(std::size_t count) {
    reserve(count);
    size_ = count;
  }
  // Room for `count` elements, the size unchanged. A reallocation keeps no contents (as in
  // resize), and no page is faulted in until it is written, so reserving for a bound is cheap.
  void reserve(std::size_t count) {
    if (count <= capacity_) return;
    // Buffers of half a huge page or more (packed weights) start on a huge page and ask for huge
    // pages: first-touch faults of 4 KiB pages dominate loading a published model otherwise, and
    // a streamed gigabyte then crosses 500 page boundaries instead of 250 000, which lifts one
    // core's read rate (docs/design/conv1d-weight-streaming.md, "Packed layout"). They end on a
    // small page, not a huge one: the kernel backs the last partial huge page with small pages,
    // so no buffer holds up to 2 MiB it does not use.
    const std::size_t wanted = count * sizeof(T);
    const bool huge = wanted >= kHugePage / 2;
    const std::size_t alignment = huge ? kHugePage : kCacheLine;
    const std::size_t granule = huge ? kSmallPage : kCacheLine;
    const std::size_t bytes = (wanted + granule - 1) / granule * granule;
    void* memory = nullptr;
    if (::posix_memalign(&memory, alignment, bytes) != 0) throw std::bad_alloc();
#ifdef MADV_HUGEPAGE
    if (huge) ::madvise(memory, bytes, MADV_HUGEPAGE);
#endif
    data_.reset(static_cast<T*>(memory));
    capacity_ = count;
  }
  void zero() { std::memset(static_cast<void*>(data_.get()), 0, size_ * sizeof(T)); }

  T* data() { return data_.get(); }
  const T* data() const { return data_.get(); }
  std::size_t size() const { return size_; }
  T& operator[](std::size_t i) { return data_.get()[i]; }
  const T& operator[](std::size_t i) const { return data_.get()[i]; }
  T* begin() { return data(); }
  T* end() { return data() + size_; }
  const T* begin() const { return data(); }
  const T* end() const { return data() + size_; }

 private:
  struct Free {
    void operator()(T* p) const { std::free(p); }
  };
  std::unique_ptr<T, Free> data_;
  std::size_t size_ = 0;
  std::size_t capacity_ = 0;
};

}  // namespace remapdp
