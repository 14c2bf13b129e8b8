// ActionSchedule: which row is due when, what a late arrival hides, how many rows remain, and how
// overlapping chunks join (replace, temporal ensembling), with exact expected schedules.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <vector>

#include "remapdp/control/action_schedule.hpp"
#include "remapdp/core/error.hpp"

namespace remapdp::control {
namespace {

using std::chrono::milliseconds;

constexpr int kScheduleRows = 4, kScheduleDim = 2;

ScheduleShape shape_of(ChunkJoin join, int kept = 2) {
  ScheduleShape s;
  s.rows = kScheduleRows;
  s.action_dim = kScheduleDim;
  s.period = milliseconds(100);
  s.join = join;
  s.kept_chunks = kept;
  return s;
}

// Row r of chunk c holds (10 c + r, -(10 c + r)).
std::vector<float> numbered_chunk(int c) {
  std::vector<float> actions;
  for (int r = 0; r < kScheduleRows; ++r) {
    actions.push_back(float(10 * c + r));
    actions.push_back(-float(10 * c + r));
  }
  return actions;
}

void add_numbered(ActionSchedule& schedule, int c, milliseconds first_due, milliseconds arrival) {
  schedule.add(std::uint64_t(c), first_due, arrival, numbered_chunk(c).data());
}

TEST(ActionSchedule, RowIsDueForItsWholeSlotThenTheLastIsHeld) {
  ActionSchedule schedule(shape_of(ChunkJoin::kReplace));
  float action[kScheduleDim];
  EXPECT_EQ(schedule.action_at(milliseconds(0), action).status, ActionStatus::kNone);
  add_numbered(schedule, 1, milliseconds(1000), milliseconds(1000));
  EXPECT_EQ(schedule.action_at(milliseconds(999), action).status, ActionStatus::kNone) << "before its first slot";
  const struct {
    int at_ms, row;
    ActionStatus status;
  } expected[] = {{1000, 0, ActionStatus::kScheduled}, {1099, 0, ActionStatus::kScheduled},
                  {1100, 1, ActionStatus::kScheduled}, {1399, 3, ActionStatus::kScheduled},
                  {1400, 3, ActionStatus::kHeld},      {5000, 3, ActionStatus::kHeld}};
  for (const auto& e : expected) {
    const ScheduledAction a = schedule.action_at(milliseconds(e.at_ms), action);
    EXPECT_EQ(a.status, e.status) << e.at_ms << " ms";
    EXPECT_EQ(a.row, e.row) << e.at_ms << " ms";
    EXPECT_EQ(a.chunk, 1u);
    EXPECT_EQ(a.due, milliseconds(1000 + 100 * e.row));
    EXPECT_EQ(action[0], float(10 + e.row));
    EXPECT_EQ(action[1], -float(10 + e.row));
  }
}

TEST(ActionSchedule, AChunkCountsFromItsArrivalAndSkipsTheRowsDueBefore) {
  ActionSchedule schedule(shape_of(ChunkJoin::kReplace));
  float action[kScheduleDim];
  add_numbered(schedule, 1, milliseconds(0), milliseconds(0));
  add_numbered(schedule, 2, milliseconds(100), milliseconds(250));  // computed from the 100 ms observation
  EXPECT_TRUE(schedule.arrives_after(milliseconds(249)));
  EXPECT_FALSE(schedule.arrives_after(milliseconds(250)));
  const ScheduledAction before = schedule.action_at(milliseconds(200), action);
  EXPECT_EQ(before.chunk, 1u);
  EXPECT_EQ(before.row, 2);
  const ScheduledAction after = schedule.action_at(milliseconds(300), action);
  EXPECT_EQ(after.chunk, 2u);
  EXPECT_EQ(after.row, 2) << "rows 0 and 1 of chunk 2 were due before it arrived";
  EXPECT_EQ(action[0], 22.0f);
}

TEST(ActionSchedule, RemainingCountsTheNewestArrivedChunksRowsAfterNow) {
  ActionSchedule schedule(shape_of(ChunkJoin::kReplace));
  EXPECT_EQ(schedule.remaining_at(milliseconds(0)), 0);
  add_numbered(schedule, 1, milliseconds(0), milliseconds(0));
  EXPECT_EQ(schedule.remaining_at(milliseconds(0)), 3);
  EXPECT_EQ(schedule.remaining_at(milliseconds(150)), 2);
  EXPECT_EQ(schedule.remaining_at(milliseconds(300)), 0);
  EXPECT_EQ(schedule.remaining_at(milliseconds(900)), 0);
  add_numbered(schedule, 2, milliseconds(300), milliseconds(350));
  EXPECT_EQ(schedule.remaining_at(milliseconds(340)), 0) << "chunk 2 has not arrived";
  EXPECT_EQ(schedule.remaining_at(milliseconds(350)), 3);
}

TEST(ActionSchedule, TemporalEnsembleWeighsTheOlderChunkMost) {
  ScheduleShape shape = shape_of(ChunkJoin::kTemporalEnsemble, kScheduleRows);
  shape.ensemble_decay = 0.5;
  ActionSchedule schedule(shape);
  add_numbered(schedule, 1, milliseconds(0), milliseconds(0));
  add_numbered(schedule, 2, milliseconds(200), milliseconds(200));
  float action[kScheduleDim];
  // At 250 ms: chunk 1's row 2 (12) and chunk 2's row 0 (20), weights 1 and exp(-0.5).
  const ScheduledAction both = schedule.action_at(milliseconds(250), action);
  const float w = std::exp(-0.5f);
  EXPECT_EQ(both.status, ActionStatus::kScheduled);
  EXPECT_EQ(both.chunk, 2u);
  EXPECT_EQ(both.row, 0);
  EXPECT_NEAR(action[0], (12.0f + w * 20.0f) / (1.0f + w), 1e-5f);
  EXPECT_NEAR(action[1], -(12.0f + w * 20.0f) / (1.0f + w), 1e-5f);
  // At 450 ms chunk 1 is past: chunk 2's row 2 alone.
  schedule.action_at(milliseconds(450), action);
  EXPECT_EQ(action[0], 22.0f);
  // Past both: chunk 2's last row is held.
  EXPECT_EQ(schedule.action_at(milliseconds(900), action).status, ActionStatus::kHeld);
  EXPECT_EQ(action[0], 23.0f);
}

TEST(ActionSchedule, ForgetsChunksBeyondWhatItKeeps) {
  ActionSchedule schedule(shape_of(ChunkJoin::kReplace, 2));
  for (int c = 1; c <= 3; ++c) add_numbered(schedule, c, milliseconds(100 * c), milliseconds(100 * c));
  EXPECT_EQ(schedule.chunks(), 2);
  EXPECT_EQ(schedule.chunk_row(1, 0), nullptr);
  ASSERT_NE(schedule.chunk_row(3, 1), nullptr);
  EXPECT_EQ(schedule.chunk_row(3, 1)[0], 31.0f);
  ActionSchedule copy(shape_of(ChunkJoin::kReplace, 2));
  copy.assign(schedule);
  float action[kScheduleDim];
  EXPECT_EQ(copy.action_at(milliseconds(350), action).chunk, 3u);
  copy.clear();
  EXPECT_EQ(copy.action_at(milliseconds(350), action).status, ActionStatus::kNone);
}

TEST(ActionSchedule, RefusesBadShapesAndOutOfOrderChunks) {
  ScheduleShape bad = shape_of(ChunkJoin::kReplace);
  bad.period = milliseconds(0);
  EXPECT_THROW(ActionSchedule{bad}, Error);
  bad = shape_of(ChunkJoin::kReplace);
  bad.ensemble_decay = -1;
  EXPECT_THROW(ActionSchedule{bad}, Error);
  ActionSchedule schedule(shape_of(ChunkJoin::kReplace));
  add_numbered(schedule, 1, milliseconds(0), milliseconds(500));
  EXPECT_THROW(add_numbered(schedule, 2, milliseconds(100), milliseconds(400)), Error);
}

}  // namespace
}  // namespace remapdp::control
