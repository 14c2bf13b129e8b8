// Closed-loop episodes of the tabletop task (sim/closed_loop.hpp): the expert succeeds, a policy's
// episode is a function of its seed alone, one inference per n_action_steps, replay() gives the
// run's observations back, the controller holds the robot until its first chunk, refusals; and the
// success rate's Wilson interval.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "../support/test_support.hpp"
#include "remapdp/core/error.hpp"
#include "remapdp/io/rig_json.hpp"
#include "remapdp/sim/closed_loop.hpp"
#include "remapdp/sim/success_rate.hpp"
#include "seeded_model.hpp"

namespace remapdp::sim {
namespace {

using ::testing::HasSubstr;

// An untrained policy of the task's sizes (4 state values, 4 actions, the tabletop rig's views).
const std::string& untrained_tabletop_model() {
  static const std::string path = [] {
    const std::string file = test::test_data("closed_loop_untrained_tabletop.rmap");
    const nlohmann::json config = io::read_json_file(test::source_path("tests/sim/untrained_tabletop_model_config.json"));
    tools::write_seeded_model(config.at("model"), 3, io::DType::kF32, file);
    return file;
  }();
  return path;
}

// One thread: the episodes are short, and a pool's workers would wait on the tests running beside.
Policy untrained_tabletop_policy() {
  PolicyOptions options;
  options.threads = 1;
  return Policy(untrained_tabletop_model(), options);
}

SamplerOptions two_ddim_steps() {
  SamplerOptions s;
  s.kind = SamplerKind::kDdim;
  s.steps = 2;
  return s;
}

TEST(SuccessRate, WilsonIntervalMatchesTheClosedForm) {
  SuccessRate rate;
  for (int k = 0; k < 50; ++k) rate.add(k < 42);
  EXPECT_EQ(rate.successes, 42);
  EXPECT_DOUBLE_EQ(rate.rate(), 0.84);
  EXPECT_NEAR(rate.interval95()[0], 0.714858, 1e-6);
  EXPECT_NEAR(rate.interval95()[1], 0.916626, 1e-6);
}

TEST(SuccessRate, IntervalReachesZeroAndOneButNeverAPoint) {
  SuccessRate none, all;
  for (int k = 0; k < 5; ++k) none.add(false), all.add(true);
  EXPECT_EQ(none.interval95()[0], 0.0);
  EXPECT_NEAR(none.interval95()[1], 0.434482, 1e-6);
  EXPECT_NEAR(all.interval95()[0], 0.565518, 1e-6);
  EXPECT_EQ(all.interval95()[1], 1.0);
  EXPECT_EQ(SuccessRate{}.interval95(), (std::array<double, 2>{0.0, 1.0}));
}

TEST(ClosedLoop, ExpertSucceedsAndStopsWhenFinished) {
  ExpertRun expert;
  for (std::uint64_t seed = 100; seed < 103; ++seed) {
    const EpisodeOutcome e = expert.run(seed);
    EXPECT_TRUE(e.success) << "seed " << seed;
    EXPECT_LT(e.steps, TabletopLayout::kMaxSteps) << "seed " << seed;
    EXPECT_LE(e.cube_to_pad_m, TabletopLayout::kSuccessTolerance) << "seed " << seed;
    EXPECT_EQ(e.actions.size(), std::size_t(e.steps) * TabletopAction::kSize);
  }
}

TEST(ClosedLoop, ReplayGivesTheRunsObservationsBack) {
  const EpisodeOutcome e = ExpertRun().run(7);
  int observations = 0;
  TabletopState last;
  bool success = false;
  replay(e, [&](const TabletopEnv& env, const TabletopObservation& observation) {
    ++observations;
    EXPECT_EQ(observation.frames.size(), std::size_t(TabletopCameras::kCount));
    last = env.task().state();
    success = env.success();
  });
  EXPECT_EQ(observations, e.steps + 1);
  EXPECT_TRUE(success);
  EXPECT_DOUBLE_EQ(std::hypot(last.cube.x() - last.pad.x(), last.cube.y() - last.pad.y()), e.cube_to_pad_m);
}

// Episodes A, B, then A again, on one policy: three runs shared by the tests below.
struct RecedingHorizonEpisodes {
  EpisodeOutcome first, other, again;
  std::size_t inferences = 0;
};

const RecedingHorizonEpisodes& receding_horizon_episodes() {
  static const RecedingHorizonEpisodes episodes = [] {
    Policy policy = untrained_tabletop_policy();
    RecedingHorizonRun run(policy, two_ddim_steps());
    RecedingHorizonEpisodes e;
    e.first = run.run(11);
    e.other = run.run(12);
    e.again = run.run(11);
    e.inferences = run.latencies().size();
    return e;
  }();
  return episodes;
}

TEST(ClosedLoop, RecedingHorizonEpisodeIsAFunctionOfItsSeedAlone) {
  const RecedingHorizonEpisodes& e = receding_horizon_episodes();
  EXPECT_EQ(e.first.actions, e.again.actions);
  EXPECT_NE(e.first.actions, e.other.actions);
  EXPECT_EQ(e.first.seed, 11u);
  EXPECT_EQ(e.other.seed, 12u);
}

TEST(ClosedLoop, RecedingHorizonRunsTheWholeEpisodeOneChunkPerActionSteps) {
  const RecedingHorizonEpisodes& e = receding_horizon_episodes();
  EXPECT_EQ(e.first.steps, TabletopLayout::kMaxSteps);
  EXPECT_EQ(e.first.actions.size(), std::size_t(TabletopLayout::kMaxSteps) * TabletopAction::kSize);
  const std::size_t per_episode = (TabletopLayout::kMaxSteps + 7) / 8;  // the model's n_action_steps is 8
  EXPECT_EQ(e.inferences, 3 * per_episode);
  EXPECT_FALSE(e.first.success) << "an untrained policy placed the cube";
}

TEST(ClosedLoop, ControllerHoldsTheRobotUntilItsFirstChunk) {
  Policy policy = untrained_tabletop_policy();
  control::ControllerOptions options;
  options.sampler = two_ddim_steps();
  options.start_when_remaining = 2;
  ControllerRun run(policy, options);
  const EpisodeOutcome e = run.run(11);
  ASSERT_EQ(e.steps, TabletopLayout::kMaxSteps);
  TabletopTask task(11);
  const auto start = task.state().robot_state();
  for (int i = 0; i < TabletopAction::kSize; ++i) EXPECT_FLOAT_EQ(float(e.actions[std::size_t(i)]), start[i]) << i;
  ASSERT_EQ(run.stats().size(), 1u);
  EXPECT_GT(run.stats()[0].inferences, 0u);
  EXPECT_EQ(run.stats()[0].failed, 0u);
}

TEST(ClosedLoop, RefusesAPolicyOfAnotherTask) {
  const std::string file = test::test_data("closed_loop_fourteen_actions.rmap");
  const nlohmann::json config = io::read_json_file(test::source_path("tests/data/published/small/model_config.json"));
  tools::write_seeded_model(config.at("model"), 3, io::DType::kF32, file);
  Policy policy(file);
  try {
    RecedingHorizonRun run(policy, two_ddim_steps());
    FAIL() << "a 14-action policy was accepted";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("the policy's actions have 14 values; the tabletop task takes 4"));
  }
}

TEST(ClosedLoop, RefusesANonFiniteAction) {
  TabletopEnv env;
  detail::EpisodeRecorder episode(env, 5);
  const float action[4] = {0.0f, 0.0f, std::numeric_limits<float>::quiet_NaN(), 1.0f};
  try {
    episode.step(action);
    FAIL() << "a NaN action was sent to the robot";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("episode seed 5, step 0: the action's value 2 is not finite"));
  }
}

}  // namespace
}  // namespace remapdp::sim
