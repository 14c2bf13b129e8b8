// TabletopCameras: the three fixed RGB-D cameras that film the tabletop task (head, front and
// side, 320x240 with a RealSense-like 69-degree horizontal field of view, depth in millimetres),
// rendering a scene into RgbdFrames over buffers they own.
#pragma once

#include <array>
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "remapdp/geometry/camera.hpp"
#include "remapdp/geometry/rgbd_frame.hpp"
#include "remapdp/geometry/scene.hpp"

namespace remapdp::sim {

class TabletopCameras {
 public:
  static constexpr double kDepthScale = 0.001;  // metres per depth unit
  static constexpr int kCount = 3;

  TabletopCameras() {
    const int width = 320, height = 240;
    const double focal = 0.5 * width / std::tan(69.0 / 2 * geometry::kPi / 180);
    intrinsics_ = {focal, focal, (width - 1) / 2.0, (height - 1) / 2.0, width, height};
    const Eigen::Vector3d up(0, 0, 1);
    names_ = {"head", "front", "side"};
    poses_ = {geometry::look_at_pose({0.0, -0.65, 1.35}, {0.0, 0.0, 0.74}, up),
              geometry::look_at_pose({0.05, 0.75, 1.15}, {0.0, -0.05, 0.76}, up),
              geometry::look_at_pose({0.75, -0.1, 1.1}, {0.0, -0.02, 0.76}, up)};
  }

  // The frames stay valid, and are overwritten, until the next render().
  const std::vector<geometry::RgbdFrame>& render(const geometry::Scene& scene) {
    frames_.clear();
    for (int i = 0; i < kCount; ++i) {
      geometry::render_rgbd(scene, intrinsics_, poses_[i], kDepthScale, colors_[i], depths_[i]);
      frames_.push_back(geometry::RgbdFrame::from_mats(names_[i], colors_[i], geometry::ChannelOrder::kRgb,
                                                       depths_[i], kDepthScale, intrinsics_, poses_[i]));
    }
    return frames_;
  }

  const geometry::PinholeIntrinsics& intrinsics() const { return intrinsics_; }
  const std::array<std::string, kCount>& names() const { return names_; }
  const std::array<Eigen::Isometry3d, kCount>& world_from_camera() const { return poses_; }
  // The last render's images: colour CV_8UC3 RGB, depth CV_16UC1 in kDepthScale units.
  const cv::Mat& color(int camera) const { return colors_.at(camera); }
  const cv::Mat& depth(int camera) const { return depths_.at(camera); }

 private:
  geometry::PinholeIntrinsics intrinsics_;
  std::array<std::string, kCount> names_;
  std::array<Eigen::Isometry3d, kCount> poses_;
  std::array<cv::Mat, kCount> colors_, depths_;
  std::vector<geometry::RgbdFrame> frames_;
};

}  // namespace remapdp::sim
