// Z-buffered reprojection of a voxel cloud into a VirtualCamera with square splats: the RGB image,
// PointMap, depth and valid mask the network sees (REFERENCE.md 1.4-1.5).
//
// Published mode, per voxel mean p (double): camera (x, y, z) = VirtualCamera::to_camera(p); keep
// z > 0.01; pixel = VirtualCamera::pixel, rounded half to even, then clamped to the image (points out
// of view pile up on the border). Each point covers the (2r+1) x (2r+1) square around its pixel,
// r = point_size / 2, clipped at the edges. Per pixel the nearest point wins; on equal depth the
// point later in the cloud's order wins: that is what painting far to near after a stable sort on
// depth gives. The winner writes colour round_half_even(c * 255) clipped to [0, 255] (uint8, in the
// requested channel order), its position as float32 (PointMap), its depth as float32; empty pixels
// are 0 everywhere.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>

#include <opencv2/core.hpp>

#include "remapdp/core/aligned_buffer.hpp"
#include "remapdp/core/error.hpp"
#include "remapdp/geometry/camera.hpp"
#include "remapdp/geometry/exact_float.hpp"
#include "remapdp/geometry/rgbd_frame.hpp"
#include "remapdp/geometry/voxel_grid.hpp"

namespace remapdp::geometry {

// What happens to points whose rounded pixel falls outside the image.
enum class OutOfView {
  kClampToBorder,  // published (QUIRK): moved to the nearest border pixel
  kDiscard,        // dropped
};

struct ReprojectionOptions {
  int point_size = 2;  // splat half-width r = point_size / 2
  ChannelOrder channel_order = ChannelOrder::kRgb;
  OutOfView out_of_view = OutOfView::kClampToBorder;
};

// One rendered view; the Mats are allocated once (allocate) and rewritten by each render.
struct RenderedView {
  std::string name;
  cv::Mat rgb;       // CV_8UC3, H x W, channels in ReprojectionOptions::channel_order
  cv::Mat pointmap;  // CV_32FC3, world xyz (metres) of the winning voxel mean
  cv::Mat depth;     // CV_32FC1, the winner's camera z (metres)
  cv::Mat valid;     // CV_8UC1, 1 where a point landed

  void allocate(int width, int height) {
    rgb.create(height, width, CV_8UC3);
    pointmap.create(height, width, CV_32FC3);
    depth.create(height, width, CV_32FC1);
    valid.create(height, width, CV_8UC1);
  }
};

// Renders voxel clouds into views of one size; owns the z-buffer.
class Reprojector {
 public:
  Reprojector(int width, int height) : width_(width), height_(height) {
    require(width > 0 && height > 0, "reprojector: image size must be positive, got ", width, "x", height);
    depth_.resize(std::size_t(width) * height);
    winner_.resize(std::size_t(width) * height);
  }

  int width() const { return width_; }
  int height() const { return height_; }

  void render(const VoxelCloud& cloud, const VirtualCamera& camera, const ReprojectionOptions& options,
              RenderedView& out) {
    require(camera.width == width_ && camera.height == height_, "reprojector: camera is ", camera.width, "x",
            camera.height, ", reprojector is ", width_, "x", height_);
    require(options.point_size >= 0, "reprojector: point size must be >= 0, got ", options.point_size);
    std::fill(depth_.begin(), depth_.end(), std::numeric_limits<double>::infinity());
    std::fill(winner_.begin(), winner_.end(), kEmpty);
    for (std::size_t i = 0; i < cloud.size(); ++i) splat(cloud, i, camera, options);
    out.allocate(width_, height_);
    write_images(cloud, options.channel_order, out);
  }

 private:
  static constexpr std::uint32_t kEmpty = std::numeric_limits<std::uint32_t>::max();

  REMAPDP_EXACT_FLOAT void splat(const VoxelCloud& cloud, std::size_t i, const VirtualCamera& camera,
                                 const ReprojectionOptions& options) {
    REMAPDP_EXACT_FLOAT_BODY
    const Eigen::Vector3d p = camera.to_camera({cloud.x[i], cloud.y[i], cloud.z[i]});
    if (!(p.z() > VirtualCamera::kNearPlane)) return;
    const Eigen::Vector2d pixel = camera.pixel(p);
    // nearbyint rounds half to even in the default rounding mode, as np.round.
    double px = std::nearbyint(pixel.x()), py = std::nearbyint(pixel.y());
    const bool inside = px >= 0 && px <= width_ - 1 && py >= 0 && py <= height_ - 1;
    if (!inside && options.out_of_view == OutOfView::kDiscard) return;
    px = std::clamp(px, 0.0, double(width_ - 1));
    py = std::clamp(py, 0.0, double(height_ - 1));
    const int cx = int(px), cy = int(py), r = options.point_size / 2;
    const int x0 = std::max(cx - r, 0), x1 = std::min(cx + r, width_ - 1);
    const int y0 = std::max(cy - r, 0), y1 = std::min(cy + r, height_ - 1);
    const double z = p.z();
    for (int y = y0; y <= y1; ++y) {
      double* depth = depth_.data() + std::size_t(y) * width_;
      std::uint32_t* winner = winner_.data() + std::size_t(y) * width_;
      for (int x = x0; x <= x1; ++x) {
        if (z <= depth[x]) depth[x] = z, winner[x] = std::uint32_t(i);
      }
    }
  }

  void write_images(const VoxelCloud& cloud, ChannelOrder order, RenderedView& out) const {
    const int red = order == ChannelOrder::kRgb ? 0 : 2;
    for (int y = 0; y < height_; ++y) {
      std::uint8_t* rgb = out.rgb.ptr<std::uint8_t>(y);
      float* xyz = out.pointmap.ptr<float>(y);
      float* depth = out.depth.ptr<float>(y);
      std::uint8_t* valid = out.valid.ptr<std::uint8_t>(y);
      for (int x = 0; x < width_; ++x) {
        const std::size_t pixel = std::size_t(y) * width_ + x;
        const std::uint32_t w = winner_[pixel];
        if (w == kEmpty) {
          rgb[3 * x] = rgb[3 * x + 1] = rgb[3 * x + 2] = 0;
          xyz[3 * x] = xyz[3 * x + 1] = xyz[3 * x + 2] = 0;
          depth[x] = 0, valid[x] = 0;
          continue;
        }
        rgb[3 * x + red] = to_byte(cloud.r[w]), rgb[3 * x + 1] = to_byte(cloud.g[w]);
        rgb[3 * x + 2 - red] = to_byte(cloud.b[w]);
        xyz[3 * x] = float(cloud.x[w]), xyz[3 * x + 1] = float(cloud.y[w]), xyz[3 * x + 2] = float(cloud.z[w]);
        depth[x] = float(depth_[pixel]), valid[x] = 1;
      }
    }
  }

  static std::uint8_t to_byte(double c) {
    return std::uint8_t(std::clamp(std::nearbyint(c * 255.0), 0.0, 255.0));
  }

  int width_, height_;
  AlignedBuffer<double> depth_;
  AlignedBuffer<std::uint32_t> winner_;
};

}  // namespace remapdp::geometry
