// Voxel down-sampling with Open3D's semantics (PointCloud::VoxelDownSample), bit for bit.
//
// anchor = (minimum corner of the cloud) - voxel / 2; voxel index = floor((p - anchor) / voxel) per
// axis, in double; each occupied voxel yields the mean of its points and of their colours
// (colour = float32(c) / 255), summed in double in input order and divided by the count.
// Output order (Open3D's is that of a hash map): ascending voxel index (ix, iy, iz),
// lexicographically. The work is a stable radix sort of packed (voxel key, point index) integers,
// then one reduction pass; buffers are kept between calls. With a pool, each sort pass and the
// reduction split the points into contiguous parts in order, so the bits do not depend on it.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include <Eigen/Core>

#include "remapdp/core/aligned_buffer.hpp"
#include "remapdp/core/error.hpp"
#include "remapdp/core/isa.hpp"
#include "remapdp/core/thread_pool.hpp"
#include "remapdp/geometry/kernels/voxel_grid.hpp"
#include "remapdp/geometry/point_cloud.hpp"

namespace remapdp::geometry {

// One point per occupied voxel: mean position (metres) and mean colour in [0, 1], in double; and
// the forms a rendered view stores, made by pack(): position as float32 (x, y, z, 0) and colour as
// pack_rgb of round_half_even(c * 255) clipped to [0, 255].
struct VoxelCloud {
  AlignedBuffer<double> x, y, z, r, g, b;
  AlignedBuffer<float> xyz32;        // 4 per voxel, one 16-byte load per pixel when rendering
  AlignedBuffer<std::uint32_t> rgb8;
  Eigen::Vector3d anchor = Eigen::Vector3d::Zero();  // the grid's origin, min corner - voxel / 2

  std::size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  bool packed() const { return packed_ == size_; }
  void resize(std::size_t count) {
    x.resize(count), y.resize(count), z.resize(count), r.resize(count), g.resize(count), b.resize(count);
    size_ = count;
    packed_ = count == 0 ? 0 : ~std::size_t{0};
  }
  // Room for `count` voxels in every array, contents not kept (AlignedBuffer::reserve).
  void reserve(std::size_t count) {
    for (auto* means : {&x, &y, &z, &r, &g, &b}) means->reserve(count);
    xyz32.reserve(4 * count), rgb8.reserve(count);
  }
  // Call after writing the double means (VoxelGrid does); reprojection reads the packed forms.
  void pack() {
    xyz32.resize(4 * size_), rgb8.resize(size_);
    for (std::size_t i = 0; i < size_; ++i) {
      xyz32[4 * i] = float(x[i]), xyz32[4 * i + 1] = float(y[i]), xyz32[4 * i + 2] = float(z[i]), xyz32[4 * i + 3] = 0;
      rgb8[i] = pack_rgb(to_byte(r[i]), to_byte(g[i]), to_byte(b[i]));
    }
    packed_ = size_;
  }
  static std::uint8_t to_byte(double c) { return std::uint8_t(std::clamp(std::nearbyint(c * 255.0), 0.0, 255.0)); }

 private:
  std::size_t size_ = 0;
  std::size_t packed_ = 0;
};

class VoxelGrid {
 public:
  explicit VoxelGrid(double voxel_size) : voxel_size_(voxel_size) {
    require(std::isfinite(voxel_size) && voxel_size > 0, "voxel grid: voxel size must be positive, got ", voxel_size);
    for (int k = 0; k < 256; ++k) color_of_byte_[k] = double(float(k) / 255.0f);
  }

  double voxel_size() const { return voxel_size_; }

  // Room to sort clouds of up to `points` points without reallocating.
  void reserve(std::size_t points) { keys_.reserve(points), scratch_.reserve(points); }

  // Replaces `out` with the down-sampled `cloud` (empty in, empty out). `isa` picks the kernel (all
  // give the same bits); the default is the best this CPU runs. `pool` (optional) shares the sort
  // and the reduction.
  void down_sample(const PointCloud& cloud, VoxelCloud& out, Isa isa = cpu_features().best_isa(),
                   ThreadPool* pool = nullptr) {
    const std::size_t n = cloud.size();
    if (n == 0) {
      out.resize(0);
      return;
    }
    const kernels::VoxelGridKernels& isa_kernels = kernels::voxel_grid_kernels(isa);
    float lo[3], hi[3];
    bounds(cloud, lo, hi, isa_kernels);
    const double half = voxel_size_ * 0.5;
    const Eigen::Vector3d anchor = Eigen::Vector3d(lo[0], lo[1], lo[2]) - Eigen::Vector3d::Constant(half);
    out.anchor = anchor;
    // Indices are monotone in the coordinate, so the largest index is the maximum point's.
    const Eigen::Vector3d extent = voxel_index(Eigen::Vector3d(hi[0], hi[1], hi[2]), anchor);
    const int index_bits = bits_for(n - 1);
    const int z_bits = bits_for_index(extent.z()), y_bits = bits_for_index(extent.y());
    const int key_bits = bits_for_index(extent.x()) + y_bits + z_bits;
    require(key_bits + index_bits <= 64, "voxel grid: cloud extent of ", extent.x() + 1, "x", extent.y() + 1, "x",
            extent.z() + 1, " voxels with ", n, " points does not fit a 64-bit sort key; crop or use larger voxels");
    keys_.resize(n);
    scratch_.resize(n);
    const kernels::VoxelKeyLayout layout{anchor, voxel_size_, index_bits, y_bits + z_bits, z_bits};
    const auto make_keys =
        extent.maxCoeff() < isa_kernels.index_limit ? isa_kernels.make_keys : &kernels::make_voxel_keys_scalar;
    make_keys(cloud, layout, keys_.data());
    ThreadPool* sharing = n >= kPointsPerPart ? pool : nullptr;
    radix_sort(index_bits, key_bits, sharing);
    reduce(cloud, index_bits, out, sharing);
  }

