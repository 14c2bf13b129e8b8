// Z-buffered square-splat rendering into a virtual view: known pixels, rounding, the border clamp,
// depth order and ties, empty clouds, channel order.
#include <cstdint>
#include <initializer_list>

#include <gtest/gtest.h>

#include "remapdp/geometry/reprojection.hpp"

namespace remapdp::geometry {
namespace {

struct Point {
  double x, y, z, r, g, b;
};

VoxelCloud cloud_of(std::initializer_list<Point> points) {
  VoxelCloud cloud;
  cloud.resize(points.size());
  std::size_t i = 0;
  for (const Point& p : points) {
    cloud.x[i] = p.x, cloud.y[i] = p.y, cloud.z[i] = p.z, cloud.r[i] = p.r, cloud.g[i] = p.g, cloud.b[i] = p.b;
    ++i;
  }
  cloud.pack();
  return cloud;
}

// Looks down world +z with world +x right and world +y down the image, 90 degrees vertical fov.
VirtualCamera axis_camera(int width, int height) {
  return VirtualCamera::look_at({0, 0, 0}, {0, 0, 1}, {0, -1, 0}, 90, width, height);
}

RenderedView render(const VoxelCloud& cloud, const VirtualCamera& camera, ReprojectionOptions options = {}) {
  Reprojector reprojector(camera.width, camera.height);
  RenderedView view;
  reprojector.render(cloud, camera, options, view);
  return view;
}

int valid_count(const RenderedView& view) { return cv::countNonZero(view.valid); }

TEST(Reprojection, PointPaintsASquareOfTwoRPlusOnePixelsAroundItsPixel) {
  const VirtualCamera camera = axis_camera(11, 11);
  const RenderedView view = render(cloud_of({{0, 0, 1, 1.0, 0.5, 0.0}}), camera);
  EXPECT_EQ(valid_count(view), 9);
  for (int y = 4; y <= 6; ++y) {
    for (int x = 4; x <= 6; ++x) {
      ASSERT_EQ(view.valid.at<std::uint8_t>(y, x), 1) << x << "," << y;
      EXPECT_EQ(view.rgb.at<cv::Vec3b>(y, x), cv::Vec3b(255, 128, 0));  // 0.5 * 255 = 127.5 -> 128 (even)
      EXPECT_EQ(view.pointmap.at<cv::Vec3f>(y, x), cv::Vec3f(0, 0, 1));
      EXPECT_EQ(view.depth.at<float>(y, x), 1.0f);
    }
  }
  EXPECT_EQ(view.rgb.at<cv::Vec3b>(3, 5), cv::Vec3b(0, 0, 0));
  EXPECT_EQ(view.pointmap.at<cv::Vec3f>(5, 3), cv::Vec3f(0, 0, 0));
}

TEST(Reprojection, WorldDirectionsMapToTheExpectedImageSides) {
  const VirtualCamera camera = axis_camera(21, 21);
  ReprojectionOptions single;
  single.point_size = 1;
  // u = 0.5 * umax lands at px = 0.75 * 20 = 15; world +y is down the image.
  const RenderedView view = render(cloud_of({{0.5 * camera.umax, 0.5 * camera.vmax, 1, 1, 1, 1}}), camera, single);
  EXPECT_EQ(valid_count(view), 1);
  EXPECT_EQ(view.valid.at<std::uint8_t>(15, 15), 1);
}

TEST(Reprojection, RoundsPixelCoordinatesHalfToEven) {
  // On the optical axis of a 6-wide (8-wide) image px is exactly 2.5 (3.5): numpy's round gives 2 (4).
  ReprojectionOptions single;
  single.point_size = 1;
  const VirtualCamera six = axis_camera(6, 6), eight = axis_camera(8, 8);
  ASSERT_EQ(six.pixel(six.to_camera({0, 0, 1})).x(), 2.5);
  ASSERT_EQ(eight.pixel(eight.to_camera({0, 0, 1})).x(), 3.5);
  EXPECT_EQ(render(cloud_of({{0, 0, 1, 1, 1, 1}}), six, single).valid.at<std::uint8_t>(2, 2), 1);
  EXPECT_EQ(render(cloud_of({{0, 0, 1, 1, 1, 1}}), eight, single).valid.at<std::uint8_t>(4, 4), 1);
}

TEST(Reprojection, PublishedModeClampsOutOfViewPointsToTheBorder) {
  const VirtualCamera camera = axis_camera(11, 11);
  // Far right and far up: clamped to column 10, row 0; the splat is clipped at the corner.
  const RenderedView view = render(cloud_of({{5.0, -5.0, 1, 0, 1, 0}}), camera);
  EXPECT_EQ(valid_count(view), 4);
  for (int y = 0; y <= 1; ++y) {
    for (int x = 9; x <= 10; ++x) EXPECT_EQ(view.valid.at<std::uint8_t>(y, x), 1);
  }
}

TEST(Reprojection, DiscardOptionDropsOutOfViewPoints) {
  const VirtualCamera camera = axis_camera(11, 11);
  ReprojectionOptions discard;
  discard.out_of_view = OutOfView::kDiscard;
  EXPECT_EQ(valid_count(render(cloud_of({{5.0, -5.0, 1, 0, 1, 0}}), camera, discard)), 0);
  EXPECT_EQ(valid_count(render(cloud_of({{0, 0, 1, 0, 1, 0}}), camera, discard)), 9);
}

TEST(Reprojection, NearerPointWinsWhateverTheOrder) {
  const VirtualCamera camera = axis_camera(11, 11);
  const Point near{0, 0, 1, 1, 0, 0}, far{0, 0, 2, 0, 0, 1};
  for (const VoxelCloud& cloud : {cloud_of({near, far}), cloud_of({far, near})}) {
    const RenderedView view = render(cloud, camera);
    EXPECT_EQ(view.rgb.at<cv::Vec3b>(5, 5), cv::Vec3b(255, 0, 0));
    EXPECT_EQ(view.depth.at<float>(5, 5), 1.0f);
  }
}

TEST(Reprojection, OnEqualDepthTheLaterPointWinsAsFarToNearStablePaintingGives) {
  const VirtualCamera camera = axis_camera(21, 21);
  // Same camera z = 1, one pixel apart: their 3x3 squares overlap in two columns.
  const double step = (camera.umax - camera.umin) / 20;
  const RenderedView view = render(cloud_of({{0, 0, 1, 1, 0, 0}, {step, 0, 1, 0, 0, 1}}), camera);
  EXPECT_EQ(view.rgb.at<cv::Vec3b>(10, 9), cv::Vec3b(255, 0, 0));   // only the first covers column 9
  EXPECT_EQ(view.rgb.at<cv::Vec3b>(10, 10), cv::Vec3b(0, 0, 255));  // overlap: the second (later) wins
  EXPECT_EQ(view.rgb.at<cv::Vec3b>(10, 11), cv::Vec3b(0, 0, 255));
  EXPECT_EQ(view.pointmap.at<cv::Vec3f>(10, 10)[0], float(step));
}

TEST(Reprojection, PointsAtOrBehindTheNearPlaneAreNotDrawn) {
  const VirtualCamera camera = axis_camera(11, 11);
  EXPECT_EQ(valid_count(render(cloud_of({{0, 0, 0.01, 1, 1, 1}, {0, 0, -1, 1, 1, 1}}), camera)), 0);
  EXPECT_EQ(valid_count(render(cloud_of({{0, 0, 0.0101, 1, 1, 1}}), camera)), 9);
}

TEST(Reprojection, EmptyCloudClearsEveryImage) {
  const VirtualCamera camera = axis_camera(11, 11);
  Reprojector reprojector(11, 11);
  RenderedView view;
  reprojector.render(cloud_of({{0, 0, 1, 1, 1, 1}}), camera, {}, view);
  ASSERT_EQ(valid_count(view), 9);
  reprojector.render(VoxelCloud{}, camera, {}, view);
  EXPECT_EQ(valid_count(view), 0);
  EXPECT_EQ(cv::countNonZero(view.rgb.reshape(1)), 0);
  EXPECT_EQ(cv::countNonZero(view.pointmap.reshape(1)), 0);
  EXPECT_EQ(cv::countNonZero(view.depth), 0);
}

TEST(Reprojection, BgrChannelOrderSwapsRedAndBlue) {
  ReprojectionOptions bgr;
  bgr.channel_order = ChannelOrder::kBgr;
  const RenderedView view = render(cloud_of({{0, 0, 1, 1.0, 0.2, 0.0}}), axis_camera(11, 11), bgr);
  EXPECT_EQ(view.rgb.at<cv::Vec3b>(5, 5), cv::Vec3b(0, 51, 255));
}

TEST(Reprojection, ColoursAreClippedToTheByteRange) {
  const RenderedView view = render(cloud_of({{0, 0, 1, 1.2, -0.1, 0.999}}), axis_camera(11, 11));
  EXPECT_EQ(view.rgb.at<cv::Vec3b>(5, 5), cv::Vec3b(255, 0, 255));
}

TEST(Reprojection, PointSizeSetsTheSquareHalfWidth) {
  const VirtualCamera camera = axis_camera(11, 11);
  for (const auto& [point_size, pixels] : {std::pair{0, 1}, {1, 1}, {2, 9}, {3, 9}, {4, 25}}) {
    ReprojectionOptions options;
    options.point_size = point_size;
    EXPECT_EQ(valid_count(render(cloud_of({{0, 0, 1, 1, 1, 1}}), camera, options)), pixels) << point_size;
  }
}

TEST(Reprojection, RefusesACloudWhoseMeansChangedWithoutPack) {
  VoxelCloud cloud;
  cloud.resize(1);
  Reprojector reprojector(11, 11);
  RenderedView view;
  EXPECT_THROW(reprojector.render(cloud, axis_camera(11, 11), {}, view), Error);
}

TEST(Reprojection, RejectsACameraOfAnotherSize) {
  Reprojector reprojector(11, 11);
  RenderedView view;
  EXPECT_THROW(reprojector.render(VoxelCloud{}, axis_camera(12, 11), {}, view), Error);
}

}  // namespace
}  // namespace remapdp::geometry
