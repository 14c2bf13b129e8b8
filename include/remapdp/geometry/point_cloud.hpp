// PointCloud: a coloured point cloud stored as structure of arrays (x, y, z float32 metres in the
// world frame; colour packed as r | g << 8 | b << 16), sized once and reused so the control loop
// does not allocate.
#pragma once

#include <cstddef>
#include <cstdint>
#include <utility>

#include "remapdp/core/aligned_buffer.hpp"

namespace remapdp::geometry {

inline constexpr std::uint32_t pack_rgb(std::uint8_t r, std::uint8_t g, std::uint8_t b) {
  return std::uint32_t{r} | std::uint32_t{g} << 8 | std::uint32_t{b} << 16;
}

struct PointCloud {
  AlignedBuffer<float> x, y, z;
  AlignedBuffer<std::uint32_t> rgb;  // pack_rgb(r, g, b)

  std::size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  std::size_t capacity() const { return capacity_; }

  std::uint8_t red(std::size_t i) const { return std::uint8_t(rgb[i]); }
  std::uint8_t green(std::size_t i) const { return std::uint8_t(rgb[i] >> 8); }
  std::uint8_t blue(std::size_t i) const { return std::uint8_t(rgb[i] >> 16); }

  // Keeps the points; grows the storage (only) when `count` exceeds the capacity.
  void reserve(std::size_t count) {
    if (count <= capacity_) return;
    grow(x, count), grow(y, count), grow(z, count), grow(rgb, count);
    capacity_ = count;
  }
  void clear() { size_ = 0; }
  // Sets the size after a kernel wrote points [old size, count) through the raw pointers.
  void set_size(std::size_t count) { size_ = count; }

  void push_back(float px, float py, float pz, std::uint8_t r, std::uint8_t g, std::uint8_t b) {
    if (size_ == capacity_) reserve(capacity_ == 0 ? 1024 : capacity_ * 2);
    x[size_] = px, y[size_] = py, z[size_] = pz, rgb[size_] = pack_rgb(r, g, b);
    ++size_;
  }

 private:
  template <typename T>
  void grow(AlignedBuffer<T>& buffer, std::size_t count) {
    AlignedBuffer<T> bigger(count);
    for (std::size_t i = 0; i < size_; ++i) bigger[i] = buffer[i];
    buffer = std::move(bigger);
  }

  std::size_t size_ = 0;
  std::size_t capacity_ = 0;
};

}  // namespace remapdp::geometry
