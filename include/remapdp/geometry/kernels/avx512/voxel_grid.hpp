// The voxel grid's kernels, AVX-512: 16 coordinates' bounds, 8 points' keys at a time.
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
REMAPDP_TARGET_AVX512_EXACT_FLOAT inline void coordinate_bounds_avx512(const float* v, std::size_t n, float& lo,
                                                                       float& hi) {
  __m512 a = _mm512_set1_ps(v[0]), b = a;
  std::size_t i = 0;
  for (; i + 16 <= n; i += 16) {
    const __m512 x = _mm512_loadu_ps(v + i);
    a = _mm512_min_ps(a, x), b = _mm512_max_ps(b, x);
  }
  lo = _mm512_reduce_min_ps(a), hi = _mm512_reduce_max_ps(b);
  for (; i < n; ++i) lo = std::min(lo, v[i]), hi = std::max(hi, v[i]);
}

REMAPDP_TARGET_AVX512_EXACT_FLOAT inline __m512i axis_index_avx512(const float* p, __m512d anchor, __m512d voxel) {
  REMAPDP_EXACT_FLOAT_BODY
  const __m512d q = _mm512_div_pd(_mm512_sub_pd(_mm512_cvtps_pd(_mm256_loadu_ps(p)), anchor), voxel);
  return _mm512_cvttpd_epu64(_mm512_roundscale_pd(q, _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC));
}

REMAPDP_TARGET_AVX512_EXACT_FLOAT inline void make_voxel_keys_avx512(const PointCloud& cloud,
                                                                     const VoxelKeyLayout& k, std::uint64_t* keys) {
  REMAPDP_EXACT_FLOAT_BODY
  const std::size_t full = cloud.size() / 8 * 8;
  const __m512d voxel = _mm512_set1_pd(k.voxel);
  const __m512d ax = _mm512_set1_pd(k.anchor.x()), ay = _mm512_set1_pd(k.anchor.y()),
                az = _mm512_set1_pd(k.anchor.z());
  const __m512i x_shift = _mm512_set1_epi64(k.x_shift), y_shift = _mm512_set1_epi64(k.y_shift);
  const __m512i index_shift = _mm512_set1_epi64(k.index_bits), step = _mm512_set1_epi64(8);
  __m512i index = _mm512_setr_epi64(0, 1, 2, 3, 4, 5, 6, 7);
  for (std::size_t i = 0; i < full; i += 8) {
    __m512i key = _mm512_sllv_epi64(axis_index_avx512(cloud.x.data() + i, ax, voxel), x_shift);
    key = _mm512_or_si512(key, _mm512_sllv_epi64(axis_index_avx512(cloud.y.data() + i, ay, voxel), y_shift));
    key = _mm512_or_si512(key, axis_index_avx512(cloud.z.data() + i, az, voxel));
    _mm512_storeu_si512(keys + i, _mm512_or_si512(_mm512_sllv_epi64(key, index_shift), index));
    index = _mm512_add_epi64(index, step);
  }
  make_voxel_keys_from(full, cloud, k, keys);
}
REMAPDP_X86_KERNELS_END

}  // namespace remapdp::geometry::kernels
#endif
