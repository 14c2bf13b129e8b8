// WeightBuffer<T>: storage for packed weights that are streamed from memory on every call.
//
// Buffers of a megabyte or more are 2 MiB aligned and, on Linux, advised onto transparent huge
// pages before first touch: a streamed gigabyte then crosses 500 page boundaries instead of
// 250 000, which lifts the read rate of one core by several percent (docs/benchmarks-unet.md).
#pragma once

#include <cstddef>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <new>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace remapdp::nn {

template <typename T>
class WeightBuffer {
 public:
  static constexpr std::size_t kHugePage = std::size_t(1) << 21;

  WeightBuffer() = default;
  // `count` zero-initialised elements.
  explicit WeightBuffer(std::size_t count) : WeightBuffer(uninitialised(count)) {
    std::memset(static_cast<void*>(data()), 0, count * sizeof(T));
  }
  // `count` elements the caller writes before reading: the first write to each page then faults it
  // in on the writing thread, so packing threads share the kernel's page clearing.
  static WeightBuffer uninitialised(std::size_t count) {
    const bool huge = count * sizeof(T) >= kHugePage / 2;
    const std::size_t alignment = huge ? kHugePage : 64;
    const std::size_t bytes = (count * sizeof(T) + alignment - 1) / alignment * alignment;
    void* memory = std::aligned_alloc(alignment, bytes == 0 ? alignment : bytes);
    if (memory == nullptr) throw std::bad_alloc();
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    if (huge) madvise(memory, bytes, MADV_HUGEPAGE);  // advice only: failure leaves normal pages
#endif
    WeightBuffer buffer;
    buffer.data_.reset(static_cast<T*>(memory));
    buffer.size_ = count;
    return buffer;
  }

  T* data() { return data_.get(); }
  const T* data() const { return data_.get(); }
  std::size_t size() const { return size_; }
  T& operator[](std::size_t i) { return data_.get()[i]; }
  const T& operator[](std::size_t i) const { return data_.get()[i]; }

 private:
  struct Free {
    void operator()(T* p) const { std::free(p); }
  };
  std::unique_ptr<T, Free> data_;
  std::size_t size_ = 0;
};

}  // namespace remapdp::nn
