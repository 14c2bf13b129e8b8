// ActionSchedule: stamped action chunks and the action due at any time.
//
// Row i of a chunk is due during [first_due + i * period, first_due + (i + 1) * period): the
// controller stamps first_due with the time of the observation the chunk was computed from, as
// diffusion_policy's real-robot runner schedules actions at obs_time + i * dt. A chunk counts from
// its arrival on: a query at t gets the row whose slot holds t, so rows due before then are
// skipped. Past a chunk's last row its last action is held. How overlapping chunks join:
// - kReplace: the newest arrived chunk alone;
// - kTemporalEnsemble: every arrived chunk with a row due now, weighted exp(-decay * k) with k = 0
//   for the oldest of them (ACT's temporal ensembling);
// - kInpaint: as kReplace, for chunks whose first rows were held to the previous chunk's while they
//   were sampled (Policy::predict's held rows), so that they join without a jump.
// Storage is fixed when the schedule is built: adding and querying never allocate.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "remapdp/control/clock.hpp"
#include "remapdp/core/error.hpp"

namespace remapdp::control {

enum class ChunkJoin { kReplace, kTemporalEnsemble, kInpaint };

inline const char* chunk_join_name(ChunkJoin join) {
  switch (join) {
    case ChunkJoin::kTemporalEnsemble: return "temporal-ensemble";
    case ChunkJoin::kInpaint: return "inpaint";
    default: return "replace";
  }
}

enum class ActionStatus {
  kNone,       // no chunk has arrived yet
  kScheduled,  // a row due now
  kHeld,       // every arrived row is past: the last one is held
};

struct ScheduledAction {
  ActionStatus status = ActionStatus::kNone;
  std::uint64_t chunk = 0;  // sequence number of the chunk the row is from (the newest, when ensembled)
  int row = -1;
  Timestamp due{};  // start of the row's slot
};

struct ScheduleShape {
  int rows = 0;  // actions per chunk (n_action_steps)
  int action_dim = 0;
  Duration period{};  // between two rows: 1 / control rate
  ChunkJoin join = ChunkJoin::kReplace;
  double ensemble_decay = 0.01;  // kTemporalEnsemble's weight exponent per chunk
  int kept_chunks = 2;           // chunks remembered; older ones no longer contribute
};

class ActionSchedule {
 public:
  explicit ActionSchedule(const ScheduleShape& shape) : shape_(shape) {
    require(shape.rows >= 1 && shape.action_dim >= 1, "action schedule: rows and action_dim must be positive");
    require(shape.period.count() > 0, "action schedule: the control period must be positive");
    require(shape.kept_chunks >= 1, "action schedule: kept_chunks must be at least 1");
    require(std::isfinite(shape.ensemble_decay) && shape.ensemble_decay >= 0,
            "action schedule: ensemble_decay must be finite and not negative");
    const std::size_t kept = std::size_t(shape.kept_chunks);
    actions_.resize(kept * row_floats() * std::size_t(shape.rows));
    chunks_.resize(kept);
  }

  const ScheduleShape& shape() const { return shape_; }
  int chunks() const { return count_; }

  // Row `row` of chunk `sequence` (action_dim values), or nullptr when it is not kept.
  const float* chunk_row(std::uint64_t sequence, int row) const {
    for (int k = 0; k < count_; ++k) {
      if (chunks_[std::size_t(kept_index(k))].sequence == sequence && row >= 0 && row < shape_.rows) {
        return chunk_actions(kept_index(k)) + std::size_t(row) * row_floats();
      }
    }
    return nullptr;
  }

  // Whether the chunk added last arrives after `t`.
  bool arrives_after(Timestamp t) const { return count_ > 0 && newest().arrival > t; }

  // Adds chunk `sequence` (rows x action_dim actions): row i due at first_due + i * period, seen
  // by queries from `arrival` on. Chunks arrive in order; the oldest kept one is forgotten.
  void add(std::uint64_t sequence, Timestamp first_due, Timestamp arrival, const float* actions) {
    require(count_ == 0 || arrival >= newest().arrival, "action schedule: chunk ", sequence,
            " arrives before the chunk added last");
    next_ = (next_ + 1) % shape_.kept_chunks;
    count_ = std::min(count_ + 1, shape_.kept_chunks);
    chunks_[std::size_t(next_)] = {sequence, first_due, arrival};
    std::copy(actions, actions + chunk_floats(), chunk_actions(next_));
  }

  // Copies `other` (built with the same shape) without allocating.
  void assign(const ActionSchedule& other) {
    std::copy(other.actions_.begin(), other.actions_.end(), actions_.begin());
    std::copy(other.chunks_.begin(), other.chunks_.end(), chunks_.begin());
    count_ = other.count_;
    next_ = other.next_;
  }

