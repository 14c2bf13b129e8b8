// `remapdp eval`: a policy in closed loop on the tabletop task (closed_loop_eval.hpp says what it
// runs and reports).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <opencv2/imgcodecs.hpp>

#include "bundled_data.hpp"
#include "closed_loop_eval.hpp"
#include "commands.hpp"
#include "episode_film.hpp"
#include "latency_summary.hpp"
#include "progress.hpp"
#include "remapdp/policy.hpp"
#include "remapdp/sim/closed_loop.hpp"
#include "remapdp/sim/success_rate.hpp"
#include "remapdp/sim/tabletop_rig.hpp"
#include "report.hpp"
#include "sampling_options.hpp"
#include "trajectory_plot.hpp"

namespace remapdp::cli {
namespace {

constexpr const char* kBundledPolicy = "sim/tabletop_policy.rmap";
// --realtime asks for the next chunk when this many rows of the current one remain: as receding
// horizon, a chunk's rows run out before the next one replaces it, with a period of slack.
constexpr int kStartWhenRemaining = 2;

using EpisodeRunner = std::function<sim::EpisodeOutcome(std::uint64_t seed)>;

std::string policy_path(const EvalOptions& o) {
  if (!o.model.empty()) return o.model;
  const char* hint = o.command == "eval" ? "; pass --model FILE (or --expert)" : "; pass --model FILE";
  const std::string data = bundled_data_dir(kBundledPolicy, o.command, hint);
  return data + "/" + kBundledPolicy;
}

// The facts of every mode: per episode its seed and outcome, the success rate, and how far the
// executed target moves from one control period to the next (a jump where chunks join shows here).
class Outcomes {
 public:
  void add(const sim::EpisodeOutcome& e) {
    rate_.add(e.success);
    constexpr std::size_t n = sim::TabletopAction::kSize;
    for (std::size_t i = n; i + n <= e.actions.size(); i += n) {
      const double* now = e.actions.data() + i;
      const double* before = now - n;
      const double step = std::hypot(now[0] - before[0], now[1] - before[1], now[2] - before[2]);
      target_step_sum_ += step;
      target_step_max_ = std::max(target_step_max_, step);
      ++target_steps_;
    }
    episodes_.push_back(
        {{"seed", e.seed}, {"success", e.success}, {"steps", e.steps}, {"cube_to_pad_m", e.cube_to_pad_m}});
  }
  const sim::SuccessRate& rate() const { return rate_; }
  void report(Report& report) const {
    const auto interval = rate_.interval95();
    report.text("success: %d of %d = %.1f%% (95%% interval %.1f-%.1f%%, Wilson)\n", rate_.successes, rate_.episodes,
                100 * rate_.rate(), 100 * interval[0], 100 * interval[1]);
    report.object["episodes"] = rate_.episodes;
    report.object["successes"] = rate_.successes;
    report.object["success_rate"] = rate_.rate();
    report.object["interval95"] = interval;
    report.object["per_episode"] = episodes_;
    const double mean = target_steps_ ? target_step_sum_ / double(target_steps_) : 0.0;
    report.text("executed target, moved per control period: mean %.4f m, largest %.4f m\n", mean, target_step_max_);
    report.object["target_step_m"] = {{"mean", mean}, {"max", target_step_max_}};
  }

