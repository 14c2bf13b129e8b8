// `remapdp render-episode`: renders a mesh scene with four 320x240 RGB-D cameras into an episode
// (episode.json + PNGs); this is how examples/data/sample_episode was made.
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <opencv2/imgcodecs.hpp>

#include "commands.hpp"
#include "sample_cameras.hpp"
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
  int control_steps = 3;
};

void render_episode(const RenderEpisodeOptions& options) {
  require(options.control_steps >= 1, "--control-steps must be at least 1, got ", options.control_steps);
  const geometry::Scene scene = geometry::Scene::load(options.scene);
  std::filesystem::create_directories(options.out);
  const geometry::PinholeIntrinsics intrinsics = sample_intrinsics();
  io::Episode episode;
  episode.rig = options.rig.empty() ? geometry::Rig::robotwin() : io::load_rig(options.rig);
  cv::Mat color, depth;
  for (int t = 0; t < options.control_steps; ++t) {
    io::EpisodeFrame frame;
    for (const auto& [name, world_from_camera] : sample_camera_poses(t)) {
      geometry::render_rgbd(scene, intrinsics, world_from_camera, 0.001, color, depth, geometry::ChannelOrder::kBgr);
      const std::string stem = name + "_" + std::to_string(t);
      require(cv::imwrite(options.out + "/" + stem + ".png", color), options.out, ": cannot write ", stem, ".png");
      require(cv::imwrite(options.out + "/" + stem + "_depth.png", depth), options.out, ": cannot write ", stem,
              "_depth.png");
      frame.cameras.push_back({name, stem + ".png", stem + "_depth.png", 0.001, intrinsics.matrix(),
                               geometry::rigid_inverse(world_from_camera), geometry::LensDistortion{}});
    }
    frame.state = sample_state(t);
    episode.frames.push_back(frame);
  }
  io::save_episode(episode, options.out + "/episode.json");
}

}  // namespace

void add_render_episode_command(CLI::App& app) {
  auto options = std::make_shared<RenderEpisodeOptions>();
  CLI::App* command = app.add_subcommand("render-episode", "Render a mesh scene into an RGB-D episode");
  command->add_option("--scene", options->scene, "mesh scene (OBJ, PLY, glTF)")->required();
  command->add_option("--out", options->out, "main output: the folder for episode.json and the PNGs")->required();
  command->add_option("--control-steps", options->control_steps, "number of control steps, one camera frame each")
      ->capture_default_str();
  command->add_option("--rig", options->rig, "rig JSON file to embed (default: the RoboTwin rig)");
  command->callback([options] { render_episode(*options); });
}

}  // namespace remapdp::cli
