// Voxel down-sampling with Open3D's semantics (PointCloud::VoxelDownSample), bit for bit.
//
// anchor = (minimum corner of the cloud) - voxel / 2; voxel index = floor((p - anchor) / voxel) per
// axis, in double; each occupied voxel yields the mean of its points and of their colours
// (colour = float32(c) / 255), summed in double in input order and divided by the count.
// Output order (Open3D's is that of a hash map): ascending voxel index (ix, iy, iz),
// lexicographically. The work is a stable radix sort of packed (voxel key, point index) integers,
// then one reduction pass; buffers are kept between calls.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

#include <Eigen/Core>

#include "remapdp/core/aligned_buffer.hpp"
#include "remapdp/core/error.hpp"
#include "remapdp/geometry/exact_float.hpp"
#include "remapdp/geometry/point_cloud.hpp"

namespace remapdp::geometry {

// One point per occupied voxel: mean position (metres) and mean colour in [0, 1], in double.
struct VoxelCloud {
  AlignedBuffer<double> x, y, z, r, g, b;
  Eigen::Vector3d anchor = Eigen::Vector3d::Zero();  // the grid's origin, min corner - voxel / 2

  std::size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  void resize(std::size_t count) {
    x.resize(count), y.resize(count), z.resize(count), r.resize(count), g.resize(count), b.resize(count);
    size_ = count;
  }

 private:
  std::size_t size_ = 0;
};

class VoxelGrid {
 public:
  explicit VoxelGrid(double voxel_size) : voxel_size_(voxel_size) {
    require(std::isfinite(voxel_size) && voxel_size > 0, "voxel grid: voxel size must be positive, got ", voxel_size);
    for (int k = 0; k < 256; ++k) color_of_byte_[k] = double(float(k) / 255.0f);
  }

  double voxel_size() const { return voxel_size_; }

  // Replaces `out` with the down-sampled `cloud` (empty in, empty out).
  REMAPDP_EXACT_FLOAT void down_sample(const PointCloud& cloud, VoxelCloud& out) {
    REMAPDP_EXACT_FLOAT_BODY
    const std::size_t n = cloud.size();
    if (n == 0) {
      out.resize(0);
      return;
    }
    float lo[3], hi[3];
    bounds(cloud.x.data(), n, lo[0], hi[0]);
    bounds(cloud.y.data(), n, lo[1], hi[1]);
    bounds(cloud.z.data(), n, lo[2], hi[2]);
    const double half = voxel_size_ * 0.5;
    const double ax = double(lo[0]) - half, ay = double(lo[1]) - half, az = double(lo[2]) - half;
    out.anchor = {ax, ay, az};
    // Indices are monotone in the coordinate, so the largest index is the maximum point's.
    const std::uint64_t nx = index(hi[0], ax) + 1, ny = index(hi[1], ay) + 1, nz = index(hi[2], az) + 1;
    const int index_bits = bits_for(n - 1);
    const int y_bits = bits_for(ny - 1), z_bits = bits_for(nz - 1);
    const int key_bits = bits_for(nx - 1) + y_bits + z_bits;
    require(key_bits + index_bits <= 64, "voxel grid: cloud extent ", nx, "x", ny, "x", nz, " voxels with ", n,
            " points does not fit a 64-bit sort key; crop the cloud or use a larger voxel");

    keys_.resize(n);
    scratch_.resize(n);
    std::uint64_t* keys = keys_.data();
    const float *X = cloud.x.data(), *Y = cloud.y.data(), *Z = cloud.z.data();
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint64_t key = (index(X[i], ax) << (y_bits + z_bits)) | (index(Y[i], ay) << z_bits) | index(Z[i], az);
      keys[i] = (key << index_bits) | i;
    }
    radix_sort(index_bits, key_bits);
    reduce(cloud, index_bits, out);
  }

 private:
  static void bounds(const float* v, std::size_t n, float& lo, float& hi) {
    float a = v[0], b = v[0];
    for (std::size_t i = 1; i < n; ++i) a = std::min(a, v[i]), b = std::max(b, v[i]);
    lo = a, hi = b;
  }
  REMAPDP_EXACT_FLOAT std::uint64_t index(float p, double anchor) const {
    REMAPDP_EXACT_FLOAT_BODY
    return std::uint64_t(std::floor((double(p) - anchor) / voxel_size_));
  }
  static int bits_for(std::uint64_t max_value) {
    int bits = 0;
    while (bits < 64 && (max_value >> bits) != 0) ++bits;
    return bits;
  }

  // Stable LSD radix sort of keys_ on bits [low, low + count), digits of at most kDigitBits.
  void radix_sort(int low, int count) {
    const int passes = (count + kDigitBits - 1) / kDigitBits;
    if (passes == 0) return;
    const int digit = (count + passes - 1) / passes;
    const std::uint64_t mask = (std::uint64_t{1} << digit) - 1;
    const std::size_t n = keys_.size();
    std::uint64_t* from = keys_.data();
    std::uint64_t* to = scratch_.data();
    for (int pass = 0; pass < passes; ++pass) {
      const int shift = low + pass * digit;
      std::fill(histogram_.begin(), histogram_.end(), 0u);
      for (std::size_t i = 0; i < n; ++i) ++histogram_[(from[i] >> shift) & mask];
      std::uint32_t offset = 0;
      for (std::uint64_t d = 0; d <= mask; ++d) {
        const std::uint32_t c = histogram_[d];
        histogram_[d] = offset;
        offset += c;
      }
      for (std::size_t i = 0; i < n; ++i) to[histogram_[(from[i] >> shift) & mask]++] = from[i];
      std::swap(from, to);
    }
    if (from != keys_.data()) std::copy(from, from + n, keys_.data());
  }

  // One output point per run of equal keys, summing its points in input (= index) order.
  void reduce(const PointCloud& cloud, int index_bits, VoxelCloud& out) const {
    const std::size_t n = keys_.size();
    const std::uint64_t index_mask = index_bits == 0 ? 0 : (~std::uint64_t{0} >> (64 - index_bits));
    std::size_t voxels = 0;
    for (std::size_t i = 0; i < n; ++i) voxels += i == 0 || (keys_[i] >> index_bits) != (keys_[i - 1] >> index_bits);
    out.resize(voxels);
    std::size_t v = 0;
    for (std::size_t begin = 0; begin < n;) {
      const std::uint64_t key = keys_[begin] >> index_bits;
      double sx = 0, sy = 0, sz = 0, sr = 0, sg = 0, sb = 0;
      std::size_t end = begin;
      for (; end < n && (keys_[end] >> index_bits) == key; ++end) {
        const std::size_t p = keys_[end] & index_mask;
        sx += cloud.x[p], sy += cloud.y[p], sz += cloud.z[p];
        sr += color_of_byte_[cloud.r[p]], sg += color_of_byte_[cloud.g[p]], sb += color_of_byte_[cloud.b[p]];
      }
      const double count = double(end - begin);
      out.x[v] = sx / count, out.y[v] = sy / count, out.z[v] = sz / count;
      out.r[v] = sr / count, out.g[v] = sg / count, out.b[v] = sb / count;
      ++v;
      begin = end;
    }
  }

  static constexpr int kDigitBits = 12;  // 4096 counters: 16 KiB, stays in L1

  double voxel_size_;
  std::array<double, 256> color_of_byte_{};
  AlignedBuffer<std::uint64_t> keys_, scratch_;
  std::array<std::uint32_t, std::size_t{1} << kDigitBits> histogram_{};
};

}  // namespace remapdp::geometry
