// `remapdp replay`: a policy run on a recorded training episode (a zarr ReplayBuffer, as
// diffusion_policy writes it), step by step as training saw it, against the recorded actions.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "frame_arrays.hpp"
#include "latency_summary.hpp"
#include "progress.hpp"
#include "remapdp/io/npy.hpp"
#include "remapdp/io/zarr.hpp"
#include "remapdp/policy.hpp"
#include "report.hpp"
#include "sampling_options.hpp"

namespace remapdp::cli {
namespace {

struct ReplayOptions {
  std::string model, dataset, out;
  std::size_t episode_index = 0, from = 0;
  std::optional<std::size_t> control_steps;
  SamplingOptions run;
  Report report;
};

// The ReplayBuffer layout: data/KEY arrays of N rows, meta/episode_ends the cumulative episode ends.
class ReplayDataset {
 public:
  explicit ReplayDataset(const std::string& path) : path_(path) {
    io::require_zarr_group(path);
    const io::ZarrArray ends = io::ZarrArray::open(path + "/meta/episode_ends");
    ends_ = ends.read_rows<std::int64_t>(0, ends.rows());
    for (std::size_t e = 0; e < ends_.size(); ++e) {
      require(ends_[e] >= (e ? ends_[e - 1] : 0), path, ": meta/episode_ends must not decrease (episode ", e, ")");
    }
  }

  std::size_t episodes() const { return ends_.size(); }
  // Rows [first, end) of episode e.
  std::size_t first_row(std::size_t e) const { return e ? static_cast<std::size_t>(ends_[e - 1]) : 0; }
  std::size_t end_row(std::size_t e) const { return static_cast<std::size_t>(ends_[e]); }

  // data/KEY, checked to hold a row for every step of the buffer.
  io::ZarrArray data(const std::string& key) const {
    const std::string dir = path_ + "/data/" + key;
    require(std::filesystem::is_directory(dir), path_, ": has no data/", key, " (an array the model reads)");
    io::ZarrArray array = io::ZarrArray::open(dir);
    require(ends_.empty() || array.rows() == static_cast<std::size_t>(ends_.back()), dir, ": holds ", array.rows(),
            " rows, meta/episode_ends says ", ends_.empty() ? 0 : ends_.back());
    return array;
  }

