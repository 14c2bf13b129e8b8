// sim/tabletop_task.hpp and sim/seeded_random.hpp: seeded placement, the per-step speed and
// opening limits, the grasp and drop rule, and the success tolerance.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "remapdp/sim/seeded_random.hpp"
#include "remapdp/sim/tabletop_task.hpp"

namespace remapdp::sim {
namespace {

using L = TabletopLayout;
using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

// The cube on the table in front of an open gripper whose grasp point is at the cube's centre.
TabletopState gripper_at_cube() {
  TabletopState state;
  state.cube = {0.1, 0.0, L::kTableTop + L::kCubeSize / 2};
  state.pad = {-0.15, 0.05, L::kTableTop + L::kPadThickness};
  state.gripper = state.cube;
  return state;
}

// The cube held at the grasp point, the grasp point `offset` (horizontally) from over the pad's centre.
TabletopState holding_cube_over_pad(const Eigen::Vector2d& offset) {
  TabletopState state = gripper_at_cube();
  state.gripper = {state.pad.x() + offset.x(), state.pad.y() + offset.y(), state.pad.z() + L::kCubeSize / 2};
  state.cube = state.gripper;
  state.opening = 0;
  state.holding = true;
  return state;
}

TabletopTask task_from(const TabletopState& state) {
  TabletopTask task;
  task.reset(state);
  return task;
}

void open_gripper(TabletopTask& task) {
  for (int i = 0; i < 2; ++i) task.step(TabletopAction{task.state().gripper, 1.0});
}
void close_gripper(TabletopTask& task) {
  for (int i = 0; i < 2; ++i) task.step(TabletopAction{task.state().gripper, 0.0});
}

bool same_bits(const TabletopState& a, const TabletopState& b) {
  return std::memcmp(a.gripper.data(), b.gripper.data(), sizeof(double) * 3) == 0 &&
         std::memcmp(a.cube.data(), b.cube.data(), sizeof(double) * 3) == 0 &&
         std::memcmp(a.pad.data(), b.pad.data(), sizeof(double) * 3) == 0 &&
         std::memcmp(&a.opening, &b.opening, sizeof(double)) == 0 && a.holding == b.holding && a.steps == b.steps;
}

TEST(TabletopTask, SameSeedPlacesBitIdenticallyAndAnotherSeedDoesNot) {
  EXPECT_TRUE(same_bits(TabletopTask(42).state(), TabletopTask(42).state()));
  EXPECT_FALSE(same_bits(TabletopTask(42).state(), TabletopTask(43).state()));
}

TEST(SeededRandom, MapsTheEnginesTop53BitsToUnitAndUniform) {
  std::mt19937_64 engine(9);
  SeededRandom random(9);
  const std::uint64_t first = engine();
  EXPECT_EQ(random.unit(), double(first >> 11) / 9007199254740992.0);
  EXPECT_EQ(random.uniform(2.0, 6.0), 2.0 + 4.0 * (double(engine() >> 11) / 9007199254740992.0));
}

TEST(TabletopTask, PlacementKeepsCubeAndPadApartInTheirRectangleAndGripperOpenAtHome) {
  for (std::uint64_t seed = 0; seed < 200; ++seed) {
    const TabletopState s = TabletopTask(seed).state();
    for (const Eigen::Vector3d& p : {s.cube, s.pad}) {
      EXPECT_GE(p.x(), L::kPlaceMinX);
      EXPECT_LT(p.x(), L::kPlaceMaxX);
      EXPECT_GE(p.y(), L::kPlaceMinY);
      EXPECT_LT(p.y(), L::kPlaceMaxY);
    }
    EXPECT_GE(std::hypot(s.cube.x() - s.pad.x(), s.cube.y() - s.pad.y()), L::kMinSeparation) << seed;
    EXPECT_EQ(s.cube.z(), L::kTableTop + L::kCubeSize / 2);
    EXPECT_EQ(s.pad.z(), L::kTableTop + L::kPadThickness);
    EXPECT_LE(std::abs(s.gripper.x() - L::kHomeX), L::kHomeJitter);
    EXPECT_LE(std::abs(s.gripper.y() - L::kHomeY), L::kHomeJitter);
    EXPECT_EQ(s.gripper.z(), L::kHomeZ);
    EXPECT_EQ(s.opening, 1.0);
    EXPECT_FALSE(s.holding);
  }
}

TEST(TabletopTask, GripperMovesAtMostMaxStepTowardsAFarTarget) {
  TabletopTask task(3);
  const Eigen::Vector3d start = task.state().gripper;
  const Eigen::Vector3d target = start + Eigen::Vector3d(0.3, -0.1, -0.1);
  task.step(TabletopAction{target, 1.0});
  const Eigen::Vector3d moved = task.state().gripper - start;
  EXPECT_NEAR(moved.norm(), L::kMaxStep, 1e-12);
  EXPECT_NEAR(moved.normalized().dot((target - start).normalized()), 1.0, 1e-12);
}

TEST(TabletopTask, TargetWithinMaxStepIsReachedInOneStep) {
  TabletopTask task(3);
  const Eigen::Vector3d target = task.state().gripper + Eigen::Vector3d(0.01, 0.02, -0.015);
  task.step(TabletopAction{target, 1.0});
  EXPECT_LT((task.state().gripper - target).norm(), 1e-15);
}

TEST(TabletopTask, TargetOutsideTheReachIsClampedToIt) {
  TabletopTask task(3);
  for (int i = 0; i < 100; ++i) task.step(TabletopAction{{5.0, -5.0, 0.0}, 1.0});
  EXPECT_LT((task.state().gripper - Eigen::Vector3d(L::kReachMaxX, L::kReachMinY, L::kReachMinZ)).norm(), 1e-15);
}

TEST(TabletopTask, OpeningChangesByAtMostMaxOpeningStep) {
  TabletopTask task(3);
  task.step(TabletopAction{task.state().gripper, 0.0});
  EXPECT_EQ(task.state().opening, 1.0 - L::kMaxOpeningStep);
  task.step(TabletopAction{task.state().gripper, -7.0});  // commands are clamped to [0, 1]
  EXPECT_EQ(task.state().opening, 0.0);
}

TEST(TabletopTask, ClosingWithinReachAttachesTheCubeWhichThenFollows) {
  TabletopState start = gripper_at_cube();
  start.gripper += Eigen::Vector3d(L::kGraspReachXY - 1e-4, -(L::kGraspReachXY - 1e-4), L::kGraspReachZ - 1e-4);
  TabletopTask task = task_from(start);
  close_gripper(task);
  ASSERT_TRUE(task.state().holding);
  const Eigen::Vector3d offset = start.cube - start.gripper;
  task.step(TabletopAction{task.state().gripper + Eigen::Vector3d(0, 0, 0.02), 0.0});
  EXPECT_LT((task.state().cube - (task.state().gripper + offset)).norm(), 1e-15);
  EXPECT_NEAR(task.state().cube.z(), start.cube.z() + 0.02, 1e-15);
}

TEST(TabletopTask, ClosingJustOutOfReachLeavesTheCube) {
  for (const Eigen::Vector3d& miss : {Eigen::Vector3d(L::kGraspReachXY + 1e-4, 0, 0),
                                      Eigen::Vector3d(0, -(L::kGraspReachXY + 1e-4), 0),
                                      Eigen::Vector3d(0, 0, L::kGraspReachZ + 1e-4)}) {
    TabletopState start = gripper_at_cube();
    start.gripper += miss;
    TabletopTask task = task_from(start);
    close_gripper(task);
    EXPECT_FALSE(task.state().holding) << miss.transpose();
    EXPECT_EQ(task.state().cube, start.cube);
  }
}

TEST(TabletopTask, ClosedGripperMovedOntoTheCubeDoesNotGraspIt) {
  TabletopState start = gripper_at_cube();
  start.gripper.z() += 0.05;
  TabletopTask task = task_from(start);
  close_gripper(task);
  task.step(TabletopAction{start.cube, 0.0});
  task.step(TabletopAction{start.cube, 0.0});
  EXPECT_FALSE(task.state().holding);
}

TEST(TabletopTask, OpeningDropsTheCubeOntoTheTable) {
  TabletopState start = gripper_at_cube();
  start.holding = true;
  start.opening = 0;
  start.gripper.z() += 0.1;
  start.cube = start.gripper;
  TabletopTask task = task_from(start);
  task.step(TabletopAction{start.gripper, 1.0});
  EXPECT_FALSE(task.state().holding);
  EXPECT_EQ(task.state().cube, Eigen::Vector3d(start.cube.x(), start.cube.y(), L::kTableTop + L::kCubeSize / 2));
  EXPECT_FALSE(task.success());
}

TEST(TabletopTask, OpeningOverThePadDropsTheCubeOntoItsTop) {
  TabletopState start = holding_cube_over_pad({0.05, -0.05});  // off-centre but over the pad
  start.gripper.z() += 0.1;
  start.cube = start.gripper;
  TabletopTask task = task_from(start);
  open_gripper(task);
  EXPECT_EQ(task.state().cube.z(), start.pad.z() + L::kCubeSize / 2);
}

TEST(TabletopTask, CubeReleasedWithinToleranceOfThePadCentreIsASuccess) {
  const double inside = L::kSuccessTolerance - 1e-4;
  TabletopTask task = task_from(holding_cube_over_pad({inside * 0.6, inside * 0.8}));
  EXPECT_FALSE(task.success()) << "still held";
  open_gripper(task);
  EXPECT_TRUE(task.success());
}

TEST(TabletopTask, CubeReleasedJustOutsideTheToleranceIsNoSuccess) {
  const double outside = L::kSuccessTolerance + 1e-4;
  TabletopTask task = task_from(holding_cube_over_pad({-outside * 0.6, outside * 0.8}));
  open_gripper(task);
  EXPECT_FALSE(task.state().holding);
  EXPECT_FALSE(task.success());
}

TEST(TabletopTask, DoneAfterMaxSteps) {
  TabletopTask task(5);
  for (int i = 0; i < L::kMaxSteps - 1; ++i) task.step(TabletopAction{task.state().gripper, 1.0});
  EXPECT_FALSE(task.done());
  task.step(TabletopAction{task.state().gripper, 1.0});
  EXPECT_TRUE(task.done());
}

TEST(TabletopTask, BadActionsAreRefused) {
  TabletopTask task(5);
  EXPECT_THAT([&] { task.step(std::vector<float>{0.1f, 0.2f, 0.9f}); },
              ThrowsMessage<Error>(HasSubstr("expected 4 values [x, y, z, gripper], got 3")));
  EXPECT_THAT([&] { task.step(std::vector<float>{0.1f, NAN, 0.9f, 1}); },
              ThrowsMessage<Error>(HasSubstr("value 1 is not finite")));
  EXPECT_THAT([&] { task.step(TabletopAction{{0, 0, INFINITY}, 1}); },
              ThrowsMessage<Error>(HasSubstr("values must be finite")));
  EXPECT_EQ(task.state().steps, 0);
}

TEST(TabletopTask, BadStatesAreRefused) {
  TabletopState state = gripper_at_cube();
  state.opening = 1.5;
  TabletopTask task;
  EXPECT_THAT([&] { task.reset(state); }, ThrowsMessage<Error>(HasSubstr("opening must be in [0, 1], got 1.5")));
  state.opening = 1;
  state.cube.x() = NAN;
  EXPECT_THAT([&] { task.reset(state); }, ThrowsMessage<Error>(HasSubstr("must be finite")));
}

}  // namespace
}  // namespace remapdp::sim
