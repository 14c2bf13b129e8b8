// Back-projection of RGB-D rows, AVX-512: 16 pixels at a time.
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>

#include "remapdp/core/isa.hpp"
#include "remapdp/geometry/kernels/scalar/back_projection.hpp"
#include "remapdp/geometry/point_cloud.hpp"
#include "remapdp/geometry/rgbd_frame.hpp"

#if defined(REMAPDP_X86)
namespace remapdp::geometry::kernels {

REMAPDP_X86_KERNELS_BEGIN
// (m0 x + m1 y) + m2 z + m3 on 8 doubles, rounded to float32: the scalar code's order of operations.
REMAPDP_TARGET_AVX512_EXACT_FLOAT inline __m256 world_coordinate_avx512(const double* m, __m512d x, __m512d y, __m512d z) {
  REMAPDP_EXACT_FLOAT_BODY
  __m512d w = _mm512_add_pd(_mm512_mul_pd(_mm512_set1_pd(m[0]), x), _mm512_mul_pd(_mm512_set1_pd(m[1]), y));
  w = _mm512_add_pd(w, _mm512_mul_pd(_mm512_set1_pd(m[2]), z));
  return _mm512_cvtpd_ps(_mm512_add_pd(w, _mm512_set1_pd(m[3])));
}

// One row, 16 pixels at a time with compressed stores; bit-identical to back_project_span.
REMAPDP_TARGET_AVX512_EXACT_FLOAT inline std::size_t back_project_row_avx512(const BackProjection& k, const RgbdFrame& frame,
                                                                      int v, PointCloud& cloud, std::size_t n) {
  REMAPDP_EXACT_FLOAT_BODY
  const std::uint8_t* rgb = frame.color.data + v * frame.color.row_stride;
  const auto* depth_row = static_cast<const std::uint8_t*>(frame.depth.data) + v * frame.depth.row_stride;
  const bool is_u16 = frame.depth.format == DepthView::Format::kUint16;
  const __m512 lanes = _mm512_setr_ps(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  const __m512i byte_offsets =
      _mm512_mullo_epi32(_mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15), _mm512_set1_epi32(3));
  // Swaps bytes 0 and 2 of each 32-bit lane (BGR -> RGB) and clears byte 3.
  const __m512i swap = _mm512_set4_epi32(int(0x800c0d0eu), int(0x8008090au), int(0x80040506u), int(0x80000102u));
  const __m512i keep_three = _mm512_set1_epi32(0x00ffffff);
  const __m512d row_y = _mm512_set1_pd(double(v) - k.cy);
  const __m512d cx = _mm512_set1_pd(k.cx), fx = _mm512_set1_pd(k.fx), fy = _mm512_set1_pd(k.fy);
  const __m512 units = _mm512_set1_ps(k.units_per_metre), zero = _mm512_setzero_ps();
  const __m512 infinity = _mm512_set1_ps(std::numeric_limits<float>::infinity());
  // The colour gather reads 4 bytes per pixel, so the last pixel of a row is left to the scalar code.
  int u = 0;
  for (; u + 16 < k.width; u += 16) {
    __m512 z;
    if (is_u16) {
      const __m256i d = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(depth_row + 2 * u));
      z = _mm512_div_ps(_mm512_cvtepi32_ps(_mm512_cvtepu16_epi32(d)), units);
    } else {
      z = _mm512_loadu_ps(reinterpret_cast<const float*>(depth_row) + u);
    }
    __mmask16 keep = _mm512_cmp_ps_mask(z, zero, _CMP_GT_OQ) & _mm512_cmp_ps_mask(z, infinity, _CMP_LT_OQ);
    if (keep == 0) continue;
    const __m512 column = _mm512_add_ps(_mm512_set1_ps(float(u)), lanes);
    __m512 world[3];
    for (int half = 0; half < 2; ++half) {
      const __m512d ud = _mm512_cvtps_pd(half ? _mm512_extractf32x8_ps(column, 1) : _mm512_castps512_ps256(column));
      const __m512d zd = _mm512_cvtps_pd(half ? _mm512_extractf32x8_ps(z, 1) : _mm512_castps512_ps256(z));
      const __m512d xd = _mm512_div_pd(_mm512_mul_pd(_mm512_sub_pd(ud, cx), zd), fx);
      const __m512d yd = _mm512_div_pd(_mm512_mul_pd(row_y, zd), fy);
      for (int r = 0; r < 3; ++r) {
        const __m256 w = world_coordinate_avx512(k.m[r], xd, yd, zd);
        world[r] = half ? _mm512_insertf32x8(world[r], w, 1) : _mm512_castps256_ps512(w);
      }
    }
    for (int r = 0; r < 3; ++r) {
      keep &= _mm512_cmp_ps_mask(world[r], _mm512_set1_ps(k.lo[r]), _CMP_GE_OQ) &
              _mm512_cmp_ps_mask(world[r], _mm512_set1_ps(k.hi[r]), _CMP_LE_OQ);
    }
    __m512i color = _mm512_i32gather_epi32(byte_offsets, rgb + 3 * u, 1);
    color = k.bgr ? _mm512_shuffle_epi8(color, swap) : _mm512_and_si512(color, keep_three);
    _mm512_mask_compressstoreu_ps(cloud.x.data() + n, keep, world[0]);
    _mm512_mask_compressstoreu_ps(cloud.y.data() + n, keep, world[1]);
    _mm512_mask_compressstoreu_ps(cloud.z.data() + n, keep, world[2]);
    _mm512_mask_compressstoreu_epi32(cloud.rgb.data() + n, keep, color);
    n += std::size_t(__builtin_popcount(keep));
  }
  return back_project_span(k, frame, v, u, k.width, cloud, n);
}
REMAPDP_X86_KERNELS_END

}  // namespace remapdp::geometry::kernels
#endif
