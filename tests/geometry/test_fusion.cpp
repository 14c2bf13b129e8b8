// Back-projection of RGB-D frames into the world, multi-camera fusion and the workspace crop.
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "geometry_test_util.hpp"
#include "remapdp/geometry/fusion.hpp"

namespace remapdp::geometry {
namespace {

using testing::constant_frame;

const PinholeIntrinsics kIntrinsics4x3{100, 100, 1.5, 1.0, 4, 3};

Eigen::Isometry3d translation(double x, double y, double z) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(x, y, z);
  return pose;
}

// z = depth / 1000 in float32; x and y in double (an integer pixel minus a float64 intrinsic, as
// numpy computes it); the world point in double, rounded to float32.
TEST(Fusion, BackProjectsEveryPixelWithThePublishedArithmetic) {
  const auto owned = constant_frame(4, 3, 1234, {10, 20, 30}, kIntrinsics4x3, translation(0.5, -0.25, 1.0));
  PointCloud cloud;
  fuse_frames({owned.frame}, WorkspaceBounds::everywhere(), cloud);
  ASSERT_EQ(cloud.size(), 12u);
  const float z = 1234.0f / 1000.0f;  // millimetres: exactly depth / 1000 in float32
  for (int v = 0, i = 0; v < 3; ++v) {
    for (int u = 0; u < 4; ++u, ++i) {  // row-major
      EXPECT_EQ(cloud.x[i], float((double(u) - 1.5) * double(z) / 100.0 + 0.5)) << i;
      EXPECT_EQ(cloud.y[i], float((double(v) - 1.0) * double(z) / 100.0 - 0.25)) << i;
      EXPECT_EQ(cloud.z[i], float(double(z) + 1.0)) << i;
      EXPECT_EQ(cloud.red(i), 10);
      EXPECT_EQ(cloud.green(i), 20);
      EXPECT_EQ(cloud.blue(i), 30);
    }
  }
}

TEST(Fusion, RotatesCameraPointsIntoTheWorld) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();  // camera z -> world -y
  const auto owned = constant_frame(4, 3, 2000, {1, 2, 3}, {100, 100, 1, 1, 4, 3}, pose);
  PointCloud cloud;
  fuse_frames({owned.frame}, WorkspaceBounds::everywhere(), cloud);
  const int centre = 1 * 4 + 1;  // pixel (1, 1) is on the optical axis
  EXPECT_NEAR(cloud.x[centre], 0, 1e-7);
  EXPECT_NEAR(cloud.y[centre], -2, 1e-6);
  EXPECT_NEAR(cloud.z[centre], 0, 1e-6);
}

TEST(Fusion, DropsZeroDepthAndNonFiniteMetricDepth) {
  cv::Mat color(3, 4, CV_8UC3, cv::Scalar::all(7));
  cv::Mat depth(3, 4, CV_32FC1, cv::Scalar(0.8f));
  depth.at<float>(0, 0) = 0;
  depth.at<float>(0, 1) = std::numeric_limits<float>::quiet_NaN();
  depth.at<float>(0, 2) = std::numeric_limits<float>::infinity();
  depth.at<float>(0, 3) = -1;
  const RgbdFrame frame = RgbdFrame::from_mats("f", color, ChannelOrder::kRgb, depth, 1.0, kIntrinsics4x3,
                                               Eigen::Isometry3d::Identity());
  PointCloud cloud;
  fuse_frames({frame}, WorkspaceBounds::everywhere(), cloud);
  ASSERT_EQ(cloud.size(), 8u);
  EXPECT_EQ(cloud.z[0], 0.8f);
}

TEST(Fusion, DepthScaleGivesMetresPerUnit) {
  const auto owned = constant_frame(4, 3, 400, {0, 0, 0}, kIntrinsics4x3, Eigen::Isometry3d::Identity(), 0.0025);
  PointCloud cloud;
  fuse_frames({owned.frame}, WorkspaceBounds::everywhere(), cloud);
  EXPECT_FLOAT_EQ(cloud.z[0], 1.0f);
}

TEST(Fusion, ReadsBgrColourViews) {
  cv::Mat bgr(3, 4, CV_8UC3, cv::Scalar(30, 20, 10));
  cv::Mat depth(3, 4, CV_16UC1, cv::Scalar(1000));
  const RgbdFrame frame = RgbdFrame::from_mats("f", bgr, ChannelOrder::kBgr, depth, 0.001, kIntrinsics4x3,
                                               Eigen::Isometry3d::Identity());
  PointCloud cloud;
  fuse_frames({frame}, WorkspaceBounds::everywhere(), cloud);
  EXPECT_EQ(cloud.red(0), 10);
  EXPECT_EQ(cloud.green(0), 20);
  EXPECT_EQ(cloud.blue(0), 30);
}

TEST(Fusion, ConcatenatesCamerasInOrderAndReusesStorage) {
  const auto a = constant_frame(4, 3, 1000, {1, 1, 1}, kIntrinsics4x3, Eigen::Isometry3d::Identity());
  const auto b = constant_frame(4, 3, 1000, {2, 2, 2}, kIntrinsics4x3, translation(5, 0, 0));
  PointCloud cloud;
  fuse_frames({a.frame, b.frame}, WorkspaceBounds::everywhere(), cloud);
  ASSERT_EQ(cloud.size(), 24u);
  EXPECT_EQ(cloud.red(11), 1);
  EXPECT_EQ(cloud.red(12), 2);
  const float* storage = cloud.x.data();
  fuse_frames({a.frame, b.frame}, WorkspaceBounds::everywhere(), cloud);
  EXPECT_EQ(cloud.x.data(), storage);
}

