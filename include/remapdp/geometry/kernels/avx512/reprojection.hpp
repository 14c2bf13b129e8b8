// The reprojector's kernels, AVX-512: 8 voxels, 8 pixels at a time.
#pragma once

#include <cstddef>
#include <cstdint>

#include "remapdp/core/isa.hpp"
#include "remapdp/geometry/camera.hpp"
#include "remapdp/geometry/kernels/scalar/reprojection.hpp"
#include "remapdp/geometry/voxel_grid.hpp"

#if defined(REMAPDP_X86)
namespace remapdp::geometry::kernels {

REMAPDP_X86_KERNELS_BEGIN
// dx a0 + dy a1 + dz a2, left to right.
REMAPDP_TARGET_AVX512_EXACT_FLOAT inline __m512d dot_avx512(__m512d dx, __m512d dy, __m512d dz, const double* a) {
  REMAPDP_EXACT_FLOAT_BODY
  const __m512d xy = _mm512_add_pd(_mm512_mul_pd(dx, _mm512_set1_pd(a[0])), _mm512_mul_pd(dy, _mm512_set1_pd(a[1])));
  return _mm512_add_pd(xy, _mm512_mul_pd(dz, _mm512_set1_pd(a[2])));
}

REMAPDP_TARGET_AVX512_EXACT_FLOAT inline void project_voxels_avx512(const VoxelCloud& cloud, const Projection& k,
                                                                    const ProjectedVoxels& out) {
  REMAPDP_EXACT_FLOAT_BODY
  const std::size_t full = cloud.size() / 8 * 8;
  const __m512d px0 = _mm512_set1_pd(k.position[0]), py0 = _mm512_set1_pd(k.position[1]),
                pz0 = _mm512_set1_pd(k.position[2]);
  const __m512d near = _mm512_set1_pd(VirtualCamera::kNearPlane), zero = _mm512_setzero_pd();
  const __m512d umin = _mm512_set1_pd(k.umin), vmax = _mm512_set1_pd(k.vmax);
  const __m512d u_range = _mm512_set1_pd(k.u_range), v_range = _mm512_set1_pd(k.v_range);
  const __m512d last_column = _mm512_set1_pd(k.last_column), last_row = _mm512_set1_pd(k.last_row);
  constexpr int kRound = _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC;
  for (std::size_t i = 0; i < full; i += 8) {
    const __m512d dx = _mm512_sub_pd(_mm512_loadu_pd(cloud.x.data() + i), px0);
    const __m512d dy = _mm512_sub_pd(_mm512_loadu_pd(cloud.y.data() + i), py0);
    const __m512d dz = _mm512_sub_pd(_mm512_loadu_pd(cloud.z.data() + i), pz0);
    const __m512d x = dot_avx512(dx, dy, dz, k.right), y = dot_avx512(dx, dy, dz, k.up),
                  z = dot_avx512(dx, dy, dz, k.forward);
    _mm512_storeu_pd(out.camera_z + i, z);
    __mmask8 keep = _mm512_cmp_pd_mask(z, near, _CMP_GT_OQ);
    const __m512d u = _mm512_div_pd(x, z), v = _mm512_div_pd(y, z);
    __m512d px =
        _mm512_roundscale_pd(_mm512_mul_pd(_mm512_div_pd(_mm512_sub_pd(u, umin), u_range), last_column), kRound);
    __m512d py = _mm512_roundscale_pd(_mm512_mul_pd(_mm512_div_pd(_mm512_sub_pd(vmax, v), v_range), last_row), kRound);
    if (k.discard) {
      keep &= _mm512_cmp_pd_mask(px, zero, _CMP_GE_OQ) & _mm512_cmp_pd_mask(px, last_column, _CMP_LE_OQ) &
              _mm512_cmp_pd_mask(py, zero, _CMP_GE_OQ) & _mm512_cmp_pd_mask(py, last_row, _CMP_LE_OQ);
    }
    px = _mm512_min_pd(_mm512_max_pd(px, zero), last_column);
    py = _mm512_min_pd(_mm512_max_pd(py, zero), last_row);
    const __m256i column = _mm512_mask_cvttpd_epi32(_mm256_set1_epi32(kDropped), keep, px);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(out.column + i), column);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(out.row + i), _mm512_cvttpd_epi32(py));
  }
  project_voxels_from(full, cloud, k, out);
}

REMAPDP_TARGET_AVX512_EXACT_FLOAT inline void best_of_windows_avx512(const double* depth, const std::uint32_t* winner,
                                                                     std::size_t step, int window, int width,
                                                                     double* out_depth, std::uint32_t* out_winner) {
  int x = 0;
  for (; x + 8 <= width; x += 8) {
    __m512d d = _mm512_loadu_pd(depth + x);
    __m256i w = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(winner + x));
    for (int k = 1; k < window; ++k) {
      const __m512d dk = _mm512_loadu_pd(depth + x + k * step);
      const __m256i wk = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(winner + x + k * step));
      const __mmask8 take = _mm512_cmp_pd_mask(dk, d, _CMP_LT_OQ) |
                            (_mm512_cmp_pd_mask(dk, d, _CMP_EQ_OQ) & _mm256_cmpgt_epu32_mask(wk, w));
      d = _mm512_mask_blend_pd(take, d, dk);
      w = _mm256_mask_blend_epi32(take, w, wk);
    }
    _mm512_storeu_pd(out_depth + x, d);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(out_winner + x), w);
  }
  best_of_windows_from(x, depth, winner, step, window, width, out_depth, out_winner);
}
REMAPDP_X86_KERNELS_END

}  // namespace remapdp::geometry::kernels
#endif
