// Multi-camera fusion: back-project RGB-D frames into one coloured world cloud, cropped to the
// workspace, with the published arithmetic (published-semantics.md §1).
//
// Per pixel (u, v) with depth d, as the published numpy code computes it: z = d / (1 / depth_scale)
// in float32 (so millimetres give exactly d / 1000); x = (u - cx) * z / fx and y = (v - cy) * z / fy
// in double (an integer pixel minus a float64 intrinsic). Pixels with z <= 0 or non-finite z are
// dropped. The world point is world_from_camera * (x, y, z) in double, each coordinate summed left
// to right, rounded to float32.
// A camera with lens distortion (an SDK extension; the published code has none) takes x and y as
// (x / z) z and (y / z) z instead, from its pixel's undistorted ray (geometry/undistortion_map.hpp).
// Points come out camera by camera, row-major within a camera (the order Open3D averages in).
#pragma once

#include <cstddef>
#include <vector>

#include "remapdp/core/isa.hpp"
#include "remapdp/geometry/kernels/back_projection.hpp"
#include "remapdp/geometry/point_cloud.hpp"
#include "remapdp/geometry/rgbd_frame.hpp"
#include "remapdp/geometry/undistortion_map.hpp"
#include "remapdp/geometry/workspace_bounds.hpp"

namespace remapdp::geometry {

namespace detail {

// Appends the points of `frame` inside `bounds` to `cloud`, whose capacity is already enough.
// `rays` are the frame's undistorted rays, or null for a pinhole camera.
inline void back_project_into(const RgbdFrame& frame, const double* rays, const WorkspaceBounds& bounds,
                              PointCloud& cloud, const kernels::BackProjectionKernels& isa_kernels) {
  const kernels::BackProjection k(frame, bounds, rays);
  const kernels::BackProjectionKernels::Row row = rays == nullptr ? isa_kernels.row : isa_kernels.row_through_rays;
  std::size_t n = cloud.size();
  for (int v = 0; v < k.height; ++v) n = row(k, frame, v, cloud, n);
  cloud.set_size(n);
}

}  // namespace detail

// Replaces `cloud` with the points of all `frames` inside `bounds` (pass WorkspaceBounds::everywhere()
// for no crop). Reuses the cloud's storage, and `maps` keeps each distorted camera's undistortion
// map: after the first call with frames of a given size and lens this does not allocate.
// `isa` picks the kernel (all give the same bits); the default is the best this CPU runs.
inline void fuse_frames(const std::vector<RgbdFrame>& frames, const WorkspaceBounds& bounds, PointCloud& cloud,
                        UndistortionMaps& maps, Isa isa = cpu_features().best_isa()) {
  std::size_t pixels = 0;
  for (const RgbdFrame& frame : frames) {
    frame.validate();
    pixels += std::size_t(frame.intrinsics.width) * std::size_t(frame.intrinsics.height);
  }
  cloud.clear();
  cloud.reserve(pixels);
  const kernels::BackProjectionKernels& isa_kernels = kernels::back_projection_kernels(isa);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    detail::back_project_into(frames[i], maps.rays_for(i, frames[i]), bounds, cloud, isa_kernels);
  }
}

// As above, computing the undistortion maps of distorted cameras afresh on every call.
inline void fuse_frames(const std::vector<RgbdFrame>& frames, const WorkspaceBounds& bounds, PointCloud& cloud,
                        Isa isa = cpu_features().best_isa()) {
  UndistortionMaps maps;
  fuse_frames(frames, bounds, cloud, maps, isa);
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