 private:
  // floor((p - anchor) / voxel) per axis, in double, as Open3D.
  REMAPDP_EXACT_FLOAT Eigen::Vector3d voxel_index(const Eigen::Vector3d& p, const Eigen::Vector3d& anchor) const {
    REMAPDP_EXACT_FLOAT_BODY
    return {std::floor((p.x() - anchor.x()) / voxel_size_), std::floor((p.y() - anchor.y()) / voxel_size_),
            std::floor((p.z() - anchor.z()) / voxel_size_)};
  }

  static void bounds(const PointCloud& cloud, float lo[3], float hi[3], const kernels::VoxelGridKernels& isa_kernels) {
    const float* axes[3] = {cloud.x.data(), cloud.y.data(), cloud.z.data()};
    for (int a = 0; a < 3; ++a) isa_kernels.coordinate_bounds(axes[a], cloud.size(), lo[a], hi[a]);
  }
  // An index too large for 64 bits (or not finite) takes all 64, so the key check refuses it.
  static int bits_for_index(double max_index) {
    return max_index < 0x1p63 ? bits_for(std::uint64_t(max_index)) : 64;
  }
  static int bits_for(std::uint64_t max_value) {
    int bits = 0;
    while (bits < 64 && (max_value >> bits) != 0) ++bits;
    return bits;
  }

  // The digits of a sort on `count` bits: as few passes of at most kDigitBits as will do, of equal
  // width.
  struct Digits {
    int passes, bits;
    std::uint64_t mask;
    explicit Digits(int count)
        : passes((count + kDigitBits - 1) / kDigitBits),
          bits(passes == 0 ? 0 : (count + passes - 1) / passes),
          mask((std::uint64_t{1} << bits) - 1) {}
  };

  // Stable LSD radix sort of keys_ on bits [low, low + count), digits of at most kDigitBits, with
  // the keys in one contiguous part per pool thread (one part without a pool): per pass, each
  // part counts its digits, then scatters its keys after those of the parts before it, so the
  // order is stable and the same for any number of parts.
  void radix_sort(int low, int count, ThreadPool* pool) {
    const Digits digits(count);
    const std::size_t n = keys_.size(), parts = part_count(pool), buckets = std::size_t(1) << digits.bits;
    std::uint64_t* from = keys_.data();
    std::uint64_t* to = scratch_.data();
    histograms_.resize(parts * buckets);
    for (int pass = 0; pass < digits.passes; ++pass) {
      const int shift = low + pass * digits.bits;
      // By value, and each part's bounds computed once: the scatter's stores could alias anything
      // captured by reference, which the loops would then reload (a division per key).
      auto digit_of = [shift, mask = digits.mask](std::uint64_t key) { return std::size_t((key >> shift) & mask); };
      for_each_part(pool, [&](std::size_t t) {
        std::uint32_t* counts = histograms_.data() + t * buckets;
        std::fill(counts, counts + buckets, 0u);
        const std::uint64_t* const end = from + part_begin(t + 1, parts, n);
        for (const std::uint64_t* key = from + part_begin(t, parts, n); key < end; ++key) ++counts[digit_of(*key)];
      });
      std::uint32_t offset = 0;
      for (std::size_t d = 0; d < buckets; ++d)
        for (std::size_t t = 0; t < parts; ++t) {
          std::uint32_t& slot = histograms_[t * buckets + d];
          const std::uint32_t c = slot;
          slot = offset;
          offset += c;
        }
      for_each_part(pool, [&](std::size_t t) {
        std::uint32_t* offsets = histograms_.data() + t * buckets;
        std::uint64_t* const sorted = to;
        const std::uint64_t* const end = from + part_begin(t + 1, parts, n);
        for (const std::uint64_t* key = from + part_begin(t, parts, n); key < end; ++key)
          sorted[offsets[digit_of(*key)]++] = *key;
      });
      std::swap(from, to);
    }
    if (from != keys_.data()) std::copy(from, from + n, keys_.data());
  }

