// Mesh scenes: loading OBJ/PLY/glTF with assimp, and z-buffered RGB-D rendering that
// back-projects onto the surfaces it rendered.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "geometry_test_util.hpp"
#include "remapdp/geometry/fusion.hpp"
#include "remapdp/geometry/scene.hpp"

namespace remapdp::geometry {
namespace {

const PinholeIntrinsics kIntrinsics64x48{100, 100, 31.5, 23.5, 64, 48};

// A camera at the origin looking down world +z (OpenCV axes = world axes).
const Eigen::Isometry3d kIdentity = Eigen::Isometry3d::Identity();

std::string temp_file(const std::string& name, const std::string& text) {
  const auto path = std::filesystem::temp_directory_path() / name;
  std::ofstream(path) << text;
  return path.string();
}

TEST(Scene, LoadsTheTabletopObjWithMaterialColours) {
  const Scene scene = Scene::load(test::source_path("examples/data/scene/tabletop.obj"));
  EXPECT_EQ(scene.triangles().size(), 10u * 12u);
  bool found_red = false;
  for (const auto& triangle : scene.triangles()) {
    found_red = found_red || triangle.colors[0].isApprox(Eigen::Vector3d(0.85, 0.15, 0.12), 1e-6);
  }
  EXPECT_TRUE(found_red);
}

TEST(Scene, LoadsPerVertexColoursFromPly) {
  const std::string path = temp_file("remapdp_triangle.ply",
                                     "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                                     "property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n"
                                     "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
                                     "0 0 1 255 0 0\n1 0 1 0 255 0\n0 1 1 0 0 255\n3 0 1 2\n");
  const Scene scene = Scene::load(path);
  ASSERT_EQ(scene.triangles().size(), 1u);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const auto& color : scene.triangles()[0].colors) sum += color;
  EXPECT_TRUE(sum.isApprox(Eigen::Vector3d(1, 1, 1), 1e-6));
}

TEST(Scene, LoadsBaseColourFromGltf) {
  // One triangle, positions as an embedded base64 buffer (3 x vec3 float), green material.
  const std::string path = temp_file("remapdp_triangle.gltf", R"({
    "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
    "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "material": 0}]}],
    "materials": [{"pbrMetallicRoughness": {"baseColorFactor": [0.0, 1.0, 0.0, 1.0]}}],
    "buffers": [{"byteLength": 36,
                 "uri": "data:application/octet-stream;base64,AAAAAAAAAAAAAIA/AACAPwAAAAAAAIA/AAAAAAAAgD8AAIA/"}],
    "bufferViews": [{"buffer": 0, "byteLength": 36}],
    "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                   "min": [0, 0, 1], "max": [1, 1, 1]}]})");
  const Scene scene = Scene::load(path);
  ASSERT_EQ(scene.triangles().size(), 1u);
  EXPECT_TRUE(scene.triangles()[0].colors[0].isApprox(Eigen::Vector3d(0, 1, 0), 1e-6));
  EXPECT_TRUE(scene.triangles()[0].vertices[1].isApprox(Eigen::Vector3d(1, 0, 1), 1e-6));
}

TEST(Scene, MissingFileIsAnError) { EXPECT_THROW(Scene::load("/nonexistent/scene.obj"), Error); }

TEST(RenderRgbd, FrontoParallelPlaneHasConstantDepthAndItsColour) {
  Scene scene;
  scene.add_box({-5, -5, 1.2}, {5, 5, 1.3}, {1, 0, 0});
  cv::Mat color, depth;
  render_rgbd(scene, kIntrinsics64x48, kIdentity, 0.001, color, depth);
  for (int v = 0; v < 48; ++v) {
    for (int u = 0; u < 64; ++u) ASSERT_EQ(depth.at<std::uint16_t>(v, u), 1200) << u << "," << v;
  }
  const cv::Vec3b pixel = color.at<cv::Vec3b>(10, 10);
  EXPECT_GT(pixel[0], 150);
  EXPECT_EQ(pixel[1], 0);
  EXPECT_EQ(pixel[2], 0);
}

TEST(RenderRgbd, NearerSurfacesHideFartherOnesAndEmptyPixelsAreZero) {
  Scene scene;
  scene.add_box({-0.05, -0.05, 0.5}, {0.05, 0.05, 0.6}, {0, 0, 1});  // small, near, centred
  scene.add_box({-0.2, -0.2, 1.0}, {0.2, 0.2, 1.1}, {0, 1, 0});      // larger, behind it
  cv::Mat color, depth;
  render_rgbd(scene, kIntrinsics64x48, kIdentity, 0.001, color, depth, ChannelOrder::kBgr);
  EXPECT_EQ(depth.at<std::uint16_t>(23, 31), 500);
  EXPECT_GT(color.at<cv::Vec3b>(23, 31)[0], 0);  // blue, first channel in BGR
  EXPECT_EQ(depth.at<std::uint16_t>(23, 31 + 12), 1000);  // beside the near box: the far one
  EXPECT_EQ(depth.at<std::uint16_t>(0, 0), 0);
  EXPECT_EQ(color.at<cv::Vec3b>(0, 0), cv::Vec3b(0, 0, 0));
}

TEST(RenderRgbd, BackProjectedPixelsLieOnTheRenderedSlantedPlane) {
  // The plane z = 1 + 0.5 x seen from a camera that is not axis-aligned.
  Scene scene;
  Scene::Triangle a{{Eigen::Vector3d(-2, -2, 0), Eigen::Vector3d(2, -2, 2), Eigen::Vector3d(2, 2, 2)}, {}};
  Scene::Triangle b{{Eigen::Vector3d(-2, -2, 0), Eigen::Vector3d(2, 2, 2), Eigen::Vector3d(-2, 2, 0)}, {}};
  for (auto* t : {&a, &b}) t->colors = {Eigen::Vector3d(1, 1, 1), Eigen::Vector3d(1, 1, 1), Eigen::Vector3d(1, 1, 1)};
  scene.add_triangle(a);
  scene.add_triangle(b);
  const Eigen::Isometry3d pose = look_at_pose({0.3, -0.2, -0.5}, {0, 0, 1}, {0, -1, 0});
  cv::Mat color, depth;
  render_rgbd(scene, kIntrinsics64x48, pose, 0.0001, color, depth);
  const RgbdFrame frame =
      RgbdFrame::from_mats("slanted", color, ChannelOrder::kRgb, depth, 0.0001, kIntrinsics64x48, pose);
  PointCloud cloud;
  fuse_frames({frame}, WorkspaceBounds::everywhere(), cloud);
  ASSERT_EQ(cloud.size(), 64u * 48u);
  double worst = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i) worst = std::max(worst, std::abs(cloud.z[i] - (1 + 0.5 * cloud.x[i])));
  EXPECT_LT(worst, 2e-4);  // depth is quantised to 0.1 mm
}

}  // namespace
}  // namespace remapdp::geometry
