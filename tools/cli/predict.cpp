// `remapdp predict`: an episode's frames, or views already made, through a .rmap policy -> the
// action chunk as .npy.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "frame_arrays.hpp"
#include "report.hpp"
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
  Report report;
};

// One observed frame's latency, as the text prints it and --json reports it.
void report_frame(Report& report, std::size_t frame, const StageTimings& t, bool reprojected) {
  const char* reencoded = t.frames_reencoded ? "  (history re-encoded: RGB decisions changed)" : "";
  nlohmann::json entry = {{"frame", frame}, {"encode_ms", t.encode_ms}, {"frames_reencoded", t.frames_reencoded}};
  if (reprojected) {
    entry["reproject_ms"] = t.reproject_ms;
    report.text("frame %-4zu reproject %7.1f ms  encode %7.1f ms%s\n", frame, t.reproject_ms, t.encode_ms, reencoded);
  } else {
    report.text("frame %-4zu encode %7.1f ms%s\n", frame, t.encode_ms, reencoded);
  }
  report.object["frames"].push_back(entry);
}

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
void observe_episode(PredictOptions& o, const io::Episode& episode, Policy& policy) {
  for (std::size_t f : frames_to_observe(o, episode, policy.n_obs_steps())) {
    const io::LoadedFrame frame = io::load_frame(episode, f);
    policy.observe(frame.cameras, frame.state.data(), frame.state.size());
    report_frame(o.report, f, policy.timings(), /*reprojected=*/true);
  }
}

// DIR/0, DIR/1, ... (oldest first), each one KEY.npy per published obs key.
void observe_views(PredictOptions& o, Policy& policy) {
  std::size_t count = 0;
  while (std::filesystem::is_directory(o.views + "/" + std::to_string(count))) ++count;
  require(count > 0, o.views, ": no frame folder 0/ (expected DIR/0/, DIR/1/, ..., oldest first)");
  for (std::size_t f = 0; f < count; ++f) {
    const std::string folder = o.views + "/" + std::to_string(f);
    const FrameArray array = [&](const std::string& key) { return io::read_npy(folder + "/" + key + ".npy"); };
    const std::vector<float> state = frame_state(policy, array, folder);
    policy.observe_views(frame_views(policy, array, folder), state.data(), state.size());
    report_frame(o.report, f, policy.timings(), /*reprojected=*/false);
  }
}

// The chunk's rows as JSON arrays, one per action step.
nlohmann::json rows_json(const std::vector<float>& values, int rows, int columns) {
  nlohmann::json out = nlohmann::json::array();
  for (int r = 0; r < rows; ++r) {
    const auto row = values.begin() + std::ptrdiff_t(r) * columns;
    out.push_back(std::vector<float>(row, row + columns));
  }
  return out;
}

// The most memory this program has held resident so far: VmHWM, not getrusage's maxrss, which
// Linux keeps across exec and so may report the launching process's peak.
double peak_resident_mb() {
  std::ifstream status("/proc/self/status");
  for (std::string line; std::getline(status, line);) {
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) * 1024.0 / 1e6;  // in KiB
  }
  throw Error("/proc/self/status has no VmHWM line");
}

void run_predict(PredictOptions& o) {
  require(o.episode.empty() != o.views.empty(), "predict: give --episode or --views");
  o.run.check();
  Report& report = o.report;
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
  const double load_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - load_start).count();
  report.text("load       %8.1f ms  (%s weights, %d threads)\n", load_ms, o.run.weights.c_str(), o.run.threads);
  report.object.update({{"model", o.model}, {"weights", o.run.weights}, {"threads", o.run.threads},
                        {"load_ms", load_ms}, {"frames", nlohmann::json::array()}});
  const std::unique_ptr<diffusion::NoiseSource> noise = o.run.noise_for(policy, 1);
  if (episode) {
    observe_episode(o, *episode, policy);
  } else {
    observe_views(o, policy);
  }

  const ActionChunk& chunk = policy.predict(*noise, o.run.sampling());
  report.text("sample     %8.1f ms  (%s)\n", policy.timings().sample_ms, o.run.sampler_name().c_str());
  report.object.update(o.run.sampler_json(policy));
  const double weight_mb = double(policy.weight_bytes()) / 1e6, peak_mb = peak_resident_mb();
  report.text("memory     %8.1f MB peak resident, %.1f MB of packed weights (%.2fx)\n", peak_mb, weight_mb,
              peak_mb / weight_mb);
  report.object["memory"] = {{"peak_resident_mb", peak_mb}, {"weight_mb", weight_mb}};
  report.object.update({{"sample_ms", policy.timings().sample_ms},
                        {"executed_shape", {chunk.n_action_steps, chunk.action_dim}},
                        {"horizon_shape", {chunk.horizon, chunk.action_dim}},
                        {"actions", rows_json(chunk.executed, chunk.n_action_steps, chunk.action_dim)},
                        {"out", o.out}});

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
  for (const auto& [key, path] : {std::pair{"out_horizon", o.out_horizon}, std::pair{"out_features", o.out_features}})
    if (!path.empty()) report.object[key] = path;
  report.text("wrote %s (%d x %d)\n", o.out.c_str(), chunk.n_action_steps, chunk.action_dim);
  report.finish();
}

}  // namespace

void add_predict_command(CLI::App& app) {
  auto o = std::make_shared<PredictOptions>();
  CLI::App* cmd = app.add_subcommand(
      "predict", "Run a policy on an episode's frames or on views already made and write the action chunk");
  cmd->add_option("--model", o->model, "the policy (.rmap file)")->required()->check(CLI::ExistingFile);
  CLI::Option* episode =
      cmd->add_option("--episode", o->episode, "episode JSON file (docs/rig-and-episode.md)")->check(CLI::ExistingFile);
  CLI::Option* views = cmd->add_option("--views", o->views,
                  "folder of views already made: DIR/0/, DIR/1/, ... (oldest first), each one KEY.npy per "
                  "published obs key (xy_plane.npy, pmp_xy_plane.npy, ..., agent_pos.npy)")
      ->check(CLI::ExistingDirectory)
      ->excludes(episode);
  cmd->add_option("--frames", o->frames,
                  "frame indices of --episode to observe, in order, e.g. 3,4 (default: the last n_obs_steps)")
      ->delimiter(',')
      ->needs(episode);
  add_sampling_options(cmd, o->run);
  cmd->add_flag("--discard-out-of-view", o->discard_out_of_view,
                "drop points outside a view instead of clamping them to its border (not the published behaviour)")
      ->excludes(views);
  cmd->add_option("--out", o->out, "main output: the executed chunk .npy (n_action_steps x action_dim)")->required();
  cmd->add_option("--out-horizon", o->out_horizon, "also write the whole horizon .npy (horizon x action_dim)");
  cmd->add_option("--out-features", o->out_features, "also write the frame features .npy (n_obs_steps x feature_dim)");
  add_json_flag(cmd, o->report);
  cmd->callback([o] { run_predict(*o); });
}

}  // namespace remapdp::cli
