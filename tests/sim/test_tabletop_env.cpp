// sim/tabletop_env.hpp and sim/tabletop_rig.hpp: the cameras' frames are a function of the seed
// and the actions, they show the gripper, open and closed apart, and the bundled rig file is the
// rig the SDK builds.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "../support/test_support.hpp"
#include "remapdp/io/rig_json.hpp"
#include "remapdp/sim/scripted_expert.hpp"
#include "remapdp/sim/tabletop_env.hpp"
#include "remapdp/sim/tabletop_rig.hpp"

namespace remapdp::sim {
namespace {

// Copies of the images the env's frames view, since the next step overwrites them.
std::vector<cv::Mat> copy_images(const TabletopEnv& env) {
  std::vector<cv::Mat> images;
  for (int i = 0; i < TabletopCameras::kCount; ++i) {
    images.push_back(env.cameras().color(i).clone());
    images.push_back(env.cameras().depth(i).clone());
  }
  return images;
}

bool identical(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0;
}

// The images of `steps` expert steps from `seed`'s layout.
std::vector<std::vector<cv::Mat>> film_expert(std::uint64_t seed, int steps) {
  TabletopEnv env;
  ScriptedExpert expert;
  env.reset(seed);
  std::vector<std::vector<cv::Mat>> film{copy_images(env)};
  for (int t = 0; t < steps; ++t) {
    env.step(expert.act(env.task().state()));
    film.push_back(copy_images(env));
  }
  return film;
}

// Pixels of the gripper's blue within `radius` pixels of where camera `i` sees the grasp point.
int gripper_pixels_near_grasp_point(const TabletopEnv& env, int i, int radius) {
  const TabletopCameras& cameras = env.cameras();
  const Eigen::Vector3d in_camera =
      geometry::rigid_inverse(cameras.world_from_camera()[i]) * env.task().state().gripper;
  const Eigen::Vector2d pixel = cameras.intrinsics().project(in_camera);
  int count = 0;
  const cv::Mat& color = cameras.color(i);
  for (int v = std::max(0, int(pixel.y()) - radius); v < std::min(color.rows, int(pixel.y()) + radius); ++v) {
    for (int u = std::max(0, int(pixel.x()) - radius); u < std::min(color.cols, int(pixel.x()) + radius); ++u) {
      const cv::Vec3b rgb = color.at<cv::Vec3b>(v, u);
      count += rgb[2] > rgb[0] + 60 && rgb[2] > rgb[1] + 60;
    }
  }
  return count;
}

TEST(TabletopEnv, SameSeedAndActionsGiveBitIdenticalFrames) {
  const auto first = film_expert(21, 12), second = film_expert(21, 12);
  for (std::size_t t = 0; t < first.size(); ++t) {
    for (std::size_t k = 0; k < first[t].size(); ++k) EXPECT_TRUE(identical(first[t][k], second[t][k])) << t;
  }
  const auto other = film_expert(22, 0);
  EXPECT_FALSE(identical(first[0][0], other[0][0]));
}

TEST(TabletopEnv, ObservationIsTheCamerasFramesAndTheRobotState) {
  TabletopEnv env;
  const TabletopObservation& observation = env.reset(4);
  ASSERT_EQ(observation.frames.size(), 3u);
  EXPECT_EQ(observation.frames[0].name, "head");
  EXPECT_EQ(observation.frames[2].intrinsics.width, 320);
  const auto state = env.task().state().robot_state();
  EXPECT_EQ(observation.state, std::vector<float>(state.begin(), state.end()));
  env.step(std::vector<float>{0.0f, -0.1f, 0.9f, 0.0f});
  const auto moved = env.task().state().robot_state();
  EXPECT_EQ(observation.state, std::vector<float>(moved.begin(), moved.end()));
  EXPECT_EQ(observation.state[3], 0.5f);
}

TEST(TabletopEnv, EveryCameraSeesTheGripperAroundTheGraspPoint) {
  TabletopEnv env;
  env.reset(8);
  for (int i = 0; i < TabletopCameras::kCount; ++i) {
    EXPECT_GT(gripper_pixels_near_grasp_point(env, i, 30), 50) << env.cameras().names()[i];
  }
}

TEST(TabletopEnv, ClosingTheGripperChangesEveryCamerasImage) {
  TabletopEnv env;
  env.reset(8);
  const std::vector<cv::Mat> open = copy_images(env);
  for (int t = 0; t < 2; ++t) env.step(TabletopAction{env.task().state().gripper, 0.0});
  ASSERT_EQ(env.task().state().opening, 0.0);
  for (int i = 0; i < TabletopCameras::kCount; ++i) {
    EXPECT_FALSE(identical(open[2 * i], env.cameras().color(i))) << env.cameras().names()[i];
  }
}

TEST(TabletopRig, BundledFileIsTheSdksTabletopRig) {
  const geometry::Rig file = io::load_rig(test::source_path("examples/data/sim/tabletop_rig.json"));
  EXPECT_EQ(io::rig_to_json(file), io::rig_to_json(tabletop_rig()));
}

}  // namespace
}  // namespace remapdp::sim