 private:
  sim::SuccessRate rate_;
  double target_step_sum_ = 0, target_step_max_ = 0;
  std::size_t target_steps_ = 0;
  nlohmann::json episodes_ = nlohmann::json::array();
};

// Receding horizon: the robot waits while the policy computes, so it keeps up when every
// inference fits in one control period.
void report_receding_horizon(const sim::RecedingHorizonRun& run, Report& report) {
  LatencySummary reproject, encode, sample, inference;
  for (const sim::InferenceLatency& l : run.latencies()) {
    reproject.add(l.reproject_ms), encode.add(l.encode_ms), sample.add(l.sample_ms), inference.add(l.total_ms());
  }
  const double period_ms = 1000 / sim::TabletopLayout::kControlRateHz;
  const bool keeps_up = inference.max() <= period_ms;
  report.text("latency per inference, mean (max): reproject %.1f ms (%.1f), encode %.1f ms (%.1f), sample %.1f ms "
              "(%.1f); in all %.1f ms (%.1f) over %zu inferences\n",
              reproject.mean(), reproject.max(), encode.mean(), encode.max(), sample.mean(), sample.max(),
              inference.mean(), inference.max(), run.latencies().size());
  report.text(keeps_up ? "keeps up with %.0f Hz: yes, every inference within a control period (%.0f ms)\n"
                       : "keeps up with %.0f Hz: no, an inference takes longer than a control period (%.0f ms): "
                         "the robot waits for it (--realtime runs the policy beside the loop)\n",
              sim::TabletopLayout::kControlRateHz, period_ms);
  report.object["latency"] = {{"reproject", reproject.json()},
                              {"encode", encode.json()},
                              {"sample", sample.json()},
                              {"inference", inference.json()}};
  report.object["keeps_up"] = keeps_up;
}

// Beside the loop: it keeps up when every control tick after the first chunk found a row due.
void report_realtime(const sim::ControllerRun& run, Report& report) {
  std::uint64_t inferences = 0, late = 0, held = 0;
  control::Duration max_latency{0};
  bool keeps_up = true;
  for (const control::ControllerStats& s : run.stats()) {
    inferences += s.inferences, late += s.late_actions, held += s.held_ticks;
    max_latency = std::max(max_latency, s.max_latency);
    keeps_up = keeps_up && s.keeps_up();
  }
  const double max_ms = std::chrono::duration<double, std::milli>(max_latency).count();
  report.text("real time: %llu inferences, the longest %.1f ms; %llu actions late (skipped), %llu ticks held\n",
              static_cast<unsigned long long>(inferences), max_ms, static_cast<unsigned long long>(late),
              static_cast<unsigned long long>(held));
  report.text("keeps up with %.0f Hz: %s\n", sim::TabletopLayout::kControlRateHz,
              keeps_up ? "yes, a row was due at every tick after the first chunk"
                       : "no, some ticks found every arrived row past and held the last");
  report.object["realtime"] = {{"inferences", inferences},
                               {"max_latency_ms", max_ms},
                               {"late_actions", late},
                               {"held_ticks", held}};
  report.object["keeps_up"] = keeps_up;
}

// The executed actions of a filmed episode, with the task's names and rate.
void write_episode_plot(const sim::EpisodeOutcome& e, int episode, const std::string& path) {
  const TrajectoryLabels labels{{"target x (m)", "target y (m)", "target z (m)", "gripper (1 open)"},
                                sim::TabletopLayout::kControlRateHz};
  const std::string title = "episode " + std::to_string(episode) + " (seed " + std::to_string(e.seed) +
                            "): executed actions, " + (e.success ? "success" : "failure");
  const std::vector<float> actions(e.actions.begin(), e.actions.end());
  require(cv::imwrite(path, series_picture({actions, e.steps, sim::TabletopAction::kSize, title, std::nullopt}, labels)),
          path, ": cannot write");
}

// Filmed after the run, from its seed and actions, so that encoding the video is not timed with it.
void film_episode(const sim::EpisodeOutcome& e, const geometry::Rig& rig, const std::string& path) {
  EpisodeFilm film(path, rig);
  sim::replay(e, [&](const sim::TabletopEnv& env, const sim::TabletopObservation& obs) { film.add(env, obs); });
}

void run_episodes(EvalOptions& o, const geometry::Rig& rig, const EpisodeRunner& run_episode) {
  if (!o.out.empty()) std::filesystem::create_directories(o.out);
  const Progress progress(o.command.c_str());
  Outcomes outcomes;
  nlohmann::json written = nlohmann::json::array();
  for (int k = 0; k < o.episodes; ++k) {
    const std::uint64_t seed = o.seed + std::uint64_t(k);
    const bool filmed = !o.out.empty() &&
                        std::find(o.video_episodes.begin(), o.video_episodes.end(), k) != o.video_episodes.end();
    progress.line("episode %d of %d (seed %llu) ...", k + 1, o.episodes, static_cast<unsigned long long>(seed));
    const sim::EpisodeOutcome outcome = run_episode(seed);
    outcomes.add(outcome);
    o.report.text("episode %d/%d (seed %llu): %s after %d steps, cube %.3f m from the pad's centre\n", k + 1,
                  o.episodes, static_cast<unsigned long long>(seed), outcome.success ? "success" : "failure",
                  outcome.steps, outcome.cube_to_pad_m);
    if (filmed && outcome.steps > 0) {
      const std::string stem = o.out + "/episode_" + std::to_string(k);
      film_episode(outcome, rig, stem + ".mp4");
      write_episode_plot(outcome, k, stem + "_actions.png");
      written.push_back(stem + ".mp4"), written.push_back(stem + "_actions.png");
    }
  }
  outcomes.report(o.report);
  for (const auto& path : written) o.report.text("wrote %s\n", path.get<std::string>().c_str());
  o.report.object["written"] = written;
}

// --join's names, as its IsMember check admits them.
control::ChunkJoin chunk_join(const std::string& name) {
  return name == "inpaint"    ? control::ChunkJoin::kInpaint
         : name == "ensemble" ? control::ChunkJoin::kTemporalEnsemble
                              : control::ChunkJoin::kReplace;
}

void check(const EvalOptions& o) {
  require(o.episodes >= 1, "--episodes must be at least 1, got ", o.episodes);
  for (int k : o.video_episodes) {
    require(k >= 0 && k < o.episodes, "--video-episodes ", k, " is not one of the ", o.episodes,
            " episodes (0 to ", o.episodes - 1, ")");
  }
  o.run.check();
}

}  // namespace

void run_eval(EvalOptions& o) {
  check(o);
  Report& report = o.report;
  report.object = {{"mode", o.mode()}, {"first_seed", o.seed}, {"control_rate_hz", sim::TabletopLayout::kControlRateHz}};
  if (o.expert) {
    report.text("%s: the scripted expert, %d episodes from seed %llu\n", o.command.c_str(), o.episodes,
                static_cast<unsigned long long>(o.seed));
    sim::ExpertRun expert;
    run_episodes(o, sim::tabletop_rig(), [&](std::uint64_t seed) { return expert.run(seed); });
    report.finish();
    return;
  }
  const std::string model = policy_path(o);
  Policy policy(model, o.run.policy());
  report.object["model"] = model;
  report.object["weights"] = o.run.weights;
  report.object["threads"] = o.run.threads;
  report.object.update(o.run.sampler_json(policy));
  const std::string loop = o.realtime
                               ? "beside simulated time (the real-time controller, chunks joined by " + o.join + ")"
                               : "receding horizon";
  report.text("%s: %s (%s weights, %s, %d threads), %d episodes from seed %llu, %s\n", o.command.c_str(),
              model.c_str(), o.run.weights.c_str(), o.run.sampler_name().c_str(), o.run.threads, o.episodes,
              static_cast<unsigned long long>(o.seed), loop.c_str());
  if (o.realtime) {
    control::ControllerOptions options;
    options.sampler = o.run.sampling();
    options.start_when_remaining = kStartWhenRemaining;
    options.join = chunk_join(o.join);
    report.object["join"] = o.join;
    sim::ControllerRun run(policy, options);
    run_episodes(o, policy.rig(), [&](std::uint64_t seed) { return run.run(seed); });
    report_realtime(run, report);
  } else {
    sim::RecedingHorizonRun run(policy, o.run.sampling());
    run_episodes(o, policy.rig(), [&](std::uint64_t seed) { return run.run(seed); });
    report_receding_horizon(run, report);
  }
  report.finish();
}

void add_eval_command(CLI::App& app) {
  auto o = std::make_shared<EvalOptions>();
  CLI::App* cmd = app.add_subcommand(
      "eval", "Run a policy in closed loop on the tabletop task: success rate, latency, videos (docs/simulator.md)");
  CLI::Option* model = cmd->add_option("--model", o->model, "the policy (.rmap file; default: the bundled trained one)")
                           ->check(CLI::ExistingFile);
  cmd->add_option("--episodes", o->episodes, "number of episodes")->capture_default_str();
  cmd->add_option("--seed", o->seed, "random seed of the first episode; episode k uses seed + k")
      ->capture_default_str();
  CLI::Option* realtime =
      cmd->add_flag("--realtime", o->realtime, "run the policy beside the loop through the real-time controller, "
                                               "in simulated time charged each inference's real duration");
  cmd->add_option("--join", o->join,
                  "how --realtime joins overlapping chunks: replace (the newest alone), ensemble (temporal "
                  "ensembling) or inpaint (the next chunk sampled to agree with the rows run meanwhile)")
      ->check(CLI::IsMember({"replace", "ensemble", "inpaint"}))
      ->capture_default_str()
      ->needs(realtime);
  const SamplingFlags sampler = add_sampler_options(cmd, o->run);
  CLI::Option* expert = cmd->add_flag("--expert", o->expert, "run the scripted expert instead of a policy");
  expert->excludes(model)->excludes(realtime);
  for (CLI::Option* option : sampler.how_the_policy_runs()) expert->excludes(option);
  CLI::Option* out =
      cmd->add_option("--out", o->out, "main output: the folder of videos and plots (none written without it)");
  cmd->add_option("--video-episodes", o->video_episodes,
                  "episode indices (from 0) to film into --out as MP4 with a plot of their actions (default 0)")
      ->needs(out);
  add_json_flag(cmd, o->report);
  cmd->callback([o] { run_eval(*o); });
}

}  // namespace remapdp::cli
