// Shared helpers of the geometry tests: test environment paths and small builders.
#pragma once

#include <cstdlib>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "remapdp/core/error.hpp"
#include "remapdp/geometry/rgbd_frame.hpp"

namespace remapdp::geometry::testing {

// A test needs its environment; a missing variable fails the test rather than skipping it.
inline std::string environment(const char* name) {
  const char* value = std::getenv(name);
  require(value != nullptr && *value != 0, "test environment variable ", name, " is not set (run under ctest)");
  return value;
}
inline std::string test_data(const std::string& relative) { return environment("REMAPDP_TEST_DATA") + "/" + relative; }
inline std::string source_file(const std::string& relative) { return environment("REMAPDP_SOURCE_DIR") + "/" + relative; }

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

}  // namespace remapdp::geometry::testing
