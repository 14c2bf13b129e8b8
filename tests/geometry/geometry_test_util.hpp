// Shared helpers of the geometry tests: small frame builders (paths: ../support/test_support.hpp).
#pragma once

#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "../support/test_support.hpp"
#include "remapdp/geometry/point_cloud.hpp"
#include "remapdp/geometry/rgbd_frame.hpp"

namespace remapdp::geometry::testing {

// A W x H frame of constant depth (units) and colour, with the given intrinsics and pose; the Mats
// hold the memory the frame views.
struct OwnedFrame {
  cv::Mat color, depth;
  RgbdFrame frame;
};
inline OwnedFrame constant_frame(int width, int height, std::uint16_t depth_units, cv::Vec3b rgb,
                                 const PinholeIntrinsics& intrinsics, const Eigen::Isometry3d& world_from_camera,
                                 double depth_scale = 0.001) {
  OwnedFrame owned;
  owned.color = cv::Mat(height, width, CV_8UC3, cv::Scalar(rgb[0], rgb[1], rgb[2]));
  owned.depth = cv::Mat(height, width, CV_16UC1, cv::Scalar(depth_units));
  owned.frame = RgbdFrame::from_mats("test", owned.color, ChannelOrder::kRgb, owned.depth, depth_scale, intrinsics,
                                     world_from_camera);
  return owned;
}

// Whether `actual` holds the points of `expected`, equal in order, position and colour.
inline ::testing::AssertionResult same_points(const PointCloud& expected, const PointCloud& actual) {
  if (actual.size() != expected.size())
    return ::testing::AssertionFailure() << actual.size() << " points, expected " << expected.size();
  for (std::size_t i = 0; i < expected.size(); ++i) {
    if (actual.x[i] != expected.x[i] || actual.y[i] != expected.y[i] || actual.z[i] != expected.z[i] ||
        actual.rgb[i] != expected.rgb[i])
      return ::testing::AssertionFailure() << "point " << i << " differs";
  }
  return ::testing::AssertionSuccess();
}

}  // namespace remapdp::geometry::testing
