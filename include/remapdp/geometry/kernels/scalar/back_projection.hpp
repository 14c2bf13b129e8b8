// Back-projection of RGB-D rows into world points (geometry/fusion.hpp), scalar reference.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

#include "remapdp/core/isa.hpp"
#include "remapdp/geometry/point_cloud.hpp"
#include "remapdp/geometry/rgbd_frame.hpp"
#include "remapdp/geometry/workspace_bounds.hpp"

namespace remapdp::geometry::kernels {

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
  const double* rays;     // (x / z, y / z) per pixel of a distorted camera (UndistortionMap), or null

  BackProjection(const RgbdFrame& frame, const WorkspaceBounds& bounds, const double* undistorted_rays = nullptr)
      : width(frame.intrinsics.width),
        height(frame.intrinsics.height),
        fx(frame.intrinsics.fx),
        fy(frame.intrinsics.fy),
        cx(frame.intrinsics.cx),
        cy(frame.intrinsics.cy),
        units_per_metre(float(1.0 / frame.depth.depth_scale)),
        bgr(frame.color.order == ChannelOrder::kBgr),
        rays(undistorted_rays) {
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c) m[r][c] = frame.world_from_camera.matrix()(r, c);
      lo[r] = float_at_or_above(bounds.min(r)), hi[r] = float_at_or_below(bounds.max(r));
    }
  }
};

// Pixels [u_begin, u_end) of row v; returns the new point count. A pinhole camera's x and y come
// from the pixel and K; a distorted camera's from its undistorted rays (k.rays).
template <bool kThroughRays>
REMAPDP_EXACT_FLOAT inline std::size_t back_project_pixels(const BackProjection& k, const RgbdFrame& frame, int v,
                                                           int u_begin, int u_end, PointCloud& cloud, std::size_t n) {
  REMAPDP_EXACT_FLOAT_BODY
  const std::uint8_t* rgb = frame.color.data + v * frame.color.row_stride;
  const bool is_u16 = frame.depth.format == DepthView::Format::kUint16;
  const double row_y = double(v) - k.cy;
  const double* row_rays = kThroughRays ? k.rays + 2 * std::size_t(v) * std::size_t(k.width) : nullptr;
  for (int u = u_begin; u < u_end; ++u) {
    const float z = is_u16 ? float(frame.depth.u16(v, u)) / k.units_per_metre : frame.depth.f32(v, u);
    if (!(z > 0) || !std::isfinite(z)) continue;
    const double zd = double(z);
    double x, y;
    if constexpr (kThroughRays) {
      x = row_rays[2 * u] * zd, y = row_rays[2 * u + 1] * zd;
    } else {
      x = (double(u) - k.cx) * zd / k.fx, y = row_y * zd / k.fy;
    }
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

// Pixels [u_begin, u_end) of a pinhole camera's row v. The SIMD kernels finish rows with it.
inline std::size_t back_project_span(const BackProjection& k, const RgbdFrame& frame, int v, int u_begin, int u_end,
                                     PointCloud& cloud, std::size_t n) {
  return back_project_pixels<false>(k, frame, v, u_begin, u_end, cloud, n);
}

// One row: the scalar reference.
inline std::size_t back_project_row_scalar(const BackProjection& k, const RgbdFrame& frame, int v, PointCloud& cloud,
                                           std::size_t n) {
  return back_project_span(k, frame, v, 0, k.width, cloud, n);
}

// One row of a distorted camera, through its undistorted rays (k.rays must be set).
inline std::size_t back_project_row_through_rays_scalar(const BackProjection& k, const RgbdFrame& frame, int v,
                                                        PointCloud& cloud, std::size_t n) {
  return back_project_pixels<true>(k, frame, v, 0, k.width, cloud, n);
}

}  // namespace remapdp::geometry::kernels
