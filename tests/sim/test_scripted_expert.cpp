// sim/scripted_expert.hpp: the expert places the cube on every seed tried, in time, within the
// speed limit, through its phases in order.
#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "remapdp/sim/scripted_expert.hpp"
#include "remapdp/sim/tabletop_task.hpp"

namespace remapdp::sim {
namespace {

using L = TabletopLayout;

// Runs the expert from `seed`'s layout until it finishes or the episode ends; returns the steps.
int run_expert(std::uint64_t seed, TabletopTask& task) {
  task.reset(seed);
  ScriptedExpert expert;
  for (;;) {
    const TabletopAction action = expert.act(task.state());
    if (expert.finished() || task.done()) return task.state().steps;
    task.step(action);
  }
}

TEST(ScriptedExpert, PlacesTheCubeOnThePadOnAThousandSeeds) {
  TabletopTask task;
  for (std::uint64_t seed = 0; seed < 1000; ++seed) {
    const int steps = run_expert(seed, task);
    EXPECT_TRUE(task.success()) << "seed " << seed;
    EXPECT_LT(steps, L::kMaxSteps) << "seed " << seed;
  }
}

TEST(ScriptedExpert, ActionsAskForNoMoreThanTheSpeedLimitAndTheRobotFollowsExactly) {
  for (std::uint64_t seed = 0; seed < 20; ++seed) {
    TabletopTask task(seed);
    ScriptedExpert expert;
    for (TabletopAction action = expert.act(task.state()); !expert.finished(); action = expert.act(task.state())) {
      EXPECT_LE((action.target - task.state().gripper).norm(), L::kMaxStep + 1e-12) << "seed " << seed;
      task.step(action);
      EXPECT_LT((task.state().gripper - action.target).norm(), 1e-12) << "seed " << seed;
    }
  }
}

TEST(ScriptedExpert, GoesThroughEveryPhaseInOrder) {
  TabletopTask task(7);
  ScriptedExpert expert;
  int last = int(expert.phase());
  std::vector<int> seen{last};
  while (!expert.finished() && !task.done()) {
    task.step(expert.act(task.state()));
    const int phase = int(expert.phase());
    EXPECT_GE(phase, last);
    if (phase != last) seen.push_back(phase);
    last = phase;
  }
  EXPECT_EQ(seen, (std::vector<int>{0, 1, 2, 3, 4, 5, 6, 7, 8}));
}

TEST(ScriptedExpert, FinishedExpertHoldsStillWithTheGripperOpen) {
  TabletopTask task(11);
  ScriptedExpert expert;
  while (!expert.finished()) task.step(expert.act(task.state()));
  const TabletopAction action = expert.act(task.state());
  EXPECT_EQ(action.target, task.state().gripper);
  EXPECT_EQ(action.gripper, 1.0);
}

}  // namespace
}  // namespace remapdp::sim
