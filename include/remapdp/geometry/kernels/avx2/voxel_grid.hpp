// The voxel grid's kernels, AVX2: 8 coordinates' bounds, 4 points' keys at a time.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>

#include "remapdp/core/isa.hpp"
#include "remapdp/geometry/kernels/scalar/voxel_grid.hpp"
#include "remapdp/geometry/point_cloud.hpp"

#if defined(REMAPDP_X86)
namespace remapdp::geometry::kernels {

REMAPDP_X86_KERNELS_BEGIN
REMAPDP_TARGET_AVX2_EXACT_FLOAT inline void coordinate_bounds_avx2(const float* v, std::size_t n, float& lo,
                                                                   float& hi) {
  __m256 a = _mm256_set1_ps(v[0]), b = a;
  std::size_t i = 0;
  for (; i + 8 <= n; i += 8) {
    const __m256 x = _mm256_loadu_ps(v + i);
    a = _mm256_min_ps(a, x), b = _mm256_max_ps(b, x);
  }
  alignas(32) float lanes_lo[8], lanes_hi[8];
  _mm256_store_ps(lanes_lo, a), _mm256_store_ps(lanes_hi, b);
  lo = *std::min_element(lanes_lo, lanes_lo + 8), hi = *std::max_element(lanes_hi, lanes_hi + 8);
  for (; i < n; ++i) lo = std::min(lo, v[i]), hi = std::max(hi, v[i]);
}

// AVX2 converts doubles to 32-bit integers only: the table says which indices fit.
REMAPDP_TARGET_AVX2_EXACT_FLOAT inline __m256i axis_index_avx2(const float* p, __m256d anchor, __m256d voxel) {
  REMAPDP_EXACT_FLOAT_BODY
  const __m256d q = _mm256_div_pd(_mm256_sub_pd(_mm256_cvtps_pd(_mm_loadu_ps(p)), anchor), voxel);
  return _mm256_cvtepu32_epi64(_mm256_cvttpd_epi32(_mm256_floor_pd(q)));
}

REMAPDP_TARGET_AVX2_EXACT_FLOAT inline void make_voxel_keys_avx2(const PointCloud& cloud, const VoxelKeyLayout& k,
                                                                 std::uint64_t* keys) {
  REMAPDP_EXACT_FLOAT_BODY
  const std::size_t full = cloud.size() / 4 * 4;
  const __m256d voxel = _mm256_set1_pd(k.voxel);
  const __m256d ax = _mm256_set1_pd(k.anchor.x()), ay = _mm256_set1_pd(k.anchor.y()),
                az = _mm256_set1_pd(k.anchor.z());
  const __m128i x_shift = _mm_cvtsi32_si128(k.x_shift), y_shift = _mm_cvtsi32_si128(k.y_shift);
  const __m128i index_shift = _mm_cvtsi32_si128(k.index_bits);
  const __m256i step = _mm256_set1_epi64x(4);
  __m256i index = _mm256_setr_epi64x(0, 1, 2, 3);
  for (std::size_t i = 0; i < full; i += 4) {
    __m256i key = _mm256_sll_epi64(axis_index_avx2(cloud.x.data() + i, ax, voxel), x_shift);
    key = _mm256_or_si256(key, _mm256_sll_epi64(axis_index_avx2(cloud.y.data() + i, ay, voxel), y_shift));
    key = _mm256_or_si256(key, axis_index_avx2(cloud.z.data() + i, az, voxel));
    key = _mm256_or_si256(_mm256_sll_epi64(key, index_shift), index);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(keys + i), key);
    index = _mm256_add_epi64(index, step);
  }
  make_voxel_keys_from(full, cloud, k, keys);
}
REMAPDP_X86_KERNELS_END

}  // namespace remapdp::geometry::kernels
#endif
