// Multi-camera fusion: back-project RGB-D frames into one coloured world cloud, cropped to the
// workspace, with the published arithmetic (published-semantics.md §1).
//
// Per pixel (u, v) with depth d, as the published numpy code computes it: z = d / (1 / depth_scale)
// in float32 (so millimetres give exactly d / 1000); x = (u - cx) * z / fx and y = (v - cy) * z / fy
// in double (an integer pixel minus a float64 intrinsic). Pixels with z <= 0 or non-finite z are
// dropped. The world point is world_from_camera * (x, y, z) in double, each coordinate summed left
// to right, rounded to float32.
// Points come out camera by camera, row-major within a camera (the order Open3D averages in).
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include <Eigen/Core>

#include "remapdp/core/isa.hpp"
#include "remapdp/geometry/point_cloud.hpp"
#include "remapdp/geometry/rgbd_frame.hpp"
#include "remapdp/geometry/workspace_bounds.hpp"

namespace remapdp::geometry {

namespace detail {

// The float32 bounds a float32 value passes exactly when its double passes [lo, hi].
inline float float_at_or_above(double lo) {
  const float f = float(lo);
  return double(f) < lo ? std::nextafter(f, std::numeric_limits<float>::infinity()) : f;
}
inline float float_at_or_below(double hi) {
  const float f = float(hi);
  return double(f) > hi ? std::nextafter(f, -std::numeric_limits<float>::infinity()) : f;
}

// The per-frame constants of back-projection, in the precisions the published code uses.
struct BackProjection {
  int width, height;
  double fx, fy, cx, cy;
  float units_per_metre;  // 1 / depth_scale in float32: millimetres give exactly d / 1000
  double m[3][4];         // world_from_camera
  float lo[3], hi[3];     // workspace bounds as float32 values that compare like the double bounds
  bool bgr;

  BackProjection(const RgbdFrame& frame, const WorkspaceBounds& bounds)
      : width(frame.intrinsics.width),
        height(frame.intrinsics.height),
        fx(frame.intrinsics.fx),
        fy(frame.intrinsics.fy),
        cx(frame.intrinsics.cx),
        cy(frame.intrinsics.cy),
        units_per_metre(float(1.0 / frame.depth.depth_scale)),
        bgr(frame.color.order == ChannelOrder::kBgr) {
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c) m[r][c] = frame.world_from_camera.matrix()(r, c);
      lo[r] = float_at_or_above(bounds.min(r)), hi[r] = float_at_or_below(bounds.max(r));
    }
  }
};

// Pixels [u_begin, u_end) of row v; returns the new point count. The scalar reference.
REMAPDP_EXACT_FLOAT inline std::size_t back_project_span(const BackProjection& k, const RgbdFrame& frame, int v,
                                                         int u_begin, int u_end, PointCloud& cloud, std::size_t n) {
  REMAPDP_EXACT_FLOAT_BODY
  const std::uint8_t* rgb = frame.color.data + v * frame.color.row_stride;
  const bool is_u16 = frame.depth.format == DepthView::Format::kUint16;
  const double row_y = double(v) - k.cy;
  for (int u = u_begin; u < u_end; ++u) {
    const float z = is_u16 ? float(frame.depth.u16(v, u)) / k.units_per_metre : frame.depth.f32(v, u);
    if (!(z > 0) || !std::isfinite(z)) continue;
    const double zd = double(z), x = (double(u) - k.cx) * zd / k.fx, y = row_y * zd / k.fy;
    const float wx = float(k.m[0][0] * x + k.m[0][1] * y + k.m[0][2] * zd + k.m[0][3]);
    const float wy = float(k.m[1][0] * x + k.m[1][1] * y + k.m[1][2] * zd + k.m[1][3]);
    const float wz = float(k.m[2][0] * x + k.m[2][1] * y + k.m[2][2] * zd + k.m[2][3]);
    if (!(wx >= k.lo[0] && wx <= k.hi[0] && wy >= k.lo[1] && wy <= k.hi[1] && wz >= k.lo[2] && wz <= k.hi[2])) continue;
    const std::uint8_t* c = rgb + 3 * u;
    cloud.x[n] = wx, cloud.y[n] = wy, cloud.z[n] = wz;
    cloud.rgb[n] = k.bgr ? pack_rgb(c[2], c[1], c[0]) : pack_rgb(c[0], c[1], c[2]);
    ++n;
  }
  return n;
}

#ifdef REMAPDP_X86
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
#endif

// Appends the points of `frame` inside `bounds` to `cloud`, whose capacity is already enough.
inline void back_project_into(const RgbdFrame& frame, const WorkspaceBounds& bounds, PointCloud& cloud, Isa isa) {
  const BackProjection k(frame, bounds);
  std::size_t n = cloud.size();
  for (int v = 0; v < k.height; ++v) {
#ifdef REMAPDP_X86
    if (isa == Isa::kAvx512) {
      n = back_project_row_avx512(k, frame, v, cloud, n);
      continue;
    }
    if (isa == Isa::kAvx2) {
      n = back_project_row_avx2(k, frame, v, cloud, n);
      continue;
    }
#endif
    n = back_project_span(k, frame, v, 0, k.width, cloud, n);
  }
  cloud.set_size(n);
}

}  // namespace detail

// Replaces `cloud` with the points of all `frames` inside `bounds` (pass WorkspaceBounds::everywhere()
// for no crop). Reuses the cloud's storage: after the first call with frames of a given size this
// does not allocate.
// `isa` picks the kernel (all give the same bits); the default is the best this CPU runs.
inline void fuse_frames(const std::vector<RgbdFrame>& frames, const WorkspaceBounds& bounds, PointCloud& cloud,
                        Isa isa = cpu_features().best_isa()) {
  std::size_t pixels = 0;
  for (const RgbdFrame& frame : frames) {
    frame.validate();
    pixels += std::size_t(frame.intrinsics.width) * std::size_t(frame.intrinsics.height);
  }
  cloud.clear();
  cloud.reserve(pixels);
  for (const RgbdFrame& frame : frames) detail::back_project_into(frame, bounds, cloud, isa);
}

// Keeps, in order, the points of `cloud` inside `bounds`.
inline void crop_to_workspace(PointCloud& cloud, const WorkspaceBounds& bounds) {
  std::size_t kept = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (!bounds.contains(cloud.x[i], cloud.y[i], cloud.z[i])) continue;
    cloud.x[kept] = cloud.x[i], cloud.y[kept] = cloud.y[i], cloud.z[kept] = cloud.z[i];
    cloud.rgb[kept] = cloud.rgb[i];
    ++kept;
  }
  cloud.set_size(kept);
}

}  // namespace remapdp::geometry
