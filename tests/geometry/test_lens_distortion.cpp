// Cameras with lens distortion (OpenCV's plumb_bob model): undistortion maps, back-projection of a
// distorted camera, the zero-coefficient default, and depth registered to colour.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <unordered_map>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "geometry_test_util.hpp"
#include "remapdp/geometry/fusion.hpp"
#include "remapdp/geometry/observation_builder.hpp"
#include "remapdp/geometry/scene.hpp"
#include "remapdp/geometry/undistortion_map.hpp"
#include "remapdp/io/episode.hpp"

namespace remapdp::geometry {
namespace {

// A RealSense D455 colour stream at 640x480, as its CameraInfo reports it (the real-camera example).
const PinholeIntrinsics kD455Color{386.1, 385.7, 321.2, 242.9, 640, 480};
const LensDistortion kD455Lens{-0.0553, 0.0654, -0.0004, 0.0008, -0.0211};
// A wider-angle lens, whose distortion moves the image's corners by tens of pixels.
const LensDistortion kWideLens{-0.15, 0.03, 0.001, -0.001, 0.0};
constexpr double kVoxel = 0.005;  // the RoboTwin rig's voxel size, metres

cv::Matx33d lens_test_camera_matrix(const PinholeIntrinsics& k) { return {k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1}; }
cv::Vec<double, 5> lens_test_coefficients(const LensDistortion& d) { return {d.k1, d.k2, d.p1, d.p2, d.k3}; }

TEST(UndistortionMap, RaysReprojectOntoTheirPixelsThroughOpenCVsModel) {
  UndistortionMap map;
  map.update(kD455Color, kD455Lens, "d455");
  std::vector<cv::Point3d> rays;
  std::vector<cv::Point2d> pixels;
  for (int v = 0; v < kD455Color.height; v += 7) {
    for (int u = 0; u < kD455Color.width; u += 7) {
      const double* ray = map.rays() + 2 * (std::size_t(v) * kD455Color.width + u);
      rays.emplace_back(ray[0], ray[1], 1.0);
      pixels.emplace_back(u, v);
    }
  }
  std::vector<cv::Point2d> projected;
  cv::projectPoints(rays, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), lens_test_camera_matrix(kD455Color),
                    lens_test_coefficients(kD455Lens), projected);
  double worst = 0;
  for (std::size_t i = 0; i < pixels.size(); ++i) worst = std::max(worst, cv::norm(projected[i] - pixels[i]));
  EXPECT_LT(worst, 1e-6);
  // The corner's ray is pixels away from the pinhole ray: the map does undistort.
  EXPECT_GT(std::abs(map.rays()[0] - (0 - kD455Color.cx) / kD455Color.fx) * kD455Color.fx, 3.0);
}

TEST(UndistortionMap, FollowsACameraWhoseLensChanges) {
  const PinholeIntrinsics small{100, 100, 15.5, 11.5, 32, 24};
  UndistortionMap map;
  map.update(small, {-0.2, 0, 0, 0, 0}, "camera");
  const double before = map.rays()[0];
  map.update(small, {-0.1, 0, 0, 0, 0}, "camera");
  EXPECT_NE(map.rays()[0], before);
  UndistortionMap fresh;
  fresh.update(small, {-0.1, 0, 0, 0, 0}, "camera");
  EXPECT_EQ(map.rays()[0], fresh.rays()[0]);
}

// The pinhole path's bits are the published ones; a ray table's x = (x / z) z may round differently.
TEST(UndistortionMaps, GiveNoRaysForZeroCoefficients) {
  auto owned = testing::constant_frame(4, 3, 1000, {1, 2, 3}, {100, 100, 1.5, 1, 4, 3}, Eigen::Isometry3d::Identity());
  owned.frame.distortion = LensDistortion::from_coefficients({0.0, -0.0, 0.0, -0.0, 0.0});
  UndistortionMaps maps;
  EXPECT_EQ(maps.rays_for(0, owned.frame), nullptr);
  owned.frame.distortion.k1 = -0.1;
  EXPECT_NE(maps.rays_for(0, owned.frame), nullptr);
}

// Hashes points into cells one voxel wide, to find a cloud's nearest point to a query quickly.
class LensTestPointGrid {
 public:
  explicit LensTestPointGrid(const PointCloud& cloud) : cloud_(cloud) {
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      cells_[key(cell(cloud.x[i]), cell(cloud.y[i]), cell(cloud.z[i]))].push_back(i);
    }
  }
  // Distance from (x, y, z) to the nearest point, or infinity when none is within a voxel's cell.
  double nearest(float x, float y, float z) const {
    double best = std::numeric_limits<double>::infinity();
    const long cx = cell(x), cy = cell(y), cz = cell(z);
    for (long dx = -1; dx <= 1; ++dx)
      for (long dy = -1; dy <= 1; ++dy)
        for (long dz = -1; dz <= 1; ++dz) {
          const auto found = cells_.find(key(cx + dx, cy + dy, cz + dz));
          if (found == cells_.end()) continue;
          for (std::size_t i : found->second) {
            best = std::min(best,
                            std::hypot(double(cloud_.x[i]) - x, double(cloud_.y[i]) - y, double(cloud_.z[i]) - z));
          }
        }
    return best;
  }

