// Controller in simulated time, on the small policy: when inferences start, how chunks are stamped
// and joined, what a late chunk skips, the history each inference sees, cancel and reset. Every
// inference costs 250 ms of simulated time, so the schedules below are exact.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <string>
#include <vector>

#include "control_test_util.hpp"

namespace remapdp::control {
namespace {

using std::chrono::milliseconds;
using test::RecordedFrames;
using test::run_ticks;
using test::Tick;

constexpr milliseconds kInferenceCost{250};

SamplerOptions fast_sampler() {
  SamplerOptions s;
  s.kind = SamplerKind::kDdim;
  s.steps = 4;
  return s;
}

ControllerOptions options_with(ChunkJoin join, int start_when_remaining) {
  ControllerOptions o;
  o.join = join;
  o.start_when_remaining = start_when_remaining;
  o.sampler = fast_sampler();
  o.expected_latency = kInferenceCost;
  o.seed = 5;
  return o;
}

class ControllerSchedule : public ::testing::Test {
 protected:
  ControllerSchedule() : policy_(test::control_model()), clock_(kInferenceCost) {}
  std::vector<Tick> run(Controller& controller, int ticks) {
    return run_ticks(controller, clock_, frames_, 0, ticks, policy_.action_dim());
  }
  Policy policy_;
  SimulatedClock clock_;
  RecordedFrames frames_;
};

void expect_tick(const Tick& tick, std::uint64_t chunk, int row, const std::string& where) {
  EXPECT_EQ(tick.action.status, ActionStatus::kScheduled) << where;
  EXPECT_EQ(tick.action.chunk, chunk) << where;
  EXPECT_EQ(tick.action.row, row) << where;
}

TEST_F(ControllerSchedule, ThresholdStartsLateRowsAreSkippedAndTheLoopKeepsUp) {
  ASSERT_EQ(policy_.n_action_steps(), 8);
  Controller controller(policy_, options_with(ChunkJoin::kReplace, 2), clock_);
  const std::vector<Tick> ticks = run(controller, 23);
  // Chunk 1 is asked for at tick 0 and arrives at 250 ms: ticks 0-2 have no action.
  for (int k = 0; k < 3; ++k) EXPECT_EQ(ticks[std::size_t(k)].action.status, ActionStatus::kNone) << "tick " << k;
  // Chunk c is computed from the observation of tick 5 (c - 1), asked for when 2 of the previous
  // chunk's rows remain, and first used at tick 5 (c - 1) + 3, at row 3.
  for (int k = 3; k < 23; ++k) {
    const int c = (k - 3) / 5 + 1;
    expect_tick(ticks[std::size_t(k)], std::uint64_t(c), k - 5 * (c - 1), "tick " + std::to_string(k));
    EXPECT_EQ(ticks[std::size_t(k)].action.due, milliseconds(100 * k));
  }
  const ControllerStats stats = controller.stats();
  EXPECT_EQ(stats.inferences, 5u);  // the fifth was asked for at tick 20 and arrived at 2250 ms
  EXPECT_EQ(stats.late_actions, 4u * 3u) << "chunks 1-4 were taken at row 3";
  EXPECT_EQ(stats.held_ticks, 0u);
  EXPECT_TRUE(stats.keeps_up());
  EXPECT_EQ(stats.last_latency, kInferenceCost);
  EXPECT_EQ(stats.max_latency, kInferenceCost);
}

TEST_F(ControllerSchedule, WithoutAThresholdTheNextInferenceStartsAsSoonAsAChunkArrives) {
  Controller controller(policy_, options_with(ChunkJoin::kReplace, -1), clock_);
  const std::vector<Tick> ticks = run(controller, 15);
  // Chunk c is asked for at tick 3 (c - 1) and taken over at tick 3 c, at row 3.
  for (int k = 3; k < 15; ++k) {
    const int c = k / 3;
    expect_tick(ticks[std::size_t(k)], std::uint64_t(c), k - 3 * (c - 1), "tick " + std::to_string(k));
  }
}

TEST_F(ControllerSchedule, AChunkRunOutIsHeldAndTheLoopDoesNotKeepUp) {
  // Asked for only when no row remains, chunk 2 arrives after chunk 1's last row.
  Controller controller(policy_, options_with(ChunkJoin::kReplace, 0), clock_);
  const std::vector<Tick> ticks = run(controller, 12);
  expect_tick(ticks[7], 1, 7, "tick 7");  // chunk 1's last row: chunk 2 is asked for, to arrive at 950 ms
  EXPECT_EQ(ticks[8].action.status, ActionStatus::kHeld);
  EXPECT_EQ(ticks[8].values, ticks[7].values) << "the last action is held";
  EXPECT_EQ(ticks[9].action.status, ActionStatus::kHeld);
  expect_tick(ticks[10], 2, 3, "tick 10");
  EXPECT_EQ(controller.stats().held_ticks, 2u);
  EXPECT_FALSE(controller.stats().keeps_up());
}

TEST_F(ControllerSchedule, EachInferenceSeesTheHistoryOnePeriodApartPaddedAtTheStart) {
  Controller controller(policy_, options_with(ChunkJoin::kReplace, 2), clock_);
  run(controller, 1);
  const std::vector<float> first(policy_.history_feature(0), policy_.history_feature(0) + policy_.feature_dim());
  const std::vector<float> padded(policy_.history_feature(1), policy_.history_feature(1) + policy_.feature_dim());
  EXPECT_EQ(first, padded) << "the first inference's history is its one observation, twice";
  run_ticks(controller, clock_, frames_, 1, 6, policy_.action_dim());  // chunk 2 asked for at tick 5
  // A policy of our own, observing the frames of ticks 4 and 5, has the same history.
  Policy reference(test::control_model());
  for (std::size_t k : {4u, 5u}) reference.observe(frames_.at(k).cameras, frames_.at(k).state.data(), frames_.at(k).state.size());
  for (std::size_t slot = 0; slot < 2; ++slot) {
    const std::vector<float> expected(reference.history_feature(slot), reference.history_feature(slot) + policy_.feature_dim());
    EXPECT_EQ(std::vector<float>(policy_.history_feature(slot), policy_.history_feature(slot) + policy_.feature_dim()),
              expected) << "slot " << slot;
  }
}

TEST_F(ControllerSchedule, InpaintingHoldsTheRowsThatRunWhileTheNextChunkIsComputed) {
  Controller controller(policy_, options_with(ChunkJoin::kInpaint, 2), clock_);
  run(controller, 9);  // chunk 2: asked for at tick 5, expected to arrive at 750 ms
  const ActionSchedule& schedule = controller.schedule();
  const std::size_t dim = std::size_t(policy_.action_dim());
  for (int row = 0; row < 3; ++row) {  // due at 500, 600, 700 ms: chunk 1's rows 5-7 run then
    ASSERT_NE(schedule.chunk_row(2, row), nullptr);
    const std::vector<float> held(schedule.chunk_row(2, row), schedule.chunk_row(2, row) + dim);
    EXPECT_EQ(held, std::vector<float>(schedule.chunk_row(1, 5 + row), schedule.chunk_row(1, 5 + row) + dim))
        << "row " << row;
  }
  const std::vector<float> joined(schedule.chunk_row(2, 3), schedule.chunk_row(2, 3) + dim);
  EXPECT_NE(joined, std::vector<float>(schedule.chunk_row(2, 2), schedule.chunk_row(2, 2) + dim))
      << "the rows after the held ones are sampled";
}

TEST_F(ControllerSchedule, TemporalEnsemblingAveragesTheChunksDueNow) {
  ControllerOptions options = options_with(ChunkJoin::kTemporalEnsemble, -1);
  options.ensemble_decay = 0.25;
  Controller controller(policy_, options, clock_);
  const std::vector<Tick> ticks = run(controller, 7);
  // At tick 6 (600 ms): chunk 1 (stamped 0) row 6 and chunk 2 (stamped 300 ms, arrived at 550) row 3.
  const ActionSchedule& schedule = controller.schedule();
  const float* older = schedule.chunk_row(1, 6);
  const float* newer = schedule.chunk_row(2, 3);
  ASSERT_TRUE(older != nullptr && newer != nullptr);
  const float w = std::exp(-0.25f);
  for (std::size_t d = 0; d < std::size_t(policy_.action_dim()); ++d) {
    const float expected = (older[d] + w * newer[d]) / (1.0f + w);
    EXPECT_NEAR(ticks[6].values[d], expected, 1e-5f * (1.0f + std::fabs(expected))) << "dimension " << d;
  }
  expect_tick(ticks[6], 2, 3, "tick 6");
}

TEST_F(ControllerSchedule, ACancelledInferenceNeverArrives) {
  ControllerOptions options = options_with(ChunkJoin::kReplace, -1);
  options.sampler = SamplerOptions{};  // the trained 100 steps: long enough to cancel mid-way
  Controller controller(policy_, options, clock_);
  const io::LoadedFrame& frame = frames_.at(0);
  std::vector<float> action(std::size_t(policy_.action_dim()));
  controller.push(milliseconds(0), frame.cameras, frame.state.data(), frame.state.size());
  controller.action_at(milliseconds(0), action.data());  // asks for chunk 1
  controller.cancel();
  controller.settle();
  EXPECT_EQ(controller.action_at(milliseconds(5000), action.data()).status, ActionStatus::kNone);
  EXPECT_EQ(controller.stats().inferences, 0u);
  controller.settle();
  EXPECT_EQ(controller.action_at(milliseconds(5300), action.data()).chunk, 1u) << "the next request is served";
}

TEST_F(ControllerSchedule, ResetStartsANewEpisode) {
  Controller controller(policy_, options_with(ChunkJoin::kReplace, 2), clock_);
  run(controller, 9);
  controller.reset();
  std::vector<float> action(std::size_t(policy_.action_dim()));
  EXPECT_EQ(controller.action_at(milliseconds(900), action.data()).status, ActionStatus::kNone);
  // The new episode's first observation (frame 2, at 10 s) fills the whole history.
  const std::vector<Tick> ticks = run_ticks(controller, clock_, frames_, 100, 104, policy_.action_dim());
  EXPECT_EQ(ticks[3].action.due, milliseconds(10300));
  EXPECT_EQ(ticks[3].action.row, 3);
  const std::vector<float> first(policy_.history_feature(0), policy_.history_feature(0) + policy_.feature_dim());
  EXPECT_EQ(first, std::vector<float>(policy_.history_feature(1), policy_.history_feature(1) + policy_.feature_dim()));
}

TEST_F(ControllerSchedule, RefusesBadOptionsAndObservations) {
  ControllerOptions bad;
  bad.control_rate_hz = 0;
  EXPECT_THROW(Controller(policy_, bad, clock_), Error);
  bad = ControllerOptions{};
  bad.observation_capacity = policy_.n_obs_steps();
  EXPECT_THROW(Controller(policy_, bad, clock_), Error);
  Controller controller(policy_, {}, clock_);
  const std::vector<float> short_state(policy_.state_dim() - 1, 0.0f);
  EXPECT_THROW(controller.push(milliseconds(0), frames_.at(0).cameras, short_state.data(), short_state.size()), Error);
  const std::vector<float> state(policy_.state_dim(), 0.0f);
  try {
    controller.push_views(milliseconds(0), {ViewImages{}}, state.data(), state.size());
    ADD_FAILURE() << "one view pushed for a rig of three";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("got 1 views, the rig has 3"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace remapdp::control
