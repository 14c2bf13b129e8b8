// `remapdp render-episode`: renders a mesh scene with four 320x240 RGB-D cameras into an episode
// (episode.json + PNGs); this is how examples/data/sample_episode was made.
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <opencv2/imgcodecs.hpp>

#include "commands.hpp"
#include "remapdp/geometry/camera.hpp"
#include "remapdp/geometry/scene.hpp"
#include "remapdp/io/episode.hpp"
#include "remapdp/io/rig_json.hpp"

namespace remapdp::cli {
namespace {

struct RenderEpisodeOptions {
  std::string scene;
  std::string out;
  std::string rig;
  int frames = 3;
};

// Four cameras around the RoboTwin table: two fixed, two "wrist" cameras that move with frame t.
std::vector<std::pair<std::string, Eigen::Isometry3d>> camera_poses(int t) {
  const double s = 0.04 * t;
  const Eigen::Vector3d up(0, 0, 1);
  return {{"head", geometry::look_at_pose({0.0, -0.65, 1.35}, {0.0, 0.0, 0.74}, up)},
          {"front", geometry::look_at_pose({0.05, 0.75, 1.15}, {0.0, -0.05, 0.76}, up)},
          {"left_wrist", geometry::look_at_pose({-0.45 + s, -0.25, 1.10 - s}, {-0.2, -0.02, 0.76}, up)},
          {"right_wrist", geometry::look_at_pose({0.45 - s, -0.2, 1.05}, {0.15 - s, 0.05, 0.78}, up)}};
}

void render_episode(const RenderEpisodeOptions& options) {
  require(options.frames >= 1, "--frames must be at least 1, got ", options.frames);
  const geometry::Scene scene = geometry::Scene::load(options.scene);
  std::filesystem::create_directories(options.out);
  const int width = 320, height = 240;
  const double focal = 0.5 * width / std::tan(69.0 / 2 * geometry::kPi / 180);  // RealSense-like 69 degrees
  const geometry::PinholeIntrinsics intrinsics{focal, focal, (width - 1) / 2.0, (height - 1) / 2.0, width, height};
  io::Episode episode;
  episode.rig = options.rig.empty() ? geometry::Rig::robotwin() : io::load_rig(options.rig);
  cv::Mat color, depth;
  for (int t = 0; t < options.frames; ++t) {
    io::EpisodeFrame frame;
    for (const auto& [name, world_from_camera] : camera_poses(t)) {
      geometry::render_rgbd(scene, intrinsics, world_from_camera, 0.001, color, depth, geometry::ChannelOrder::kBgr);
      const std::string stem = name + "_" + std::to_string(t);
      require(cv::imwrite(options.out + "/" + stem + ".png", color), options.out, ": cannot write ", stem, ".png");
      require(cv::imwrite(options.out + "/" + stem + "_depth.png", depth), options.out, ": cannot write ", stem,
              "_depth.png");
      frame.cameras.push_back({name, stem + ".png", stem + "_depth.png", 0.001, intrinsics.matrix(),
                               geometry::rigid_inverse(world_from_camera)});
    }
    // A 28-value robot state (arms, grippers, end poses) that moves smoothly with t.
    for (int i = 0; i < 28; ++i) frame.state.push_back(float(0.1 * std::sin(0.3 * t + i)));
    episode.frames.push_back(frame);
  }
  io::save_episode(episode, options.out + "/episode.json");
}

}  // namespace

void add_render_episode_command(CLI::App& app) {
  auto options = std::make_shared<RenderEpisodeOptions>();
  CLI::App* command = app.add_subcommand("render-episode", "Render a mesh scene into an RGB-D episode");
  command->add_option("--scene", options->scene, "Mesh scene (OBJ, PLY, glTF)")->required();
  command->add_option("--out", options->out, "Output folder for episode.json and the PNGs")->required();
  command->add_option("--frames", options->frames, "Number of frames")->capture_default_str();
  command->add_option("--rig", options->rig, "Rig JSON to embed (default: the RoboTwin rig)");
  command->callback([options] { render_episode(*options); });
}

}  // namespace remapdp::cli
