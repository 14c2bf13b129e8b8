// Whole observations (fusion, crop, voxel grid, three views) against the Python reference of the
// published algorithm on several scenes: identical masks and colours, PointMaps to 1e-6.
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "geometry_test_util.hpp"
#include "remapdp/geometry/observation_builder.hpp"
#include "remapdp/io/episode.hpp"
#include "remapdp/io/npy.hpp"

namespace remapdp::geometry {
namespace {

template <typename T>
void expect_image_equals(const cv::Mat& ours, const std::string& path, int channels, double tolerance) {
  const io::NpyArray expected = io::read_npy(path);
  ASSERT_EQ(expected.element_count(), ours.total() * channels) << path;
  const T* theirs = expected.data<T>(path);
  ASSERT_TRUE(ours.isContinuous());
  const T* mine = ours.ptr<T>();
  std::size_t different = 0, first = 0;
  double worst = 0;
  for (std::size_t i = 0; i < expected.element_count(); ++i) {
    const double error = std::abs(double(mine[i]) - double(theirs[i]));
    if (error > tolerance && different++ == 0) first = i;
    worst = std::max(worst, error);
  }
  EXPECT_EQ(different, 0u) << path << ": max error " << worst << ", first at element " << first;
}

class ObservationVsPythonReference : public ::testing::TestWithParam<std::string> {};

TEST_P(ObservationVsPythonReference, ViewsMatchThePublishedAlgorithm) {
  const std::string scene = test::test_data("geometry/views/" + GetParam());
  const io::Episode episode = io::load_episode(scene + "/episode.json");
  ASSERT_TRUE(episode.rig.has_value());
  ObservationBuilder builder(*episode.rig);
  for (std::size_t f = 0; f < episode.frames.size(); ++f) {
    const io::LoadedFrame frame = io::load_frame(episode, f);
    const auto& views = builder.build(frame.cameras);
    ASSERT_EQ(views.size(), episode.rig->views.size());
    for (const RenderedView& view : views) {
      SCOPED_TRACE("frame " + std::to_string(f) + " view " + view.name);
      const std::string stem = scene + "/expected/frame_" + std::to_string(f) + "/" + view.name;
      expect_image_equals<std::uint8_t>(view.valid, stem + "_valid.npy", 1, 0);
      expect_image_equals<std::uint8_t>(view.rgb, stem + "_rgb.npy", 3, 0);
      expect_image_equals<float>(view.pointmap, stem + "_pointmap.npy", 3, 1e-6);
      expect_image_equals<float>(view.depth, stem + "_depth.npy", 1, 1e-6);
      EXPECT_GT(cv::countNonZero(view.valid), 0);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Scenes, ObservationVsPythonReference,
                         ::testing::Values("sample_robotwin", "sample_small_splats", "synthetic"));

TEST(ObservationBuilder, RebuildingTheSameFramesGivesTheSameViewsInTheSameBuffers) {
  const io::Episode episode = io::load_episode(test::source_path("examples/data/sample_episode/episode.json"));
  const io::LoadedFrame frame = io::load_frame(episode, 0);
  ObservationBuilder builder(Rig::robotwin());
  const auto& first = builder.build(frame.cameras);
  const cv::Mat rgb = first[0].rgb.clone();
  const std::uint8_t* storage = first[0].rgb.data;
  const auto& second = builder.build(frame.cameras);
  EXPECT_EQ(second[0].rgb.data, storage);
  EXPECT_EQ(cv::norm(second[0].rgb, rgb, cv::NORM_INF), 0);
}

// Frame 2 of the sample has more voxels than frame 1 (46k against 36k): the buffers sized by the
// first frame's pixels already hold it, and the views are those of a fresh builder.
TEST(ObservationBuilder, AFrameWithMoreVoxelsReusesTheBuffers) {
  const io::Episode episode = io::load_episode(test::source_path("examples/data/sample_episode/episode.json"));
  const io::LoadedFrame smaller = io::load_frame(episode, 1), larger = io::load_frame(episode, 2);
  ObservationBuilder builder(Rig::robotwin());
  builder.build(smaller.cameras);
  const std::size_t voxels_before = builder.voxels().size();
  const double* means = builder.voxels().x.data();
  const float* packed = builder.voxels().xyz32.data();
  const auto& views = builder.build(larger.cameras);
  ASSERT_GT(builder.voxels().size(), voxels_before);
  EXPECT_EQ(builder.voxels().x.data(), means);
  EXPECT_EQ(builder.voxels().xyz32.data(), packed);
  ObservationBuilder fresh(Rig::robotwin());
  const auto& expected = fresh.build(larger.cameras);
  for (std::size_t v = 0; v < views.size(); ++v) {
    SCOPED_TRACE(views[v].name);
    EXPECT_EQ(cv::norm(views[v].rgb, expected[v].rgb, cv::NORM_INF), 0);
    EXPECT_EQ(cv::norm(views[v].pointmap, expected[v].pointmap, cv::NORM_INF), 0);
  }
}

TEST(ObservationBuilder, ViewsRenderedOnAPoolEqualTheSerialOnes) {
  const io::Episode episode = io::load_episode(test::source_path("examples/data/sample_episode/episode.json"));
  const io::LoadedFrame frame = io::load_frame(episode, 1);
  ObservationBuilder serial(Rig::robotwin());
  const auto& expected = serial.build(frame.cameras);
  for (int threads : {2, 3}) {
    ThreadPool pool(threads);
    ObservationBuilder builder(Rig::robotwin());
    const auto& views = builder.build(frame.cameras, &pool);
    ASSERT_EQ(views.size(), expected.size());
    for (std::size_t v = 0; v < views.size(); ++v) {
      SCOPED_TRACE(std::to_string(threads) + " threads, view " + views[v].name);
      EXPECT_EQ(cv::norm(views[v].rgb, expected[v].rgb, cv::NORM_INF), 0);
      EXPECT_EQ(cv::norm(views[v].valid, expected[v].valid, cv::NORM_INF), 0);
      EXPECT_EQ(cv::norm(views[v].pointmap, expected[v].pointmap, cv::NORM_INF), 0);
      EXPECT_EQ(cv::norm(views[v].depth, expected[v].depth, cv::NORM_INF), 0);
    }
  }
}

// The SIMD kernels are checked against the scalar references on real frames.
TEST(ObservationKernels, EveryIsaGivesTheSameCloudVoxelsAndViews) {
  const io::Episode episode = io::load_episode(test::source_path("examples/data/sample_episode/episode.json"));
  const io::LoadedFrame frame = io::load_frame(episode, 2);
  const Rig rig = Rig::robotwin();
  PointCloud scalar_cloud;
  fuse_frames(frame.cameras, rig.workspace, scalar_cloud, Isa::kScalar);
  ASSERT_GT(scalar_cloud.size(), 100000u);
  VoxelGrid grid(rig.voxel_size);
  VoxelCloud scalar_voxels;
  grid.down_sample(scalar_cloud, scalar_voxels, Isa::kScalar);
  Reprojector reprojector(rig.width, rig.height);
  for (const Isa isa : test::available_isas()) {
    SCOPED_TRACE(isa_name(isa));
    PointCloud cloud;
    fuse_frames(frame.cameras, rig.workspace, cloud, isa);
    EXPECT_TRUE(testing::same_points(scalar_cloud, cloud));
    VoxelCloud voxels;
    grid.down_sample(scalar_cloud, voxels, isa);
    ASSERT_EQ(scalar_voxels.size(), voxels.size());
    for (std::size_t i = 0; i < scalar_voxels.size(); ++i) {
      ASSERT_EQ(scalar_voxels.x[i], voxels.x[i]) << i;
      ASSERT_EQ(scalar_voxels.r[i], voxels.r[i]) << i;
    }
    for (const OutOfView mode : {OutOfView::kClampToBorder, OutOfView::kDiscard}) {
      for (const RigView& rig_view : rig.views) {
        RenderedView scalar_view, view;
        reprojector.render(scalar_voxels, rig.camera(rig_view), rig.reprojection_options(mode), scalar_view,
                           Isa::kScalar);
        reprojector.render(scalar_voxels, rig.camera(rig_view), rig.reprojection_options(mode), view, isa);
        EXPECT_EQ(cv::norm(scalar_view.rgb, view.rgb, cv::NORM_INF), 0) << rig_view.name;
        EXPECT_EQ(cv::norm(scalar_view.pointmap, view.pointmap, cv::NORM_INF), 0) << rig_view.name;
        EXPECT_EQ(cv::norm(scalar_view.valid, view.valid, cv::NORM_INF), 0) << rig_view.name;
        EXPECT_EQ(cv::norm(scalar_view.depth, view.depth, cv::NORM_INF), 0) << rig_view.name;
      }
    }
  }
}

}  // namespace
}  // namespace remapdp::geometry
