// Fuzzes voxel down-sampling and reprojection with arbitrary virtual cameras and clouds: any
// parameters must render a view or give a remapdp::Error, and every kernel must give the same bits.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include <opencv2/core.hpp>

#include "../support/test_support.hpp"
#include "remapdp/core/error.hpp"
#include "remapdp/core/isa.hpp"
#include "remapdp/geometry/camera.hpp"
#include "remapdp/geometry/point_cloud.hpp"
#include "remapdp/geometry/reprojection.hpp"
#include "remapdp/geometry/voxel_grid.hpp"

namespace {

// Takes values off the front of the input; zeros once it runs out.
class Bytes {
 public:
  Bytes(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  template <typename T>
  T take() {
    T value{};
    const std::size_t n = std::min(sizeof value, size_);
    std::memcpy(&value, data_, n);
    data_ += n, size_ -= n;
    return value;
  }
  Eigen::Vector3d vector3() { return {take<double>(), take<double>(), take<double>()}; }
  std::size_t left() const { return size_; }

 private:
  const std::uint8_t* data_;
  std::size_t size_;
};

bool same_bits(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() &&
         std::memcmp(a.data, b.data, a.total() * a.elemSize()) == 0;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace remapdp::geometry;
  Bytes in(data, size);
  const Eigen::Vector3d position = in.vector3(), lookat = in.vector3(), up = in.vector3();
  const double fov = in.take<double>(), voxel = in.take<double>();
  const int width = 2 + in.take<std::uint8_t>() % 63, height = 2 + in.take<std::uint8_t>() % 63;
  const std::uint8_t flags = in.take<std::uint8_t>();
  ReprojectionOptions options;
  options.point_size = flags % 8;
  options.out_of_view = flags & 8 ? OutOfView::kDiscard : OutOfView::kClampToBorder;
  options.channel_order = flags & 16 ? ChannelOrder::kBgr : ChannelOrder::kRgb;

  PointCloud cloud;
  while (in.left() > 0) {
    const float x = in.take<float>(), y = in.take<float>(), z = in.take<float>();
    const auto rgb = in.take<std::uint32_t>();
    // Fusion only makes finite points (back-projected finite depth, cropped to the workspace).
    if (std::isfinite(x) && std::isfinite(y) && std::isfinite(z)) {
      cloud.push_back(x, y, z, std::uint8_t(rgb), std::uint8_t(rgb >> 8), std::uint8_t(rgb >> 16));
    }
  }
  try {
    const VirtualCamera camera = VirtualCamera::look_at(position, lookat, up, fov, width, height);
    VoxelGrid grid(voxel);
    VoxelCloud voxels_scalar;
    grid.down_sample(cloud, voxels_scalar, remapdp::Isa::kScalar);
    Reprojector reprojector(width, height);
    RenderedView scalar;
    reprojector.render(voxels_scalar, camera, options, scalar, remapdp::Isa::kScalar);
    for (const remapdp::Isa isa : remapdp::test::available_isas()) {
      if (isa == remapdp::Isa::kScalar) continue;
      VoxelCloud voxels;
      grid.down_sample(cloud, voxels, isa);
      if (voxels.size() != voxels_scalar.size()) __builtin_trap();
      RenderedView view;
      reprojector.render(voxels, camera, options, view, isa);
      if (!same_bits(view.rgb, scalar.rgb) || !same_bits(view.pointmap, scalar.pointmap) ||
          !same_bits(view.valid, scalar.valid) || !same_bits(view.depth, scalar.depth)) {
        __builtin_trap();  // the kernels promise the same bits
      }
    }
  } catch (const remapdp::Error&) {
  }
  return 0;
}
