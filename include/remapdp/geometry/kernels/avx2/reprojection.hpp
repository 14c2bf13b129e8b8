// The reprojector's kernels, AVX2: 4 voxels, 4 pixels at a time.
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
REMAPDP_TARGET_AVX2_EXACT_FLOAT inline __m256d dot_avx2(__m256d dx, __m256d dy, __m256d dz, const double* a) {
  REMAPDP_EXACT_FLOAT_BODY
  const __m256d xy = _mm256_add_pd(_mm256_mul_pd(dx, _mm256_set1_pd(a[0])), _mm256_mul_pd(dy, _mm256_set1_pd(a[1])));
  return _mm256_add_pd(xy, _mm256_mul_pd(dz, _mm256_set1_pd(a[2])));
}

// The low 32 bits of each of four 64-bit lanes (a comparison's all-ones or zero).
REMAPDP_TARGET_AVX2_EXACT_FLOAT inline __m128i low_halves_avx2(__m256d lanes) {
  const __m256i even = _mm256_setr_epi32(0, 2, 4, 6, 0, 0, 0, 0);
  return _mm256_castsi256_si128(_mm256_permutevar8x32_epi32(_mm256_castpd_si256(lanes), even));
}

REMAPDP_TARGET_AVX2_EXACT_FLOAT inline void project_voxels_avx2(const VoxelCloud& cloud, const Projection& k,
                                                                const ProjectedVoxels& out) {
  REMAPDP_EXACT_FLOAT_BODY
  const std::size_t full = cloud.size() / 4 * 4;
  const __m256d px0 = _mm256_set1_pd(k.position[0]), py0 = _mm256_set1_pd(k.position[1]),
                pz0 = _mm256_set1_pd(k.position[2]);
  const __m256d near = _mm256_set1_pd(VirtualCamera::kNearPlane), zero = _mm256_setzero_pd();
  const __m256d umin = _mm256_set1_pd(k.umin), vmax = _mm256_set1_pd(k.vmax);
  const __m256d u_range = _mm256_set1_pd(k.u_range), v_range = _mm256_set1_pd(k.v_range);
  const __m256d last_column = _mm256_set1_pd(k.last_column), last_row = _mm256_set1_pd(k.last_row);
  const __m128i dropped = _mm_set1_epi32(kDropped);
  constexpr int kRound = _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC;
  for (std::size_t i = 0; i < full; i += 4) {
    const __m256d dx = _mm256_sub_pd(_mm256_loadu_pd(cloud.x.data() + i), px0);
    const __m256d dy = _mm256_sub_pd(_mm256_loadu_pd(cloud.y.data() + i), py0);
    const __m256d dz = _mm256_sub_pd(_mm256_loadu_pd(cloud.z.data() + i), pz0);
    const __m256d x = dot_avx2(dx, dy, dz, k.right), y = dot_avx2(dx, dy, dz, k.up),
                  z = dot_avx2(dx, dy, dz, k.forward);
    _mm256_storeu_pd(out.camera_z + i, z);
    __m256d keep = _mm256_cmp_pd(z, near, _CMP_GT_OQ);
    const __m256d u = _mm256_div_pd(x, z), v = _mm256_div_pd(y, z);
    __m256d px = _mm256_round_pd(_mm256_mul_pd(_mm256_div_pd(_mm256_sub_pd(u, umin), u_range), last_column), kRound);
    __m256d py = _mm256_round_pd(_mm256_mul_pd(_mm256_div_pd(_mm256_sub_pd(vmax, v), v_range), last_row), kRound);
    if (k.discard) {
      const __m256d column_in =
          _mm256_and_pd(_mm256_cmp_pd(px, zero, _CMP_GE_OQ), _mm256_cmp_pd(px, last_column, _CMP_LE_OQ));
      const __m256d row_in =
          _mm256_and_pd(_mm256_cmp_pd(py, zero, _CMP_GE_OQ), _mm256_cmp_pd(py, last_row, _CMP_LE_OQ));
      keep = _mm256_and_pd(keep, _mm256_and_pd(column_in, row_in));
    }
    // max then min, in this operand order, as clamped_pixel: NaN lands on 0.
    px = _mm256_min_pd(_mm256_max_pd(px, zero), last_column);
    py = _mm256_min_pd(_mm256_max_pd(py, zero), last_row);
    const __m128i column = _mm_blendv_epi8(dropped, _mm256_cvttpd_epi32(px), low_halves_avx2(keep));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(out.column + i), column);
    _mm_storeu_si128(reinterpret_cast<__m128i*>(out.row + i), _mm256_cvttpd_epi32(py));
  }
  project_voxels_from(full, cloud, k, out);
}

// AVX2 compares 32-bit integers signed only: flipping the sign bits of both winners orders them
// unsigned.
REMAPDP_TARGET_AVX2_EXACT_FLOAT inline void best_of_windows_avx2(const double* depth, const std::uint32_t* winner,
                                                                 std::size_t step, int window, int width,
                                                                 double* out_depth, std::uint32_t* out_winner) {
  const __m128i sign = _mm_set1_epi32(std::int32_t(0x80000000u));
  int x = 0;
  for (; x + 4 <= width; x += 4) {
    __m256d d = _mm256_loadu_pd(depth + x);
    __m128i w = _mm_loadu_si128(reinterpret_cast<const __m128i*>(winner + x));
    for (int k = 1; k < window; ++k) {
      const __m256d dk = _mm256_loadu_pd(depth + x + k * step);
      const __m128i wk = _mm_loadu_si128(reinterpret_cast<const __m128i*>(winner + x + k * step));
      const __m128i later = _mm_cmpgt_epi32(_mm_xor_si128(wk, sign), _mm_xor_si128(w, sign));
      const __m128i nearer = low_halves_avx2(_mm256_cmp_pd(dk, d, _CMP_LT_OQ));
      const __m128i tie = low_halves_avx2(_mm256_cmp_pd(dk, d, _CMP_EQ_OQ));
      const __m128i take = _mm_or_si128(nearer, _mm_and_si128(tie, later));
      d = _mm256_blendv_pd(d, dk, _mm256_castsi256_pd(_mm256_cvtepi32_epi64(take)));
      w = _mm_blendv_epi8(w, wk, take);
    }
    _mm256_storeu_pd(out_depth + x, d);
    _mm_storeu_si128(reinterpret_cast<__m128i*>(out_winner + x), w);
  }
  best_of_windows_from(x, depth, winner, step, window, width, out_depth, out_winner);
}
REMAPDP_X86_KERNELS_END

}  // namespace remapdp::geometry::kernels
#endif