 private:
  static long cell(float value) { return long(std::floor(value / kVoxel)); }
  static long key(long x, long y, long z) { return (x + (1 << 20)) << 42 | (y + (1 << 20)) << 21 | (z + (1 << 20)); }

  const PointCloud& cloud_;
  std::unordered_map<long, std::vector<std::size_t>> cells_;
};

// Distances from each point of `cloud` to its nearest point of `reference`.
std::vector<double> lens_test_nearest_distances(const PointCloud& cloud, const PointCloud& reference) {
  const LensTestPointGrid grid(reference);
  std::vector<double> distances;
  for (std::size_t i = 0; i < cloud.size(); ++i) distances.push_back(grid.nearest(cloud.x[i], cloud.y[i], cloud.z[i]));
  return distances;
}

// The tabletop seen by a pinhole camera, and the same view through a distorted lens: each distorted
// pixel takes the pinhole pixel nearest to where OpenCV's model says its ray lands (0 depth outside).
struct DistortedTabletop {
  cv::Mat pinhole_color, pinhole_depth, distorted_color, distorted_depth;
  Eigen::Isometry3d world_from_camera;

  DistortedTabletop() {
    const Scene scene = Scene::load(test::source_path("examples/data/scene/tabletop.obj"));
    const io::Episode episode = io::load_episode(test::source_path("examples/data/sample_episode/episode.json"));
    world_from_camera = rigid_inverse(episode.frames[0].cameras[1].camera_from_world);  // "front"
    render_rgbd(scene, kD455Color, world_from_camera, 0.001, pinhole_color, pinhole_depth);
    cv::Mat centres(kD455Color.height * kD455Color.width, 1, CV_64FC2), landings;
    for (int v = 0, i = 0; v < kD455Color.height; ++v)
      for (int u = 0; u < kD455Color.width; ++u, ++i) centres.at<cv::Vec2d>(i) = cv::Vec2d(u, v);
    const cv::Matx33d K = lens_test_camera_matrix(kD455Color);
    cv::undistortPoints(centres, landings, K, lens_test_coefficients(kWideLens), cv::noArray(), K,
                        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100, 1e-9));
    cv::Mat map_x(kD455Color.height, kD455Color.width, CV_32FC1), map_y(kD455Color.height, kD455Color.width, CV_32FC1);
    for (int v = 0, i = 0; v < kD455Color.height; ++v) {
      for (int u = 0; u < kD455Color.width; ++u, ++i) {
        map_x.at<float>(v, u) = float(std::round(landings.at<cv::Vec2d>(i)[0]));
        map_y.at<float>(v, u) = float(std::round(landings.at<cv::Vec2d>(i)[1]));
      }
    }
    cv::remap(pinhole_color, distorted_color, map_x, map_y, cv::INTER_NEAREST, cv::BORDER_CONSTANT, cv::Scalar::all(0));
    cv::remap(pinhole_depth, distorted_depth, map_x, map_y, cv::INTER_NEAREST, cv::BORDER_CONSTANT, cv::Scalar::all(0));
  }

  PointCloud pinhole_cloud() const { return fuse(pinhole_color, pinhole_depth, {}); }
  PointCloud distorted_cloud(const LensDistortion& lens) const { return fuse(distorted_color, distorted_depth, lens); }

 private:
  PointCloud fuse(const cv::Mat& color, const cv::Mat& depth, const LensDistortion& lens) const {
    PointCloud cloud;
    fuse_frames({RgbdFrame::from_mats("front", color, ChannelOrder::kRgb, depth, 0.001, kD455Color,
                                      world_from_camera, lens)},
                WorkspaceBounds::everywhere(), cloud);
    return cloud;
  }
};

// Each distorted pixel's point lies on its true ray, at the depth of a pinhole pixel at most half a
// pixel's diagonal away: within (0.71 px / fx) z of a pinhole point, under a voxel as far as 2.7 m.
TEST(LensDistortion, DistortedCameraGivesTheUndistortedCamerasCloudWithinAVoxel) {
  const DistortedTabletop tabletop;
  const PointCloud pinhole = tabletop.pinhole_cloud(), distorted = tabletop.distorted_cloud(kWideLens);
  ASSERT_GT(pinhole.size(), 80000u);
  // Barrel distortion sees a wider view than K alone, so part of the distorted image lands outside
  // the pinhole image and has no depth.
  EXPECT_GT(distorted.size(), pinhole.size() * 8 / 10);
  double worst = 0;
  for (double d : lens_test_nearest_distances(distorted, pinhole)) worst = std::max(worst, d);
  EXPECT_LT(worst, kVoxel);
  std::size_t covered = 0;
  for (double d : lens_test_nearest_distances(pinhole, distorted)) covered += d < kVoxel;
  EXPECT_GT(double(covered) / pinhole.size(), 0.9);
}

