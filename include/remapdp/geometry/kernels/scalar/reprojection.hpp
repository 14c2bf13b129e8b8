// The reprojector's kernels (geometry/reprojection.hpp), scalar reference: each voxel's pixel and
// depth, and the best (nearest, then latest) of each window of centre pixels.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>

#include "remapdp/core/isa.hpp"
#include "remapdp/geometry/camera.hpp"
#include "remapdp/geometry/voxel_grid.hpp"

namespace remapdp::geometry::kernels {

// The column of a voxel not drawn.
inline constexpr std::int32_t kDropped = -1;

// The view's constants, as VirtualCamera::to_camera and ::pixel use them.
struct Projection {
  double position[3], right[3], up[3], forward[3];
  double umin, vmax, u_range, v_range, last_column, last_row;
  bool discard;

  Projection(const VirtualCamera& c, bool discard_out_of_view)
      : umin(c.umin),
        vmax(c.vmax),
        u_range(c.umax - c.umin),
        v_range(c.vmax - c.vmin),
        last_column(c.width - 1),
        last_row(c.height - 1),
        discard(discard_out_of_view) {
    for (int a = 0; a < 3; ++a)
      position[a] = c.position(a), right[a] = c.right(a), up[a] = c.up(a), forward[a] = c.forward(a);
  }
};

// Per voxel: its pixel (column kDropped if not drawn) and its camera z.
struct ProjectedVoxels {
  std::int32_t* column;
  std::int32_t* row;
  double* camera_z;
};

// max then min as _mm512_max_pd/_mm512_min_pd do, so NaN (inf - inf far away) lands on 0, not UB.
inline std::int32_t clamped_pixel(double p, double last) {
  const double low = p > 0.0 ? p : 0.0;
  return std::int32_t(low < last ? low : last);
}

// Voxels [begin, cloud.size()): the SIMD kernels finish with it.
REMAPDP_EXACT_FLOAT inline void project_voxels_from(std::size_t begin, const VoxelCloud& cloud, const Projection& k,
                                                    const ProjectedVoxels& out) {
  REMAPDP_EXACT_FLOAT_BODY
  for (std::size_t i = begin; i < cloud.size(); ++i) {
    const double dx = cloud.x[i] - k.position[0], dy = cloud.y[i] - k.position[1], dz = cloud.z[i] - k.position[2];
    const double x = dx * k.right[0] + dy * k.right[1] + dz * k.right[2];
    const double y = dx * k.up[0] + dy * k.up[1] + dz * k.up[2];
    const double z = dx * k.forward[0] + dy * k.forward[1] + dz * k.forward[2];
    out.column[i] = kDropped;
    out.camera_z[i] = z;
    if (!(z > VirtualCamera::kNearPlane)) continue;
    // nearbyint rounds half to even in the default rounding mode, as np.round.
    double px = std::nearbyint((x / z - k.umin) / k.u_range * k.last_column);
    double py = std::nearbyint((k.vmax - y / z) / k.v_range * k.last_row);
    if (k.discard && !(px >= 0 && px <= k.last_column && py >= 0 && py <= k.last_row)) continue;
    out.column[i] = clamped_pixel(px, k.last_column);
    out.row[i] = clamped_pixel(py, k.last_row);
  }
}

inline void project_voxels_scalar(const VoxelCloud& cloud, const Projection& k, const ProjectedVoxels& out) {
  project_voxels_from(0, cloud, k, out);
}

// For x in [begin, width): out[x] = the best of in[x + k * step], k in [0, window). The SIMD
// kernels finish with it.
inline void best_of_windows_from(int begin, const double* depth, const std::uint32_t* winner, std::size_t step,
                                 int window, int width, double* out_depth, std::uint32_t* out_winner) {
  for (int x = begin; x < width; ++x) {
    double d = depth[x];
    std::uint32_t w = winner[x];
    for (int k = 1; k < window; ++k) {
      const double dk = depth[x + k * step];
      const std::uint32_t wk = winner[x + k * step];
      // Empty pixels (the largest winner, infinite depth) tie only with each other.
      const bool take = dk < d || (dk == d && wk > w);
      d = take ? dk : d;
      w = take ? wk : w;
    }
    out_depth[x] = d;
    out_winner[x] = w;
  }
}

inline void best_of_windows_scalar(const double* depth, const std::uint32_t* winner, std::size_t step, int window,
                                   int width, double* out_depth, std::uint32_t* out_winner) {
  best_of_windows_from(0, depth, winner, step, window, width, out_depth, out_winner);
}

}  // namespace remapdp::geometry::kernels
