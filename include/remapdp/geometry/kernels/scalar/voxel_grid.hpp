// The voxel grid's kernels, scalar reference: a coordinate's bounds and the points' sort keys.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include <Eigen/Core>

#include "remapdp/core/isa.hpp"
#include "remapdp/geometry/point_cloud.hpp"

namespace remapdp::geometry::kernels {

// A point's sort key: (ix << x_shift | iy << y_shift | iz) << index_bits | point index.
struct VoxelKeyLayout {
  Eigen::Vector3d anchor;
  double voxel;
  int index_bits, x_shift, y_shift;
};

// The minimum and maximum of v[0, n), n > 0.
inline void coordinate_bounds_scalar(const float* v, std::size_t n, float& lo, float& hi) {
  lo = hi = v[0];
  for (std::size_t i = 1; i < n; ++i) lo = std::min(lo, v[i]), hi = std::max(hi, v[i]);
}

// The keys of points [begin, cloud.size()): the SIMD kernels finish with it.
REMAPDP_EXACT_FLOAT inline void make_voxel_keys_from(std::size_t begin, const PointCloud& cloud,
                                                     const VoxelKeyLayout& k, std::uint64_t* keys) {
  REMAPDP_EXACT_FLOAT_BODY
  for (std::size_t i = begin; i < cloud.size(); ++i) {
    const std::uint64_t ix = std::uint64_t(std::floor((double(cloud.x[i]) - k.anchor.x()) / k.voxel));
    const std::uint64_t iy = std::uint64_t(std::floor((double(cloud.y[i]) - k.anchor.y()) / k.voxel));
    const std::uint64_t iz = std::uint64_t(std::floor((double(cloud.z[i]) - k.anchor.z()) / k.voxel));
    keys[i] = ((ix << k.x_shift | iy << k.y_shift | iz) << k.index_bits) | i;
  }
}

inline void make_voxel_keys_scalar(const PointCloud& cloud, const VoxelKeyLayout& k, std::uint64_t* keys) {
  make_voxel_keys_from(0, cloud, k, keys);
}

}  // namespace remapdp::geometry::kernels
