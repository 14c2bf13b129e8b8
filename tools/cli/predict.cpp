// `remapdp predict`: an episode's frames through a .rmap policy -> the action chunk as .npy.
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "remapdp/diffusion/noise.hpp"
#include "remapdp/io/episode.hpp"
#include "remapdp/io/npy.hpp"
#include "remapdp/policy.hpp"

namespace remapdp::cli {
namespace {

struct PredictOptions {
  std::string model, episode, noise, sampler = "ddpm", weights = "f32";
  std::string out, out_horizon, out_features;
  std::vector<std::size_t> frames;
  std::uint64_t seed = 0;
  int steps = 10;
  int threads = ThreadPool::default_thread_count();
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

void run_predict(const PredictOptions& o) {
  const io::Episode episode = io::load_episode(o.episode);
  PolicyOptions policy_options;
  policy_options.threads = o.threads;
  policy_options.weights = weight_format(o.weights);
  policy_options.out_of_view =
      o.discard_out_of_view ? geometry::OutOfView::kDiscard : geometry::OutOfView::kClampToBorder;
  policy_options.rig = episode.rig;
  const auto load_start = std::chrono::steady_clock::now();
  Policy policy(o.model, policy_options);
  std::printf("load       %8.1f ms  (%s weights, %d threads)\n",
              std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - load_start).count(),
              o.weights.c_str(), o.threads);

  for (std::size_t f : frames_to_observe(o, episode, policy.n_obs_steps())) {
    const io::LoadedFrame frame = io::load_frame(episode, f);
    policy.observe(frame.cameras, frame.state.data(), frame.state.size());
    const StageTimings& t = policy.timings();
    std::printf("frame %-4zu reproject %7.1f ms  encode %7.1f ms%s\n", f, t.reproject_ms, t.encode_ms,
                t.frames_reencoded ? "  (history re-encoded: RGB decisions changed)" : "");
  }

  std::unique_ptr<diffusion::NoiseSource> noise;
  if (!o.noise.empty()) {
    noise = std::make_unique<diffusion::RecordedNoise>(
        diffusion::RecordedNoise::from_file(o.noise, policy.horizon(), policy.action_dim()));
  } else {
    noise = std::make_unique<diffusion::GaussianNoise>(o.seed);
  }
  SamplerOptions sampler;
  sampler.kind = o.sampler == "ddim" ? SamplerKind::kDdim : SamplerKind::kTrained;
  sampler.steps = o.steps;
  const ActionChunk& chunk = policy.predict(*noise, sampler);
  std::printf("sample     %8.1f ms  (%s)\n", policy.timings().sample_ms,
              o.sampler == "ddim" ? ("DDIM " + std::to_string(o.steps) + " steps").c_str() : "trained scheduler");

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
  CLI::App* cmd = app.add_subcommand("predict", "Run a policy on an episode's frames and write the action chunk");
  cmd->add_option("--model", o->model, "the policy (.rmap)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--episode", o->episode, "episode JSON")->required()->check(CLI::ExistingFile);
  cmd->add_option("--frames", o->frames, "frames to observe in order, e.g. 3,4 (default: the last n_obs_steps)")
      ->delimiter(',');
  cmd->add_option("--noise", o->noise, "float32 .npy of draws (draws, horizon, action_dim), in the order of docs/published-semantics.md §3")
      ->check(CLI::ExistingFile);
  cmd->add_option("--seed", o->seed, "seed of our Gaussian generator when no --noise is given");
  cmd->add_option("--sampler", o->sampler, "ddpm: the checkpoint's trained scheduler; ddim: DDIM with --steps")
      ->check(CLI::IsMember({"ddpm", "ddim"}));
  cmd->add_option("--steps", o->steps, "DDIM steps")->check(CLI::Range(1, 1000));
  cmd->add_option("--threads", o->threads, "worker threads")->check(CLI::Range(1, 256));
  cmd->add_option("--weights", o->weights,
                  "f32 (published), bf16 (matrices stored bf16) or bf16-dot "
                  "(also bf16 activations in every GEMM and conv; AVX512-BF16)")
      ->check(CLI::IsMember({"f32", "bf16", "bf16-dot"}));
  cmd->add_flag("--discard-out-of-view", o->discard_out_of_view,
                "drop points outside a virtual view instead of clamping them to its border (not published)");
  cmd->add_option("--out", o->out, "executed chunk .npy (n_action_steps x action_dim)")->required();
  cmd->add_option("--out-horizon", o->out_horizon, "whole horizon .npy (horizon x action_dim)");
  cmd->add_option("--out-features", o->out_features, "frame features .npy (n_obs_steps x feature_dim)");
  cmd->callback([o] { run_predict(*o); });
}

}  // namespace remapdp::cli
