// `remapdp demo`: the main job on the bundled default. The bundled trained tabletop policy runs a
// few seeded evaluation episodes in closed loop, in the fast mode this machine supports; it prints
// their outcomes, the success rate and the latency, and films every episode.
// With --published-size, three RGB-D cameras film the tabletop mesh scene over a few control steps
// instead, each reprojected, encoded and sampled by a policy of the published size (by default a
// seeded, UNTRAINED one: its actions are meaningless motion), for the latency at that size.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <opencv2/imgcodecs.hpp>

#include "bundled_data.hpp"
#include "closed_loop_eval.hpp"
#include "commands.hpp"
#include "progress.hpp"
#include "remapdp/diffusion/noise.hpp"
#include "remapdp/geometry/scene.hpp"
#include "remapdp/io/npy.hpp"
#include "remapdp/io/rig_json.hpp"
#include "remapdp/policy.hpp"
#include "sample_cameras.hpp"
#include "sampling_options.hpp"
#include "seeded_model.hpp"
#include "trajectory_plot.hpp"
#include "view_pictures.hpp"

namespace remapdp::cli {
namespace {

struct DemoOptions {
  std::string out = "out/demo", model, data;
  bool published_size = false;
  int episodes = 5;
  int control_steps = 3;
  SamplingOptions run;
  bool sampler_given = false, weights_given = false;
};

// The closed-loop demo: eval's episodes, every one filmed, in the fast mode unless told otherwise.
void run_closed_loop_demo(const DemoOptions& o) {
  EvalOptions eval;
  eval.command = "demo";
  eval.model = o.model;
  eval.out = o.out;
  eval.episodes = o.episodes;
  eval.video_episodes.clear();
  for (int k = 0; k < o.episodes; ++k) eval.video_episodes.push_back(k);
  eval.run = o.run;
  if (!o.sampler_given) eval.run.sampler = "ddim";
  if (!o.weights_given) eval.run.weights = fast_weight_format();
  run_eval(eval);
}

std::string demo_model(const DemoOptions& o, const std::string& data) {
  if (!o.model.empty()) return o.model;
  const std::string path = o.out + "/demo_model.rmap";
  if (!std::filesystem::exists(path)) {
    std::printf("writing a seeded, UNTRAINED policy of the published size to %s (once) ...\n", path.c_str());
    const nlohmann::json config = io::read_json_file(data + "/published_model_config.json");
    tools::write_seeded_model(config.at("model"), 0, io::DType::kF32, path);
  }
  return path;
}

void run_published_size_demo(const DemoOptions& o) {
  require(o.control_steps >= 1, "--control-steps must be at least 1, got ", o.control_steps);
  o.run.check();
  const Progress progress("demo");
  std::filesystem::create_directories(o.out);
  const std::string data = o.data.empty() ? bundled_data_dir("scene/tabletop.obj", "demo", "; pass --data") : o.data;
  const std::string model = demo_model(o, data);

  progress.line("loading %s", model.c_str());
  const auto load_start = std::chrono::steady_clock::now();
  Policy policy(model, o.run.policy());
  std::printf("policy loaded in %.0f ms (%s weights, %d threads)\n",
              std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - load_start).count(),
              o.run.weights.c_str(), o.run.threads);
  const std::unique_ptr<diffusion::NoiseSource> noise =
      o.run.noise_for(policy, static_cast<std::size_t>(o.control_steps));

  const TrajectoryLabels labels = TrajectoryLabels::from_config(policy.model_config(), policy.action_dim());
  const geometry::Scene scene = geometry::Scene::load(data + "/scene/tabletop.obj");
  const geometry::PinholeIntrinsics intrinsics = sample_intrinsics();
  std::vector<cv::Mat> colors(3), depths(3);
  std::printf("%-5s %10s %10s %10s %10s\n", "step", "render", "reproject", "encode", "sample");
  for (int t = 0; t < o.control_steps; ++t) {
    progress.line("control step %d of %d: render, reproject, encode, sample (%s) ...", t + 1, o.control_steps,
                  o.run.sampler_name().c_str());
    const auto render_start = std::chrono::steady_clock::now();
    const auto poses = sample_camera_poses(t);
    std::vector<geometry::RgbdFrame> cameras;
    for (std::size_t c : {0, 2, 3}) {  // head and both wrists
      const std::size_t i = cameras.size();
      geometry::render_rgbd(scene, intrinsics, poses[c].second, 0.001, colors[i], depths[i],
                            geometry::ChannelOrder::kBgr);
      cameras.push_back(geometry::RgbdFrame::from_mats(poses[c].first, colors[i], geometry::ChannelOrder::kBgr,
                                                       depths[i], 0.001, intrinsics, poses[c].second));
    }
    const double render_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - render_start).count();
    const std::vector<float> state = sample_state(t);
    policy.observe(cameras, state.data(), state.size());
    const ActionChunk& chunk = policy.predict(*noise, o.run.sampling());
    const StageTimings& s = policy.timings();
    std::printf("%-5d %8.1fms %8.1fms %8.1fms %8.1fms\n", t, render_ms, s.reproject_ms, s.encode_ms, s.sample_ms);
    if (t + 1 == o.control_steps) {
      for (const geometry::RenderedView& view : policy.last_views())
        write_view(view, policy.rig().channel_order, o.out);
      require(cv::imwrite(o.out + "/trajectory.png", trajectory_picture(chunk, policy.n_obs_steps(), labels)), o.out,
              "/trajectory.png: cannot write");
      io::write_npy(o.out + "/actions.npy", chunk.executed.data(),
                    {std::size_t(chunk.n_action_steps), std::size_t(chunk.action_dim)});
    }
  }
  std::printf("wrote the last step's views (NAME.png, NAME_pointmap.png), trajectory.png and actions.npy to %s\n",
              o.out.c_str());
}

}  // namespace

void add_demo_command(CLI::App& app) {
  auto o = std::make_shared<DemoOptions>();
  CLI::App* cmd = app.add_subcommand(
      "demo",
      "The main job: the bundled trained policy in closed loop, in the fast mode (--sampler ddim and --weights "
      "bf16, or bf16-dot with AVX512-BF16, where not given), films each episode (docs/simulator.md)");
  cmd->add_option("--out", o->out, "main output: the folder of videos and plots (with --published-size: of "
                                   "pictures, actions.npy and the seeded model)")
      ->capture_default_str();
  cmd->add_option("--model", o->model,
                  "the policy (.rmap file; default: the bundled trained one, with --published-size a seeded, "
                  "untrained published-size model)")
      ->check(CLI::ExistingFile);
  CLI::Option* published_size = cmd->add_flag(
      "--published-size", o->published_size,
      "instead: a rendered tabletop scene through a policy of the published size, for its latency (f32, DDPM)");
  cmd->add_option("--episodes", o->episodes, "number of episodes")->capture_default_str()->excludes(published_size);
  cmd->add_option("--control-steps", o->control_steps, "number of control steps, one camera frame each")
      ->capture_default_str()
      ->needs(published_size);
  cmd->add_option("--data", o->data, "the bundled data folder (scene, model config)")->needs(published_size);
  const SamplingFlags flags = add_sampling_options(cmd, o->run);
  flags.noise->needs(published_size);
  flags.seed->needs(published_size);
  cmd->callback([o, flags] {
    o->sampler_given = flags.sampler->count() > 0;
    o->weights_given = flags.weights->count() > 0;
    o->published_size ? run_published_size_demo(*o) : run_closed_loop_demo(*o);
  });
}

}  // namespace remapdp::cli
