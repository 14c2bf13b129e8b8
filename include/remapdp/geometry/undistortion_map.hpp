// UndistortionMap: for every pixel of a camera with lens distortion, the normalised undistorted ray
// (x / z, y / z), computed once with OpenCV's undistortPoints; back-projection of depth z is then
// (x / z * z, y / z * z, z). UndistortionMaps keeps one per camera of a list of frames and rebuilds
// it only when that camera's intrinsics or lens change, so a control loop does not allocate.
#pragma once

#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "remapdp/core/error.hpp"
#include "remapdp/geometry/camera.hpp"
#include "remapdp/geometry/lens_distortion.hpp"
#include "remapdp/geometry/rgbd_frame.hpp"

namespace remapdp::geometry {

class UndistortionMap {
 public:
  // Makes the map hold the rays of `intrinsics` and `distortion`; recomputes only when they changed.
  // `what` names the camera in errors.
  void update(const PinholeIntrinsics& intrinsics, const LensDistortion& distortion, const std::string& what) {
    if (computed_ && intrinsics == intrinsics_ && distortion == distortion_) return;
    computed_ = false;
    const int pixels = intrinsics.width * intrinsics.height;
    cv::Mat centres(pixels, 1, CV_64FC2);
    for (int v = 0, i = 0; v < intrinsics.height; ++v) {
      for (int u = 0; u < intrinsics.width; ++u, ++i) centres.at<cv::Vec2d>(i) = cv::Vec2d(u, v);
    }
    const cv::Matx33d K(intrinsics.fx, 0, intrinsics.cx, 0, intrinsics.fy, intrinsics.cy, 0, 0, 1);
    const cv::Vec<double, 5> d(distortion.k1, distortion.k2, distortion.p1, distortion.p2, distortion.k3);
    cv::Mat rays;
    // OpenCV stops iterating once the ray reprojects to within kPixelTolerance of the pixel centre.
    cv::undistortPoints(centres, rays, K, d, cv::noArray(), cv::noArray(),
                        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, kMaxIterations,
                                         kPixelTolerance));
    rays_.assign(rays.ptr<double>(), rays.ptr<double>() + 2 * std::size_t(pixels));
    for (double r : rays_) require(std::isfinite(r), what, ": the lens distortion does not invert over the image");
    intrinsics_ = intrinsics;
    distortion_ = distortion;
    computed_ = true;
  }

  // (x / z, y / z) of pixel (u, v) at rays()[2 (v width + u)] and the next entry.
  const double* rays() const { return rays_.data(); }

 private:
  static constexpr int kMaxIterations = 100;
  static constexpr double kPixelTolerance = 1e-9;

  PinholeIntrinsics intrinsics_;
  LensDistortion distortion_;
  std::vector<double> rays_;
  bool computed_ = false;
};

// One UndistortionMap per camera position in the frame list passed to fuse_frames.
class UndistortionMaps {
 public:
  // The rays of `frame`, the camera at `position` of its list, or nullptr for a pinhole camera.
  const double* rays_for(std::size_t position, const RgbdFrame& frame) {
    if (frame.distortion.is_zero()) return nullptr;
    if (maps_.size() <= position) maps_.resize(position + 1);
    maps_[position].update(frame.intrinsics, frame.distortion, frame.name);
    return maps_[position].rays();
  }

 private:
  std::vector<UndistortionMap> maps_;
};

}  // namespace remapdp::geometry