// A point moved along the table still lies near the true surface, so only those moved off it count.
TEST(LensDistortion, IgnoringTheCoefficientsMovesPointsOffTheSurfaces) {
  const DistortedTabletop tabletop;
  const PointCloud ignored = tabletop.distorted_cloud({});
  std::size_t far = 0;
  for (double d : lens_test_nearest_distances(ignored, tabletop.pinhole_cloud())) far += d >= kVoxel;
  EXPECT_GT(double(far) / ignored.size(), 0.15);
}

TEST(LensDistortion, ZeroCoefficientsGiveBitIdenticalCloudAndViews) {
  const io::Episode episode = io::load_episode(test::source_path("examples/data/sample_episode/episode.json"));
  const io::LoadedFrame loaded = io::load_frame(episode, 0);
  std::vector<RgbdFrame> zero = loaded.cameras;
  for (RgbdFrame& frame : zero) frame.distortion = LensDistortion::from_coefficients({0.0, -0.0, 0.0, -0.0, 0.0});
  ObservationBuilder pinhole(Rig::robotwin()), zero_lens(Rig::robotwin());
  const std::vector<RenderedView>& expected = pinhole.build(loaded.cameras);
  const std::vector<RenderedView>& actual = zero_lens.build(zero);
  ASSERT_GT(pinhole.cloud().size(), 1000u);
  EXPECT_TRUE(testing::same_points(pinhole.cloud(), zero_lens.cloud()));
  ASSERT_EQ(actual.size(), expected.size());
  for (std::size_t i = 0; i < expected.size(); ++i) {
    SCOPED_TRACE(expected[i].name);
    EXPECT_EQ(cv::norm(actual[i].rgb, expected[i].rgb, cv::NORM_INF), 0);
    EXPECT_EQ(std::memcmp(actual[i].pointmap.data, expected[i].pointmap.data,
                          expected[i].pointmap.total() * expected[i].pointmap.elemSize()),
              0);
  }
}

TEST(LensDistortion, RefusesNonFiniteCoefficients) {
  auto owned = testing::constant_frame(4, 3, 1000, {1, 2, 3}, {100, 100, 1.5, 1, 4, 3}, Eigen::Isometry3d::Identity());
  owned.frame.distortion.k2 = std::nan("");
  EXPECT_THROW(owned.frame.validate(), Error);
}

TEST(DepthRegistration, RefusesDepthIntrinsicsThatDifferFromColour) {
  auto owned = testing::constant_frame(4, 3, 1000, {1, 2, 3}, {100, 100, 1.5, 1, 4, 3}, Eigen::Isometry3d::Identity());
  owned.frame.name = "wrist";
  owned.frame.depth_intrinsics = PinholeIntrinsics{90, 90, 1.5, 1, 4, 3};
  try {
    owned.frame.validate();
    FAIL() << "unregistered depth was accepted";
  } catch (const Error& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("wrist: depth intrinsics (fx=90 fy=90 cx=1.5 cy=1 4x3) differ from colour intrinsics "
                           "(fx=100 fy=100 cx=1.5 cy=1 4x3)"),
              std::string::npos)
        << message;
    EXPECT_NE(message.find("register depth to colour"), std::string::npos) << message;
  }
}

TEST(DepthRegistration, AcceptsDepthIntrinsicsEqualToColour) {
  auto owned = testing::constant_frame(4, 3, 1000, {1, 2, 3}, {100, 100, 1.5, 1, 4, 3}, Eigen::Isometry3d::Identity());
  owned.frame.depth_intrinsics = owned.frame.intrinsics;
  EXPECT_NO_THROW(owned.frame.validate());
}

TEST(DepthRegistration, RefusesDepthOfAnotherSizeWithTheAdvice) {
  cv::Mat color(3, 4, CV_8UC3, cv::Scalar::all(0)), depth(2, 4, CV_16UC1, cv::Scalar::all(0));
  try {
    RgbdFrame::from_mats("wrist", color, ChannelOrder::kRgb, depth, 0.001, {100, 100, 1.5, 1, 4, 3},
                         Eigen::Isometry3d::Identity());
    FAIL() << "depth of another size was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("wrist: depth is 4x2, colour is 4x3: register depth to colour"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace remapdp::geometry
