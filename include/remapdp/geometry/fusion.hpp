// Multi-camera fusion: back-project RGB-D frames into one coloured world cloud, cropped to the
// workspace, with the published arithmetic (REFERENCE.md 1.1-1.2).
//
// Per pixel (u, v) with depth d, in float32 as the published numpy code: z = d / (1 / depth_scale)
// (so millimetres give exactly d / 1000), x = (u - cx) * z / fx, y = (v - cy) * z / fy, with K in
// float32. Pixels with z <= 0 or non-finite z are dropped. The world point is
// world_from_camera * (x, y, z) in double, each coordinate summed left to right, rounded to float32.
// Points come out camera by camera, row-major within a camera (the order Open3D averages in).
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include <Eigen/Core>

#include "remapdp/geometry/exact_float.hpp"
#include "remapdp/geometry/point_cloud.hpp"
#include "remapdp/geometry/rgbd_frame.hpp"

namespace remapdp::geometry {

// An axis-aligned box of the world, bounds inclusive. Points are float32, so the bounds are compared
// as float32 (numpy compares a float32 array with a Python float in float32 too).
struct WorkspaceBounds {
  Eigen::Vector3d min = Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());
  Eigen::Vector3d max = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());

  static WorkspaceBounds everywhere() { return {}; }
  // The published RoboTwin workspace: x in [-0.6, 0.6], y in [-0.5, 0.38], z in [0.6, 1.5] metres.
  static WorkspaceBounds robotwin() { return {{-0.6, -0.5, 0.6}, {0.6, 0.38, 1.5}}; }

  bool contains(float x, float y, float z) const {
    return x >= float(min.x()) && x <= float(max.x()) && y >= float(min.y()) && y <= float(max.y()) &&
           z >= float(min.z()) && z <= float(max.z());
  }
};

namespace detail {

// Appends the points of `frame` inside `bounds` to `cloud`, whose capacity is already enough.
REMAPDP_EXACT_FLOAT inline void back_project_into(const RgbdFrame& frame, const WorkspaceBounds& bounds,
                                                  PointCloud& cloud) {
  REMAPDP_EXACT_FLOAT_BODY
  const int width = frame.intrinsics.width, height = frame.intrinsics.height;
  const float fx = float(frame.intrinsics.fx), fy = float(frame.intrinsics.fy);
  const float cx = float(frame.intrinsics.cx), cy = float(frame.intrinsics.cy);
  const float units_per_metre = float(1.0 / frame.depth.depth_scale);
  const Eigen::Matrix4d& m = frame.world_from_camera.matrix();
  const int red = frame.color.order == ChannelOrder::kRgb ? 0 : 2;
  std::size_t n = cloud.size();
  float *X = cloud.x.data(), *Y = cloud.y.data(), *Z = cloud.z.data();
  std::uint8_t *R = cloud.r.data(), *G = cloud.g.data(), *B = cloud.b.data();
  const bool is_u16 = frame.depth.format == DepthView::Format::kUint16;
  for (int v = 0; v < height; ++v) {
    const std::uint8_t* rgb = frame.color.data + v * frame.color.row_stride;
    const float row_y = float(v) - cy;
    for (int u = 0; u < width; ++u) {
      const float z = is_u16 ? float(frame.depth.u16(v, u)) / units_per_metre : frame.depth.f32(v, u);
      if (!(z > 0) || !std::isfinite(z)) continue;
      const double x = double((float(u) - cx) * z / fx), y = double(row_y * z / fy), zd = double(z);
      const float wx = float(m(0, 0) * x + m(0, 1) * y + m(0, 2) * zd + m(0, 3));
      const float wy = float(m(1, 0) * x + m(1, 1) * y + m(1, 2) * zd + m(1, 3));
      const float wz = float(m(2, 0) * x + m(2, 1) * y + m(2, 2) * zd + m(2, 3));
      if (!bounds.contains(wx, wy, wz)) continue;
      X[n] = wx, Y[n] = wy, Z[n] = wz;
      R[n] = rgb[3 * u + red], G[n] = rgb[3 * u + 1], B[n] = rgb[3 * u + 2 - red];
      ++n;
    }
  }
  cloud.set_size(n);
}

}  // namespace detail

// Replaces `cloud` with the points of all `frames` inside `bounds` (pass WorkspaceBounds::everywhere()
// for no crop). Reuses the cloud's storage: after the first call with frames of a given size this
// does not allocate.
inline void fuse_frames(const std::vector<RgbdFrame>& frames, const WorkspaceBounds& bounds, PointCloud& cloud) {
  std::size_t pixels = 0;
  for (const RgbdFrame& frame : frames) {
    frame.validate();
    pixels += std::size_t(frame.intrinsics.width) * std::size_t(frame.intrinsics.height);
  }
  cloud.clear();
  cloud.reserve(pixels);
  for (const RgbdFrame& frame : frames) detail::back_project_into(frame, bounds, cloud);
}

// Keeps, in order, the points of `cloud` inside `bounds`.
inline void crop_to_workspace(PointCloud& cloud, const WorkspaceBounds& bounds) {
  std::size_t kept = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (!bounds.contains(cloud.x[i], cloud.y[i], cloud.z[i])) continue;
    cloud.x[kept] = cloud.x[i], cloud.y[kept] = cloud.y[i], cloud.z[kept] = cloud.z[i];
    cloud.r[kept] = cloud.r[i], cloud.g[kept] = cloud.g[i], cloud.b[kept] = cloud.b[i];
    ++kept;
  }
  cloud.set_size(kept);
}

}  // namespace remapdp::geometry
