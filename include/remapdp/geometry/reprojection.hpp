// Z-buffered reprojection of a voxel cloud into a VirtualCamera with square splats: the RGB image,
// PointMap, depth and valid mask the network sees (published-semantics.md §1).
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
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>

#include <opencv2/core.hpp>

#include "remapdp/core/aligned_buffer.hpp"
#include "remapdp/core/error.hpp"
#include "remapdp/core/isa.hpp"
#include "remapdp/geometry/camera.hpp"
#include "remapdp/geometry/kernels/reprojection.hpp"
#include "remapdp/geometry/reprojection_options.hpp"
#include "remapdp/geometry/rgbd_frame.hpp"
#include "remapdp/geometry/voxel_grid.hpp"

namespace remapdp::geometry {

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

  // Room to render clouds of up to `voxels` voxels without reallocating.
  void reserve(std::size_t voxels) { column_.reserve(voxels), row_.reserve(voxels), camera_z_.reserve(voxels); }

  // `isa` picks the kernels (all give the same bits); the default is the best this CPU runs.
  void render(const VoxelCloud& cloud, const VirtualCamera& camera, const ReprojectionOptions& options,
              RenderedView& out, Isa isa = cpu_features().best_isa()) {
    require(camera.width == width_ && camera.height == height_, "reprojector: camera is ", camera.width, "x",
            camera.height, ", reprojector is ", width_, "x", height_);
    require(options.point_size >= 0, "reprojector: point size must be >= 0, got ", options.point_size);
    require(cloud.packed(), "reprojector: VoxelCloud::pack() was not called after its means changed");
    const std::size_t n = cloud.size();
    column_.resize(n), row_.resize(n), camera_z_.resize(n);
    const kernels::ReprojectionKernels& isa_kernels = kernels::reprojection_kernels(isa);
    isa_kernels.project_voxels(cloud, kernels::Projection(camera, options.out_of_view == OutOfView::kDiscard),
                               {column_.data(), row_.data(), camera_z_.data()});
    splat_all(n, options.point_size / 2, isa_kernels);
    out.allocate(width_, height_);
    write_images(cloud, options.channel_order, out);
  }

 private:
  static constexpr std::uint32_t kEmpty = std::numeric_limits<std::uint32_t>::max();

  // Nearest wins; on equal depth the later voxel wins. Equivalent to painting every square, but
  // cheaper: each voxel first competes for its centre pixel only, then every pixel takes the best
  // centre of its (2r+1) x (2r+1) window, as a row pass and a column pass (the best of a set is the
  // best of the bests of its parts, for this total order on (depth, voxel index)). The centre and
  // row buffers have an r-wide border of empty pixels, which stands for the clipping at the edges.
  void splat_all(std::size_t n, int r, const kernels::ReprojectionKernels& isa_kernels) {
    const std::size_t padded_width = std::size_t(width_ + 2 * r), padded = padded_width * std::size_t(height_ + 2 * r);
    for (auto* buffer : {&centre_depth_, &row_best_depth_}) buffer->resize(padded);
    for (auto* buffer : {&centre_winner_, &row_best_winner_}) buffer->resize(padded);
    std::fill(centre_depth_.begin(), centre_depth_.end(), std::numeric_limits<double>::infinity());
    std::fill(centre_winner_.begin(), centre_winner_.end(), kEmpty);
    std::fill(row_best_depth_.begin(), row_best_depth_.end(), std::numeric_limits<double>::infinity());
    std::fill(row_best_winner_.begin(), row_best_winner_.end(), kEmpty);
    for (std::size_t i = 0; i < n; ++i) {
      if (column_[i] == kernels::kDropped) continue;
      const std::size_t pixel = std::size_t(row_[i] + r) * padded_width + std::size_t(column_[i] + r);
      // Voxels come in index order, so on equal depth the later one is i.
      if (camera_z_[i] <= centre_depth_[pixel])
        centre_depth_[pixel] = camera_z_[i], centre_winner_[pixel] = std::uint32_t(i);
    }
    for (int y = 0; y < height_; ++y) {
      const std::size_t row = std::size_t(y + r) * padded_width;
      isa_kernels.best_of_windows(centre_depth_.data() + row, centre_winner_.data() + row, 1, 2 * r + 1, width_,
                                  row_best_depth_.data() + row + r, row_best_winner_.data() + row + r);
    }
    for (int y = 0; y < height_; ++y) {
      const std::size_t row = std::size_t(y) * padded_width + r;
      isa_kernels.best_of_windows(row_best_depth_.data() + row, row_best_winner_.data() + row, padded_width,
                                  2 * r + 1, width_, depth_.data() + std::size_t(y) * width_,
                                  winner_.data() + std::size_t(y) * width_);
    }
  }

  void write_images(const VoxelCloud& cloud, ChannelOrder order, RenderedView& out) const {
    const bool bgr = order == ChannelOrder::kBgr;
    const float* xyz32 = cloud.xyz32.data();
    const std::uint32_t* rgb8 = cloud.rgb8.data();
    for (int y = 0; y < height_; ++y) {
      std::uint8_t* rgb = out.rgb.ptr<std::uint8_t>(y);
      float* xyz = out.pointmap.ptr<float>(y);
      float* depth = out.depth.ptr<float>(y);
      std::uint8_t* valid = out.valid.ptr<std::uint8_t>(y);
      const std::uint32_t* winners = winner_.data() + std::size_t(y) * width_;
      const double* depths = depth_.data() + std::size_t(y) * width_;
      for (int x = 0; x < width_; ++x) {
        const std::uint32_t w = winners[x];
        const bool filled = w != kEmpty;
        const std::uint32_t c = filled ? rgb8[w] : 0;
        const float* p = filled ? xyz32 + 4 * std::size_t(w) : kZeros;
        rgb[3 * x] = std::uint8_t(bgr ? c >> 16 : c), rgb[3 * x + 1] = std::uint8_t(c >> 8);
        rgb[3 * x + 2] = std::uint8_t(bgr ? c : c >> 16);
        xyz[3 * x] = p[0], xyz[3 * x + 1] = p[1], xyz[3 * x + 2] = p[2];
        depth[x] = filled ? float(depths[x]) : 0.0f;
        valid[x] = filled;
      }
    }
  }

  static constexpr float kZeros[4] = {0, 0, 0, 0};

  int width_, height_;
  AlignedBuffer<double> depth_, centre_depth_, row_best_depth_;          // per pixel: depth of its winner
  AlignedBuffer<std::uint32_t> winner_, centre_winner_, row_best_winner_;  // per pixel: winning voxel
  // centre_* and row_best_* are (H + 2r) x (W + 2r), with the r-wide empty border.
  AlignedBuffer<std::int32_t> column_, row_;  // per voxel: its pixel, column kernels::kDropped if not drawn
  AlignedBuffer<double> camera_z_;          // per voxel
};

}  // namespace remapdp::geometry
