// Closed-loop episodes of the tabletop task, one seeded episode per run() call:
//
//   RecedingHorizonRun  the published evaluation's loop: observe, predict a chunk, execute its
//                       n_action_steps rows (observing the last n_obs_steps of them), predict again.
//                       The robot waits while the policy computes.
//   ControllerRun       the policy beside the loop, through control::Controller in simulated time:
//                       each inference is charged its real duration, so the chunks of a policy slower
//                       than the control rate arrive late, and the robot stays put until the first.
//   ExpertRun           the scripted expert, the task's reference.
//
//   sim::RecedingHorizonRun run(policy, sampler);
//   for (std::uint64_t seed : seeds) rate.add(run.run(seed).success);
//
// An episode's noise is seeded by its seed, so an episode's outcome does not depend on which
// episodes ran before it. replay() shows a finished episode's observations again, from its seed
// and actions, e.g. to film it away from the run whose latency is measured.
#pragma once

#include <cmath>
#include <cstdint>
#include <functional>
#include <vector>

#include "remapdp/control/controller.hpp"
#include "remapdp/core/error.hpp"
#include "remapdp/diffusion/noise.hpp"
#include "remapdp/policy.hpp"
#include "remapdp/sim/scripted_expert.hpp"
#include "remapdp/sim/tabletop_env.hpp"
#include "remapdp/sim/tabletop_task.hpp"

namespace remapdp::sim {

struct EpisodeOutcome {
  std::uint64_t seed = 0;
  bool success = false;
  int steps = 0;
  double cube_to_pad_m = 0;    // horizontally, at the end
  std::vector<double> actions;  // steps x TabletopAction::kSize, as the robot was sent them
};

using EpisodeWatcher = std::function<void(const TabletopEnv& env, const TabletopObservation& observation)>;

// The policy's state and action must be the task's: refused here, naming both sizes.
inline void require_tabletop_policy(const Policy& policy) {
  require(policy.action_dim() == TabletopAction::kSize, "closed loop: the policy's actions have ",
          policy.action_dim(), " values; the tabletop task takes ", TabletopAction::kSize, " [x, y, z, gripper]");
  require(policy.state_dim() == TabletopState::kRobotStateSize, "closed loop: the policy's state has ",
          policy.state_dim(), " values; the tabletop task gives ", TabletopState::kRobotStateSize,
          " [x, y, z, opening]");
}

namespace detail {

// One episode's bookkeeping: the env and the executed actions.
class EpisodeRecorder {
 public:
  EpisodeRecorder(TabletopEnv& env, std::uint64_t seed) : env_(env), seed_(seed), observation_(&env.reset(seed)) {}

  const TabletopObservation& observation() const { return *observation_; }
  bool done() const { return env_.done(); }

  // Sends a policy's `action` (TabletopAction::kSize values) to the robot; a non-finite value is refused.
  const TabletopObservation& step(const float* action) {
    for (int i = 0; i < TabletopAction::kSize; ++i) {
      require(std::isfinite(action[i]), "closed loop: episode seed ", seed_, ", step ", env_.task().state().steps,
              ": the action's value ", i, " is not finite");
    }
    return step(TabletopAction::from_vector(action, TabletopAction::kSize));
  }
  const TabletopObservation& step(const TabletopAction& action) {
    actions_.insert(actions_.end(), {action.target.x(), action.target.y(), action.target.z(), action.gripper});
    observation_ = &env_.step(action);
    return *observation_;
  }

  EpisodeOutcome finish() {
    const TabletopState& s = env_.task().state();
    return {seed_, env_.success(), s.steps, std::hypot(s.cube.x() - s.pad.x(), s.cube.y() - s.pad.y()),
            std::move(actions_)};
  }

 private:
  TabletopEnv& env_;
  const std::uint64_t seed_;
  const TabletopObservation* observation_;
  std::vector<double> actions_;
};

}  // namespace detail

// Per inference of a receding-horizon run: the newest frame's observe() and the predict().
struct InferenceLatency {
  double reproject_ms = 0, encode_ms = 0, sample_ms = 0;
  double total_ms() const { return reproject_ms + encode_ms + sample_ms; }
};

class RecedingHorizonRun {
 public:
  RecedingHorizonRun(Policy& policy, const SamplerOptions& sampler) : policy_(policy), sampler_(sampler) {
    require_tabletop_policy(policy);
  }

