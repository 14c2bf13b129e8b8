// `remapdp predict`: an episode's frames, or views already made, through a .rmap policy -> the
// action chunk as .npy.
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "frame_arrays.hpp"
#include "remapdp/io/episode.hpp"
#include "remapdp/io/npy.hpp"
#include "remapdp/policy.hpp"
#include "sampling_options.hpp"

namespace remapdp::cli {
namespace {

struct PredictOptions {
  std::string model, episode, views;
  std::string out, out_horizon, out_features;
  std::vector<std::size_t> frames;
  SamplingOptions run;
  bool discard_out_of_view = false;
};

// The frames to observe, in order: those named, else the episode's last n_obs_steps.
std::vector<std::size_t> frames_to_observe(const PredictOptions& o, const io::Episode& episode, int n_obs_steps) {
  const std::size_t count = episode.frames.size();
  require(count > 0, o.episode, ": the episode has no frames");
  if (!o.frames.empty()) {
    for (std::size_t f : o.frames)
      require(f < count, "--frames: frame ", f, " is past the episode's ", count, " frames");
    return o.frames;
  }
  std::vector<std::size_t> frames;
  const std::size_t n = std::min(count, static_cast<std::size_t>(n_obs_steps));
  for (std::size_t f = count - n; f < count; ++f) frames.push_back(f);
  return frames;
}

// The episode's frames, reprojected by the policy.
void observe_episode(const PredictOptions& o, const io::Episode& episode, Policy& policy) {
  for (std::size_t f : frames_to_observe(o, episode, policy.n_obs_steps())) {
    const io::LoadedFrame frame = io::load_frame(episode, f);
    policy.observe(frame.cameras, frame.state.data(), frame.state.size());
    const StageTimings& t = policy.timings();
    std::printf("frame %-4zu reproject %7.1f ms  encode %7.1f ms%s\n", f, t.reproject_ms, t.encode_ms,
                t.frames_reencoded ? "  (history re-encoded: RGB decisions changed)" : "");
  }
}

// DIR/0, DIR/1, ... (oldest first), each one KEY.npy per published obs key.
void observe_views(const PredictOptions& o, Policy& policy) {
  std::size_t count = 0;
  while (std::filesystem::is_directory(o.views + "/" + std::to_string(count))) ++count;
  require(count > 0, o.views, ": no frame folder 0/ (expected DIR/0/, DIR/1/, ..., oldest first)");
  for (std::size_t f = 0; f < count; ++f) {
    const std::string folder = o.views + "/" + std::to_string(f);
    const FrameArray array = [&](const std::string& key) { return io::read_npy(folder + "/" + key + ".npy"); };
    const std::vector<float> state = frame_state(policy, array, folder);
    policy.observe_views(frame_views(policy, array, folder), state.data(), state.size());
    std::printf("frame %-4zu encode %7.1f ms%s\n", f, policy.timings().encode_ms,
                policy.timings().frames_reencoded ? "  (history re-encoded: RGB decisions changed)" : "");
  }
}

void run_predict(const PredictOptions& o) {
  require(o.episode.empty() != o.views.empty(), "predict: give --episode or --views");
  std::optional<io::Episode> episode;
  PolicyOptions policy_options = o.run.policy();
  policy_options.out_of_view =
      o.discard_out_of_view ? geometry::OutOfView::kDiscard : geometry::OutOfView::kClampToBorder;
  if (!o.episode.empty()) {
    episode = io::load_episode(o.episode);
    policy_options.rig = episode->rig;
  }
  const auto load_start = std::chrono::steady_clock::now();
  Policy policy(o.model, policy_options);
  std::printf("load       %8.1f ms  (%s weights, %d threads)\n",
              std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - load_start).count(),
              o.run.weights.c_str(), o.run.threads);
  const std::unique_ptr<diffusion::NoiseSource> noise = o.run.noise_for(policy, 1);
  if (episode) {
    observe_episode(o, *episode, policy);
  } else {
    observe_views(o, policy);
  }

  const ActionChunk& chunk = policy.predict(*noise, o.run.sampling());
  std::printf("sample     %8.1f ms  (%s)\n", policy.timings().sample_ms, o.run.sampler_name().c_str());

  const auto rows = [](int r) { return static_cast<std::size_t>(r); };
  io::write_npy(o.out, chunk.executed.data(), {rows(chunk.n_action_steps), rows(chunk.action_dim)});
  if (!o.out_horizon.empty()) {
    io::write_npy(o.out_horizon, chunk.trajectory.data(), {rows(chunk.horizon), rows(chunk.action_dim)});
  }
  if (!o.out_features.empty()) {
    std::vector<float> features;
    for (int i = 0; i < policy.n_obs_steps(); ++i) {
      const float* f = policy.history_feature(static_cast<std::size_t>(i));
      features.insert(features.end(), f, f + policy.feature_dim());
    }
    io::write_npy(o.out_features, features.data(), {rows(policy.n_obs_steps()), policy.feature_dim()});
  }
  std::printf("wrote %s (%d x %d)\n", o.out.c_str(), chunk.n_action_steps, chunk.action_dim);
}

}  // namespace

void add_predict_command(CLI::App& app) {
  auto o = std::make_shared<PredictOptions>();
  CLI::App* cmd = app.add_subcommand(
      "predict", "Run a policy on an episode's frames or on views already made and write the action chunk");
  cmd->add_option("--model", o->model, "the policy (.rmap)")->required()->check(CLI::ExistingFile);
  CLI::Option* episode = cmd->add_option("--episode", o->episode, "episode JSON")->check(CLI::ExistingFile);
  CLI::Option* views = cmd->add_option("--views", o->views,
                  "folder of views already made: DIR/0/, DIR/1/, ... (oldest first), each one KEY.npy per "
                  "published obs key (xy_plane.npy, pmp_xy_plane.npy, ..., agent_pos.npy)")
      ->check(CLI::ExistingDirectory)
      ->excludes(episode);
  cmd->add_option("--frames", o->frames, "frames to observe in order, e.g. 3,4 (default: the last n_obs_steps)")
      ->delimiter(',')
      ->needs(episode);
  add_sampling_options(cmd, o->run);
  cmd->add_flag("--discard-out-of-view", o->discard_out_of_view,
                "drop points outside a virtual view instead of clamping them to its border (not published)")
      ->excludes(views);
  cmd->add_option("--out", o->out, "executed chunk .npy (n_action_steps x action_dim)")->required();
  cmd->add_option("--out-horizon", o->out_horizon, "whole horizon .npy (horizon x action_dim)");
  cmd->add_option("--out-features", o->out_features, "frame features .npy (n_obs_steps x feature_dim)");
  cmd->callback([o] { run_predict(*o); });
}

}  // namespace remapdp::cli