  static std::size_t part_count(const ThreadPool* pool) { return pool != nullptr ? std::size_t(pool->size()) : 1; }
  // fn(t) for each part t: on the pool's threads, or here for the one part without a pool.
  template <typename Fn>
  static void for_each_part(ThreadPool* pool, Fn&& fn) {
    if (pool != nullptr) pool->for_each_thread([&](int t, int) { fn(std::size_t(t)); });
    else fn(0);
  }
  static std::size_t part_begin(std::size_t part, std::size_t parts, std::size_t n) { return n * part / parts; }

  // One output point per run of equal keys, summing its points in input (= index) order. With a
  // pool, part t takes the runs that start in its share of the sorted keys.
  void reduce(const PointCloud& cloud, int index_bits, VoxelCloud& out, ThreadPool* pool) {
    const std::size_t n = keys_.size();
    const std::size_t parts = part_count(pool);
    run_starts_.resize(parts + 1);
    first_voxels_.resize(parts + 1);
    for (std::size_t t = 0; t <= parts; ++t) run_starts_[t] = first_run_at(part_begin(t, parts, n), index_bits);
    auto count_part = [&](std::size_t t) {
      first_voxels_[t + 1] = count_runs(run_starts_[t], run_starts_[t + 1], index_bits);
    };
    auto reduce_part = [&](std::size_t t) {
      reduce_runs(cloud, index_bits, run_starts_[t], run_starts_[t + 1], first_voxels_[t], out);
    };
    for_each_part(pool, count_part);
    first_voxels_[0] = 0;
    for (std::size_t t = 0; t < parts; ++t) first_voxels_[t + 1] += first_voxels_[t];
    out.resize(first_voxels_[parts]);
    for_each_part(pool, reduce_part);
    out.pack();
  }

  // The first sorted position at or after i where a run of equal voxel keys starts (n if none).
  std::size_t first_run_at(std::size_t i, int index_bits) const {
    const std::uint64_t* keys = keys_.data();
    while (i > 0 && i < keys_.size() && (keys[i] >> index_bits) == (keys[i - 1] >> index_bits)) ++i;
    return i;
  }

  // Runs that start in [begin, end), both run starts.
  std::size_t count_runs(std::size_t begin, std::size_t end, int index_bits) const {
    const std::uint64_t* keys = keys_.data();
    std::size_t runs = begin < end ? 1 : 0;
    for (std::size_t i = begin + 1; i < end; ++i) runs += (keys[i] >> index_bits) != (keys[i - 1] >> index_bits);
    return runs;
  }

  // The means of the runs in [begin, end) into out's voxels from `first_voxel` on.
  void reduce_runs(const PointCloud& cloud, int index_bits, std::size_t begin, std::size_t end, std::size_t first_voxel,
                   VoxelCloud& out) const {
    const std::uint64_t* keys = keys_.data();
    const std::uint64_t index_mask = index_bits == 0 ? 0 : (~std::uint64_t{0} >> (64 - index_bits));
    const std::size_t last = keys_.size() - 1;
    const float *X = cloud.x.data(), *Y = cloud.y.data(), *Z = cloud.z.data();
    const std::uint32_t* rgb = cloud.rgb.data();
    const double* color = color_of_byte_.data();
    double *OX = out.x.data(), *OY = out.y.data(), *OZ = out.z.data();
    double *OR = out.r.data(), *OG = out.g.data(), *OB = out.b.data();
    std::size_t v = first_voxel;
    while (begin < end) {
      const std::uint64_t key = keys[begin] >> index_bits;
      double sx = 0, sy = 0, sz = 0, sr = 0, sg = 0, sb = 0;
      std::size_t run_end = begin;
      for (; run_end < end && (keys[run_end] >> index_bits) == key; ++run_end) {
        // The points are visited in key order, i.e. scattered in memory: fetch ahead.
        const std::size_t ahead = keys[std::min(run_end + kPrefetchDistance, last)] & index_mask;
        __builtin_prefetch(X + ahead), __builtin_prefetch(Y + ahead), __builtin_prefetch(Z + ahead);
        __builtin_prefetch(rgb + ahead);
        const std::size_t p = keys[run_end] & index_mask;
        const std::uint32_t c = rgb[p];
        sx += X[p], sy += Y[p], sz += Z[p];
        sr += color[c & 0xff], sg += color[(c >> 8) & 0xff], sb += color[c >> 16];
      }
      const double count = double(run_end - begin);
      OX[v] = sx / count, OY[v] = sy / count, OZ[v] = sz / count;
      OR[v] = sr / count, OG[v] = sg / count, OB[v] = sb / count;
      ++v;
      begin = run_end;
    }
  }

  static constexpr std::size_t kPrefetchDistance = 16;
  static constexpr int kDigitBits = 12;  // 2 passes for the RoboTwin workspace (24-bit keys); 11 or 8 bits was slower
  static constexpr std::size_t kPointsPerPart = 16384;  // smaller clouds are not worth a pool's hand-off

  double voxel_size_;
  std::array<double, 256> color_of_byte_{};
  AlignedBuffer<std::uint64_t> keys_, scratch_;
  AlignedBuffer<std::uint32_t> histograms_;
  AlignedBuffer<std::size_t> run_starts_, first_voxels_;  // per part of the reduction, and its end
};

}  // namespace remapdp::geometry