// The published projection widens the float32 points to double before comparing them.
TEST(Fusion, WorkspaceCropIsInclusiveInDouble) {
  PointCloud cloud;
  cloud.push_back(0.59999996f, 0, 1, 1, 1, 1);  // the float below 0.6: kept
  cloud.push_back(0.6f, 0, 1, 2, 2, 2);         // 0.600000024 as a double, past the bound: dropped
  cloud.push_back(0, -0.5f, 0.6f, 3, 3, 3);     // on -0.5 exactly, and above 0.6 as a double: kept
  cloud.push_back(0, 0, 1.5f, 4, 4, 4);         // on the upper z bound: kept
  crop_to_workspace(cloud, WorkspaceBounds::robotwin());
  ASSERT_EQ(cloud.size(), 3u);
  EXPECT_EQ(cloud.red(0), 1);
  EXPECT_EQ(cloud.red(1), 3);
  EXPECT_EQ(cloud.red(2), 4);
}

TEST(Fusion, CropDuringFusionEqualsCropAfterwards) {
  const auto owned = constant_frame(4, 3, 1000, {9, 9, 9}, {10, 10, 1.5, 1, 4, 3}, Eigen::Isometry3d::Identity());
  WorkspaceBounds bounds;
  bounds.min = Eigen::Vector3d(-0.1, -0.2, 0);
  bounds.max = Eigen::Vector3d(0.1, 0.2, 2);
  PointCloud during, after;
  fuse_frames({owned.frame}, bounds, during);
  fuse_frames({owned.frame}, WorkspaceBounds::everywhere(), after);
  crop_to_workspace(after, bounds);
  ASSERT_EQ(during.size(), after.size());
  ASSERT_GT(during.size(), 0u);
  ASSERT_LT(during.size(), 12u);
  for (std::size_t i = 0; i < during.size(); ++i) EXPECT_EQ(during.x[i], after.x[i]);
}

// `frames` fused by every ISA this machine runs give the points of `expected`, bit for bit.
void expect_every_isa_gives(const PointCloud& expected, const std::vector<RgbdFrame>& frames,
                            const WorkspaceBounds& bounds, const std::string& what) {
  for (const Isa isa : test::available_isas()) {
    SCOPED_TRACE(std::string(isa_name(isa)) + ", " + what);
    PointCloud cloud;
    fuse_frames(frames, bounds, cloud, isa);
    EXPECT_TRUE(testing::same_points(expected, cloud));
  }
}

// The SIMD back-projections against the scalar reference, on rows long enough for their vector
// loops and a scalar tail: depths the frame drops (zero, negative, NaN, infinite), both depth
// formats and channel orders, with and without a crop that cuts the rows, and a second camera
// after the first.
TEST(Fusion, EveryIsaGivesTheSameCloud) {
  const int width = 45, height = 6;
  cv::RNG rng(7);
  cv::Mat color(height, width, CV_8UC3), millimetres(height, width, CV_16UC1), metres(height, width, CV_32FC1);
  rng.fill(color, cv::RNG::UNIFORM, 0, 256);
  rng.fill(millimetres, cv::RNG::UNIFORM, 0, 3000);
  rng.fill(metres, cv::RNG::UNIFORM, -0.5, 3.0);
  for (int v = 0; v < height; ++v) millimetres.at<std::uint16_t>(v, (5 * v) % width) = 0;
  metres.at<float>(0, 3) = std::numeric_limits<float>::quiet_NaN();
  metres.at<float>(1, 10) = std::numeric_limits<float>::infinity();
  metres.at<float>(2, 17) = -std::numeric_limits<float>::infinity();
  metres.at<float>(3, 20) = 0;
  Eigen::Isometry3d pose = translation(0.05, -0.02, 0.1);
  pose.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  WorkspaceBounds crop;
  crop.min = Eigen::Vector3d(-0.4, -0.3, 0.3);
  crop.max = Eigen::Vector3d(0.4, 0.3, 2.2);
  for (const ChannelOrder order : {ChannelOrder::kRgb, ChannelOrder::kBgr}) {
    for (const cv::Mat& depth : {millimetres, metres}) {
      const double depth_scale = depth.type() == CV_16UC1 ? 0.001 : 1.0;
      const RgbdFrame frame =
          RgbdFrame::from_mats("f", color, order, depth, depth_scale, {40, 40, 22, 3, width, height}, pose);
      for (const WorkspaceBounds& bounds : {crop, WorkspaceBounds::everywhere()}) {
        PointCloud expected;
        fuse_frames({frame, frame}, bounds, expected, Isa::kScalar);
        ASSERT_GT(expected.size(), 100u);
        expect_every_isa_gives(expected, {frame, frame}, bounds,
                               std::string(depth_scale == 1.0 ? "float32 depth" : "uint16 depth") +
                                   (order == ChannelOrder::kBgr ? ", bgr" : ", rgb") +
                                   (bounds.min.x() < -1 ? ", no crop" : ", cropped"));
      }
    }
  }
}

TEST(RgbdFrame, RejectsMismatchedSizesAndNonRigidPoses) {
  cv::Mat color(3, 4, CV_8UC3), depth(2, 4, CV_16UC1);
  EXPECT_THROW(RgbdFrame::from_mats("f", color, ChannelOrder::kRgb, depth, 0.001, kIntrinsics4x3,
                                    Eigen::Isometry3d::Identity()),
               Error);
  cv::Mat good_depth(3, 4, CV_16UC1);
  Eigen::Isometry3d scaled = Eigen::Isometry3d::Identity();
  scaled.linear() *= 2;
  EXPECT_THROW(RgbdFrame::from_mats("f", color, ChannelOrder::kRgb, good_depth, 0.001, kIntrinsics4x3, scaled), Error);
}

}  // namespace
}  // namespace remapdp::geometry