  void clear() { count_ = 0; }

  // The action due at `t`, written to out[0, action_dim) unless the status is kNone.
  ScheduledAction action_at(Timestamp t, float* out) const {
    const int newest_index = newest_arrived(t);
    if (newest_index < 0) return {};
    if (shape_.join == ChunkJoin::kTemporalEnsemble) return ensembled(t, out, newest_index);
    const Stamp& chunk = chunks_[std::size_t(newest_index)];
    const std::int64_t slot = slots_since(chunk.first_due, t);
    const int row = static_cast<int>(std::clamp<std::int64_t>(slot, 0, shape_.rows - 1));
    copy_row(newest_index, row, out);
    return {slot < shape_.rows ? ActionStatus::kScheduled : ActionStatus::kHeld, chunk.sequence, row, due(chunk, row)};
  }

  // Rows of the newest chunk arrived by `t` whose slots start after t's; 0 before any has arrived.
  int remaining_at(Timestamp t) const {
    const int newest_index = newest_arrived(t);
    if (newest_index < 0) return 0;
    const std::int64_t slot = slots_since(chunks_[std::size_t(newest_index)].first_due, t);
    return static_cast<int>(std::clamp<std::int64_t>(shape_.rows - 1 - slot, 0, shape_.rows));
  }

 private:
  struct Stamp {
    std::uint64_t sequence = 0;
    Timestamp first_due{}, arrival{};
  };

  std::size_t row_floats() const { return std::size_t(shape_.action_dim); }
  std::size_t chunk_floats() const { return row_floats() * std::size_t(shape_.rows); }
  float* chunk_actions(int index) { return actions_.data() + std::size_t(index) * chunk_floats(); }
  const float* chunk_actions(int index) const { return actions_.data() + std::size_t(index) * chunk_floats(); }
  void copy_row(int index, int row, float* out) const {
    const float* from = chunk_actions(index) + std::size_t(row) * row_floats();
    std::copy(from, from + row_floats(), out);
  }
  const Stamp& newest() const { return chunks_[std::size_t(next_)]; }
  Timestamp due(const Stamp& chunk, int row) const { return chunk.first_due + shape_.period * row; }

  // Whole periods from `from` to `t`, rounded down (negative before `from`).
  std::int64_t slots_since(Timestamp from, Timestamp t) const {
    const std::int64_t elapsed = (t - from).count(), period = shape_.period.count();
    return elapsed >= 0 ? elapsed / period : -((-elapsed + period - 1) / period);
  }

  // Index of the k-th newest kept chunk (k = 0: the newest).
  int kept_index(int k) const { return (next_ - k + shape_.kept_chunks) % shape_.kept_chunks; }

  // The newest chunk that has arrived by t and whose first row is due by then, or -1.
  int newest_arrived(Timestamp t) const {
    for (int k = 0; k < count_; ++k) {
      const Stamp& chunk = chunks_[std::size_t(kept_index(k))];
      if (chunk.arrival <= t && chunk.first_due <= t) return kept_index(k);
    }
    return -1;
  }

  ScheduledAction ensembled(Timestamp t, float* out, int newest_index) const {
    std::fill(out, out + row_floats(), 0.0f);
    double total = 0;
    int contributors = 0;
    ScheduledAction result;
    for (int k = count_ - 1; k >= 0; --k) {  // oldest first: it weighs most
      const int index = kept_index(k);
      const Stamp& chunk = chunks_[std::size_t(index)];
      const std::int64_t slot = slots_since(chunk.first_due, t);
      if (chunk.arrival > t || slot < 0 || slot >= shape_.rows) continue;
      const double weight = std::exp(-shape_.ensemble_decay * contributors++);
      const float* row = chunk_actions(index) + std::size_t(slot) * row_floats();
      for (std::size_t d = 0; d < row_floats(); ++d) out[d] += static_cast<float>(weight * row[d]);
      total += weight;
      result = {ActionStatus::kScheduled, chunk.sequence, int(slot), due(chunk, int(slot))};
    }
    if (contributors == 0) {
      const Stamp& chunk = chunks_[std::size_t(newest_index)];
      copy_row(newest_index, shape_.rows - 1, out);
      return {ActionStatus::kHeld, chunk.sequence, shape_.rows - 1, due(chunk, shape_.rows - 1)};
    }
    for (std::size_t d = 0; d < row_floats(); ++d) out[d] = static_cast<float>(out[d] / total);
    return result;
  }

  ScheduleShape shape_;
  std::vector<float> actions_;  // kept_chunks x rows x action_dim
  std::vector<Stamp> chunks_;
  int count_ = 0;
  int next_ = -1;  // index of the newest chunk
};

}  // namespace remapdp::control
