// Binary little-endian PLY export of coloured clouds (x, y, z float32; red, green, blue uint8), for
// MeshLab, CloudCompare, Open3D and other viewers.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "remapdp/core/error.hpp"
#include "remapdp/geometry/point_cloud.hpp"
#include "remapdp/geometry/voxel_grid.hpp"

namespace remapdp::io {

namespace detail {

// Writes `count` points produced by point(i, xyz, rgb).
template <typename PointAt>
void write_ply_points(const std::string& path, std::size_t count, PointAt point) {
  static_assert(sizeof(float) == 4, "PLY float is 32-bit");
  std::ofstream out(path, std::ios::binary);
  require(out.good(), path, ": cannot write PLY file");
  out << "ply\nformat binary_little_endian 1.0\nelement vertex " << count
      << "\nproperty float x\nproperty float y\nproperty float z\n"
         "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n";
  std::vector<char> record(15);
  for (std::size_t i = 0; i < count; ++i) {
    float xyz[3];
    std::uint8_t rgb[3];
    point(i, xyz, rgb);
    std::memcpy(record.data(), xyz, 12);
    std::memcpy(record.data() + 12, rgb, 3);
    out.write(record.data(), 15);
  }
  require(out.good(), path, ": failed writing PLY file");
}

}  // namespace detail

inline void write_ply(const std::string& path, const geometry::PointCloud& cloud) {
  detail::write_ply_points(path, cloud.size(), [&](std::size_t i, float* xyz, std::uint8_t* rgb) {
    xyz[0] = cloud.x[i], xyz[1] = cloud.y[i], xyz[2] = cloud.z[i];
    rgb[0] = cloud.red(i), rgb[1] = cloud.green(i), rgb[2] = cloud.blue(i);
  });
}

// Voxel means as float32, colours as round(c * 255).
inline void write_ply(const std::string& path, const geometry::VoxelCloud& cloud) {
  const auto byte = geometry::VoxelCloud::to_byte;
  detail::write_ply_points(path, cloud.size(), [&](std::size_t i, float* xyz, std::uint8_t* rgb) {
    xyz[0] = float(cloud.x[i]), xyz[1] = float(cloud.y[i]), xyz[2] = float(cloud.z[i]);
    rgb[0] = byte(cloud.r[i]), rgb[1] = byte(cloud.g[i]), rgb[2] = byte(cloud.b[i]);
  });
}

}  // namespace remapdp::io
