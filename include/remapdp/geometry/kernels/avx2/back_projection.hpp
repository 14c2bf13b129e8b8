// Back-projection of RGB-D rows, AVX2: 8 pixels at a time.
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
// For each 8-bit mask, the lanes of its set bits packed to the front: AVX2 has no compressed
// store, so a row kernel permutes its kept pixels to the front of a vector and stores all 8.
struct KeptLanes {
  std::int32_t lanes[256][8];
};
constexpr KeptLanes make_kept_lanes() {
  KeptLanes table{};
  for (int mask = 0; mask < 256; ++mask) {
    int kept = 0;
    for (int lane = 0; lane < 8; ++lane)
      if ((mask >> lane) & 1) table.lanes[mask][kept++] = lane;
  }
  return table;
}
inline constexpr KeptLanes kKeptLanes = make_kept_lanes();

// (m0 x + m1 y) + m2 z + m3 on 4 doubles, rounded to float32: the scalar code's order of operations.
REMAPDP_TARGET_AVX2_EXACT_FLOAT inline __m128 world_coordinate_avx2(const double* m, __m256d x, __m256d y, __m256d z) {
  REMAPDP_EXACT_FLOAT_BODY
  __m256d w = _mm256_add_pd(_mm256_mul_pd(_mm256_set1_pd(m[0]), x), _mm256_mul_pd(_mm256_set1_pd(m[1]), y));
  w = _mm256_add_pd(w, _mm256_mul_pd(_mm256_set1_pd(m[2]), z));
  return _mm256_cvtpd_ps(_mm256_add_pd(w, _mm256_set1_pd(m[3])));
}

// One row, 8 pixels at a time; bit-identical to back_project_span. Each step stores all 8 lanes
// from the point count on, which stays within the capacity: every pixel up to the step's last,
// never the row's last, could have given a point.
REMAPDP_TARGET_AVX2_EXACT_FLOAT inline std::size_t back_project_row_avx2(const BackProjection& k, const RgbdFrame& frame,
                                                                  int v, PointCloud& cloud, std::size_t n) {
  REMAPDP_EXACT_FLOAT_BODY
  const std::uint8_t* rgb = frame.color.data + v * frame.color.row_stride;
  const auto* depth_row = static_cast<const std::uint8_t*>(frame.depth.data) + v * frame.depth.row_stride;
  const bool is_u16 = frame.depth.format == DepthView::Format::kUint16;
  const __m256 lanes = _mm256_setr_ps(0, 1, 2, 3, 4, 5, 6, 7);
  const __m256i byte_offsets = _mm256_setr_epi32(0, 3, 6, 9, 12, 15, 18, 21);
  // Swaps bytes 0 and 2 of each 32-bit lane (BGR -> RGB) and clears byte 3.
  const __m256i swap = _mm256_setr_epi32(int(0x80000102u), int(0x80040506u), int(0x8008090au), int(0x800c0d0eu),
                                         int(0x80000102u), int(0x80040506u), int(0x8008090au), int(0x800c0d0eu));
  const __m256i keep_three = _mm256_set1_epi32(0x00ffffff);
  const __m256d row_y = _mm256_set1_pd(double(v) - k.cy);
  const __m256d cx = _mm256_set1_pd(k.cx), fx = _mm256_set1_pd(k.fx), fy = _mm256_set1_pd(k.fy);
  const __m256 units = _mm256_set1_ps(k.units_per_metre), zero = _mm256_setzero_ps();
  const __m256 infinity = _mm256_set1_ps(std::numeric_limits<float>::infinity());
  // The colour gather reads 4 bytes per pixel, so the last pixel of a row is left to the scalar code.
  int u = 0;
  for (; u + 8 < k.width; u += 8) {
    __m256 z;
    if (is_u16) {
      const __m128i d = _mm_loadu_si128(reinterpret_cast<const __m128i*>(depth_row + 2 * u));
      z = _mm256_div_ps(_mm256_cvtepi32_ps(_mm256_cvtepu16_epi32(d)), units);
    } else {
      z = _mm256_loadu_ps(reinterpret_cast<const float*>(depth_row) + u);
    }
    __m256 keep = _mm256_and_ps(_mm256_cmp_ps(z, zero, _CMP_GT_OQ), _mm256_cmp_ps(z, infinity, _CMP_LT_OQ));
    if (_mm256_movemask_ps(keep) == 0) continue;
    const __m256 column = _mm256_add_ps(_mm256_set1_ps(float(u)), lanes);
    __m128 halves[3][2];
    for (int half = 0; half < 2; ++half) {
      const __m256d ud = _mm256_cvtps_pd(half ? _mm256_extractf128_ps(column, 1) : _mm256_castps256_ps128(column));
      const __m256d zd = _mm256_cvtps_pd(half ? _mm256_extractf128_ps(z, 1) : _mm256_castps256_ps128(z));
      const __m256d xd = _mm256_div_pd(_mm256_mul_pd(_mm256_sub_pd(ud, cx), zd), fx);
      const __m256d yd = _mm256_div_pd(_mm256_mul_pd(row_y, zd), fy);
      for (int r = 0; r < 3; ++r) halves[r][half] = world_coordinate_avx2(k.m[r], xd, yd, zd);
    }
    __m256 world[3];
    for (int r = 0; r < 3; ++r) {
      world[r] = _mm256_set_m128(halves[r][1], halves[r][0]);
      keep = _mm256_and_ps(keep, _mm256_and_ps(_mm256_cmp_ps(world[r], _mm256_set1_ps(k.lo[r]), _CMP_GE_OQ),
                                               _mm256_cmp_ps(world[r], _mm256_set1_ps(k.hi[r]), _CMP_LE_OQ)));
    }
    const int kept = _mm256_movemask_ps(keep);
    __m256i color = _mm256_i32gather_epi32(reinterpret_cast<const int*>(rgb + 3 * u), byte_offsets, 1);
    color = k.bgr ? _mm256_shuffle_epi8(color, swap) : _mm256_and_si256(color, keep_three);
    const __m256i to_front = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(kKeptLanes.lanes[kept]));
    _mm256_storeu_ps(cloud.x.data() + n, _mm256_permutevar8x32_ps(world[0], to_front));
    _mm256_storeu_ps(cloud.y.data() + n, _mm256_permutevar8x32_ps(world[1], to_front));
    _mm256_storeu_ps(cloud.z.data() + n, _mm256_permutevar8x32_ps(world[2], to_front));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(cloud.rgb.data() + n), _mm256_permutevar8x32_epi32(color, to_front));
    n += std::size_t(__builtin_popcount(unsigned(kept)));
  }
  return back_project_span(k, frame, v, u, k.width, cloud, n);
}
REMAPDP_X86_KERNELS_END

}  // namespace remapdp::geometry::kernels
#endif