  EpisodeOutcome run(std::uint64_t seed) {
    diffusion::GaussianNoise noise(seed);
    policy_.reset();
    detail::EpisodeRecorder episode(env_, seed);
    observe(episode.observation());
    const int rows = policy_.n_action_steps(), first_observed = rows - policy_.n_obs_steps();
    const std::size_t dim = TabletopAction::kSize;
    while (!episode.done()) {
      const ActionChunk& chunk = policy_.predict(noise, sampler_);
      const StageTimings& t = policy_.timings();
      latencies_.push_back({t.reproject_ms, t.encode_ms, t.sample_ms});
      executing_.assign(chunk.executed.begin(), chunk.executed.end());
      for (int k = 0; k < rows && !episode.done(); ++k) {
        const TabletopObservation& observation = episode.step(executing_.data() + std::size_t(k) * dim);
        if (k >= first_observed && !episode.done()) observe(observation);
      }
    }
    return episode.finish();
  }

  // Every inference of every run so far, in order.
  const std::vector<InferenceLatency>& latencies() const { return latencies_; }

 private:
  void observe(const TabletopObservation& o) { policy_.observe(o.frames, o.state.data(), o.state.size()); }

  Policy& policy_;
  const SamplerOptions sampler_;
  TabletopEnv env_;
  std::vector<float> executing_;
  std::vector<InferenceLatency> latencies_;
};

class ControllerRun {
 public:
  // `options.control_rate_hz` is replaced by the task's and `options.seed` by each episode's.
  ControllerRun(Policy& policy, const control::ControllerOptions& options) : policy_(policy), options_(options) {
    require_tabletop_policy(policy);
    options_.control_rate_hz = TabletopLayout::kControlRateHz;
  }

  EpisodeOutcome run(std::uint64_t seed) {
    control::ControllerOptions options = options_;
    options.seed = seed;
    control::SimulatedClock clock;
    control::Controller controller(policy_, options, clock);
    detail::EpisodeRecorder episode(env_, seed);
    float action[TabletopAction::kSize];
    for (int tick = 0; !episode.done(); ++tick) {
      const control::Timestamp now = controller.period() * tick;
      clock.set(now);
      const TabletopObservation& o = episode.observation();
      controller.push(now, o.frames, o.state.data(), o.state.size());
      if (controller.action_at(now, action).status == control::ActionStatus::kNone) {
        std::copy(o.state.begin(), o.state.end(), action);  // no chunk yet: hold the gripper where it is
      }
      controller.settle();
      require(controller.stats().failed == 0, "closed loop: episode seed ", seed, ": an inference failed: ",
              controller.last_error());
      episode.step(action);
    }
    stats_.push_back(controller.stats());
    return episode.finish();
  }

  // The controller's statistics of every run so far, in order.
  const std::vector<control::ControllerStats>& stats() const { return stats_; }

 private:
  Policy& policy_;
  control::ControllerOptions options_;
  TabletopEnv env_;
  std::vector<control::ControllerStats> stats_;
};

// The expert's episode ends when it has finished: it then holds still, and nothing changes. Its
// actions go to the robot in double precision, as it plans them.
class ExpertRun {
 public:
  EpisodeOutcome run(std::uint64_t seed) {
    ScriptedExpert expert;
    detail::EpisodeRecorder episode(env_, seed);
    while (!episode.done()) {
      const TabletopAction action = expert.act(env_.task().state());
      if (expert.finished()) break;
      episode.step(action);
    }
    return episode.finish();
  }

 private:
  TabletopEnv env_;
};

// The observation after the reset and after every step of a finished episode, from its seed and
// actions: the same as the run's.
inline void replay(const EpisodeOutcome& episode, const EpisodeWatcher& watch) {
  require(episode.actions.size() == std::size_t(episode.steps) * TabletopAction::kSize,
          "closed loop: replay needs the episode's ", episode.steps, " actions, got ", episode.actions.size(), " values");
  TabletopEnv env;
  watch(env, env.reset(episode.seed));
  for (std::size_t i = 0; i < episode.actions.size(); i += TabletopAction::kSize) {
    const double* a = episode.actions.data() + i;
    watch(env, env.step(TabletopAction{{a[0], a[1], a[2]}, a[3]}));
  }
}

}  // namespace remapdp::sim