 private:
  std::string path_;
  std::vector<std::int64_t> ends_;
};

// The arrays one step of the buffer feeds the policy.
struct StepArrays {
  std::vector<std::pair<std::string, io::ZarrArray>> views;  // obs key -> data/KEY, rgb and pointmap
  io::ZarrArray state, action;
};

StepArrays step_arrays(const ReplayDataset& dataset, const Policy& policy) {
  StepArrays arrays{{}, dataset.data("state"), dataset.data("action")};
  for (const geometry::RigView& view : policy.rig().views) {
    for (const std::string& key : {view.name + "_plane", "pmp_" + view.name + "_plane"})
      arrays.views.emplace_back(key, dataset.data(key));
  }
  require(arrays.state.row_size() == policy.state_dim(), arrays.state.path(), ": rows of ", arrays.state.row_size(),
          " values, the model's state has ", policy.state_dim());
  require(arrays.action.row_size() == static_cast<std::size_t>(policy.action_dim()), arrays.action.path(),
          ": rows of ", arrays.action.row_size(), " values, the model's actions have ", policy.action_dim());
  return arrays;
}

void observe_row(const StepArrays& arrays, std::size_t row, Policy& policy, const std::string& what) {
  const FrameArray array = [&](const std::string& key) {
    const auto at =
        std::find_if(arrays.views.begin(), arrays.views.end(), [&](const auto& v) { return v.first == key; });
    require(at != arrays.views.end(), what, ": no array for obs key ", key);
    return at->second.read_row(row);
  };
  const std::vector<float> state = arrays.state.read_rows<float>(row, row + 1);
  policy.observe_views(frame_views(policy, array, what), state.data(), state.size());
}

void run_replay(ReplayOptions& o) {
  o.run.check();
  const ReplayDataset dataset(o.dataset);
  require(o.episode_index < dataset.episodes(), o.dataset, ": --episode-index ", o.episode_index, " is past its ",
          dataset.episodes(), " episodes");
  const std::size_t first = dataset.first_row(o.episode_index), length = dataset.end_row(o.episode_index) - first;
  require(o.from < length, "--from ", o.from, " is past episode ", o.episode_index, "'s ", length, " steps");
  const std::size_t count = o.control_steps.value_or(length - o.from);
  require(count >= 1 && o.from + count <= length, "--control-steps ", count, " from step ", o.from,
          " runs past episode ", o.episode_index, "'s ", length, " steps");

  Policy policy(o.model, o.run.policy());
  const StepArrays arrays = step_arrays(dataset, policy);
  const std::unique_ptr<diffusion::NoiseSource> noise = o.run.noise_for(policy, count);
  const std::vector<float> recorded = arrays.action.read_rows<float>(first, first + length);

  // Training's step t sees frames t - n_obs_steps + 1 .. t, the episode's first repeated before it
  // (pad_before); the policy's history repeats its oldest frame the same way after reset().
  const std::size_t n_obs = static_cast<std::size_t>(policy.n_obs_steps());
  const std::size_t n_action = static_cast<std::size_t>(policy.n_action_steps());
  const std::size_t dim = static_cast<std::size_t>(policy.action_dim());
  std::vector<float> executed;
  double squared_error = 0;
  LatencySummary encode, sample;
  const Progress progress("replay");
  policy.reset();
  for (std::size_t t = o.from >= n_obs ? o.from - n_obs + 1 : 0; t < o.from + count; ++t) {
    const std::string what = o.dataset + " episode " + std::to_string(o.episode_index) + " step " + std::to_string(t);
    observe_row(arrays, first + t, policy, what);
    if (t < o.from) continue;
    const ActionChunk& chunk = policy.predict(*noise, o.run.sampling());
    executed.insert(executed.end(), chunk.executed.begin(), chunk.executed.end());
    // Executed row i is recorded action t + i, the episode's last repeated past its end (pad_after).
    for (std::size_t i = 0; i < n_action; ++i) {
      const float* target = recorded.data() + std::min(t + i, length - 1) * dim;
      for (std::size_t d = 0; d < dim; ++d) {
        const double e = double(chunk.executed[i * dim + d]) - double(target[d]);
        squared_error += e * e;
      }
    }
    encode.add(policy.timings().encode_ms), sample.add(policy.timings().sample_ms);
    progress.line("step %zu (%zu of %zu)  encode %7.1f ms  sample %7.1f ms", t, t - o.from + 1, count,
                  policy.timings().encode_ms, policy.timings().sample_ms);
  }
  io::write_npy(o.out, executed.data(), {count, n_action, dim});
  const double mse = squared_error / double(count * n_action * dim);
  Report& report = o.report;
  report.text("mse %.9g over %zu steps x %zu actions x %zu (%s)\n", mse, count, n_action, dim,
              o.run.sampler_name().c_str());
  report.text("latency per step: encode %.1f ms (max %.1f), sample %.1f ms (max %.1f)\n", encode.mean(),
              encode.max(), sample.mean(), sample.max());
  report.text("wrote %s (%zu x %zu x %zu)\n", o.out.c_str(), count, n_action, dim);
  report.object = {{"model", o.model},
                   {"dataset", o.dataset},
                   {"episode_index", o.episode_index},
                   {"from", o.from},
                   {"control_steps", count},
                   {"mse", mse},
                   {"shape", {count, n_action, dim}},
                   {"latency", {{"encode", encode.json()}, {"sample", sample.json()}}},
                   {"out", o.out}};
  report.object.update(o.run.sampler_json(policy));
  report.finish();
}

}  // namespace

void add_replay_command(CLI::App& app) {
  auto o = std::make_shared<ReplayOptions>();
  CLI::App* cmd = app.add_subcommand(
      "replay", "Run a policy on a recorded episode of a zarr training set as training saw it; MSE to its actions");
  cmd->add_option("--model", o->model, "the policy (.rmap file)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--dataset", o->dataset,
                  "zarr ReplayBuffer: data/state, data/action, data/NAME_plane, data/pmp_NAME_plane, "
                  "meta/episode_ends")
      ->required()
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--episode-index", o->episode_index, "which episode of --dataset, from 0")->required();
  cmd->add_option("--from", o->from, "first control step to predict (default 0)");
  cmd->add_option("--control-steps", o->control_steps,
                  "number of control steps, one chunk predicted each (default: the rest of the episode)");
  add_sampling_options(cmd, o->run);
  cmd->add_option("--out", o->out,
                  "main output: the executed chunks .npy (control steps x n_action_steps x action_dim)")
      ->required();
  add_json_flag(cmd, o->report);
  cmd->callback([o] { run_replay(*o); });
}

}  // namespace remapdp::cli
