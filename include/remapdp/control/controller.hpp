// Controller: a Policy in a robot's control loop, with inference on a background thread.
//
//   remapdp::control::Controller controller(policy, options);      // options.control_rate_hz = 10
//   camera thread:  controller.push(stamp, cameras, state.data(), state.size());
//   control thread: every period, controller.action_at(now, action.data()) and send it
//
// Observations are pushed, timestamped, from any thread and copied (control/observation_store.hpp).
// The control thread's action_at(t) never blocks and never allocates: it returns the action due at
// t from the chunks that have arrived (control/action_schedule.hpp), and asks for the next
// inference when at most `start_when_remaining` of the newest chunk's rows remain (or at every
// call, when negative). One inference runs at a time, on the newest observation stamped by the
// time it was asked for, with that observation's history; its chunk is stamped from the
// observation (row i due at t_obs + i / rate) and arrives when the clock says it is done.
//
// In simulated time (SimulatedClock), a simulator steps the loop itself: push the observation of
// time t, call action_at(t), then settle(), which waits for the inference it started, so that a
// run depends on the seed and the clock alone.
#pragma once

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <limits>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "remapdp/control/action_schedule.hpp"
#include "remapdp/control/clock.hpp"
#include "remapdp/control/observation_store.hpp"
#include "remapdp/control/wakeup.hpp"
#include "remapdp/core/error.hpp"
#include "remapdp/diffusion/noise.hpp"
#include "remapdp/policy.hpp"

namespace remapdp::control {

struct ControllerOptions {
  double control_rate_hz = 10;  // actions per second (the published setup: 10)
  ChunkJoin join = ChunkJoin::kReplace;
  // Ask for the next inference once at most this many rows of the newest chunk remain; negative:
  // whenever none is in flight.
  int start_when_remaining = -1;
  double ensemble_decay = 0.01;  // kTemporalEnsemble: weight exp(-decay k), k = 0 the oldest chunk
  // kInpaint: how long an inference is taken to last until one has been measured.
  Duration expected_latency{0};
  SamplerOptions sampler;
  std::uint64_t seed = 0;  // of the sampler's Gaussian noise
  int observation_capacity = 16;
};

struct ControllerStats {
  std::uint64_t inferences = 0;  // chunks that arrived
  std::uint64_t cancelled = 0;
  std::uint64_t failed = 0;  // inferences that threw (last_error() says why)
  Duration last_latency{}, max_latency{};  // clock time from an inference's start to its arrival
  // Rows never executed because their slot had passed when action_at first took their chunk
  // (a chunk taken when all its rows are past executes its last one, held).
  std::uint64_t late_actions = 0;
  std::uint64_t held_ticks = 0;  // action_at calls after a chunk had arrived that found no row due
  // Whether every action_at call since the first chunk arrived found a row due.
  bool keeps_up() const { return inferences > 0 && held_ticks == 0; }
};

class Controller {
 public:
  Controller(Policy& policy, const ControllerOptions& options = {}, const Clock& clock = steady_clock())
      : policy_(policy),
        options_(checked(options)),
        clock_(clock),
        period_(std::chrono::duration_cast<Duration>(std::chrono::duration<double>(1.0 / options.control_rate_hz))),
        store_(options.observation_capacity, policy.n_obs_steps(), period_),
        planned_(shape()),
        published_(shape()),
        local_(shape()),
        noise_(options.seed),
        held_(std::size_t(policy.n_action_steps()) * std::size_t(policy.action_dim())) {
    history_.observations.reserve(std::size_t(policy.n_obs_steps()));
    fed_.reserve(std::size_t(policy.n_obs_steps()) * 2);
    worker_ = std::thread([this] { run(); });
  }
  Controller(const Controller&) = delete;
  Controller& operator=(const Controller&) = delete;
  ~Controller() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stopping_ = true;
      cancel_ = true;
    }
    wakeup_.give();
    worker_.join();
  }

  static const Clock& steady_clock() {
    static const SteadyClock clock;
    return clock;
  }
  const Clock& clock() const { return clock_; }
  Duration period() const { return period_; }

  // An observation at `stamp`: camera frames (fused and reprojected by the policy's rig) or views
  // (one per rig view, in its order). Refused here, naming the problem, unless the policy can use it.
  void push(Timestamp stamp, const std::vector<geometry::RgbdFrame>& cameras, const float* state,
            std::size_t state_size) {
    require(!cameras.empty(), "controller: an observation needs at least one camera frame");
    check_state(state_size);
    store_.push_cameras(stamp, cameras, state, state_size);
    wakeup_.give();
  }
  void push_views(Timestamp stamp, const std::vector<ViewImages>& views, const float* state, std::size_t state_size) {
    check_views(views);
    check_state(state_size);
    store_.push_views(stamp, views, state, state_size);
    wakeup_.give();
  }

  // The action due at `t` into out[0, action_dim) (unless kNone); from the control thread only.
  ScheduledAction action_at(Timestamp t, float* out) {
    const bool current = refresh_local();
    const ScheduledAction action = local_.action_at(t, out);
    if (action.status == ActionStatus::kHeld) held_ticks_.fetch_add(1, std::memory_order_relaxed);
    if (action.status != ActionStatus::kNone && action.chunk != last_chunk_) {
      late_actions_.fetch_add(std::uint64_t(action.row), std::memory_order_relaxed);
      last_chunk_ = action.chunk;
    }
    if (current && wants_inference(t)) {  // a request not yet taken up moves to the newer time
      requested_at_.store(t.count(), std::memory_order_relaxed);
      requested_.store(true, std::memory_order_release);
      wakeup_.give();
    }
    return action;
  }

  // The chunks as the last action_at call saw them (arrived or not); from the control thread only.
  const ActionSchedule& schedule() const { return local_; }

  // Stops the inference in flight (its chunk never arrives) and drops a pending request.
  void cancel() {
    std::lock_guard<std::mutex> lock(mutex_);
    requested_.store(false, std::memory_order_relaxed);
    if (in_flight_) cancel_ = true;
  }

  // A new episode: cancels, forgets the observations and the chunks, and resets the policy.
  void reset() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      requested_.store(false, std::memory_order_relaxed);
      if (in_flight_) cancel_ = true;
      reset_pending_ = true;
    }
    wakeup_.give();
    settle();
  }

  // Waits until no inference is in flight or about to start (for simulated time).
  void settle() {
    std::unique_lock<std::mutex> lock(mutex_);
    settled_.wait(lock, [&] { return stopping_ || (!in_flight_ && !reset_pending_ && !startable()); });
  }

  ControllerStats stats() const {
    std::lock_guard<std::mutex> lock(mutex_);
    ControllerStats s = stats_;
    s.held_ticks = held_ticks_.load(std::memory_order_relaxed);
    s.late_actions = late_actions_.load(std::memory_order_relaxed);
    return s;
  }
  std::string last_error() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return last_error_;
  }

 private:
  void check_state(std::size_t state_size) const {
    require(state_size == policy_.state_dim(), "controller: the state has ", state_size, " values, the policy takes ",
            policy_.state_dim());
  }

  void check_views(const std::vector<ViewImages>& views) const {
    const geometry::Rig& rig = policy_.rig();
    require(views.size() == rig.views.size(), "controller: got ", views.size(), " views, the rig has ", rig.views.size());
    for (std::size_t v = 0; v < views.size(); ++v) {
      const cv::Size size(rig.width, rig.height);
      require(views[v].rgb.type() == CV_8UC3 && views[v].rgb.size() == size, "controller: view '", rig.views[v].name,
              "': rgb must be CV_8UC3 of ", size.width, "x", size.height);
      require(views[v].pointmap.type() == CV_32FC3 && views[v].pointmap.size() == size, "controller: view '",
              rig.views[v].name, "': pointmap must be CV_32FC3 of ", size.width, "x", size.height);
    }
  }

  static ControllerOptions checked(const ControllerOptions& options) {
    require(std::isfinite(options.control_rate_hz) && options.control_rate_hz > 0,
            "controller: control_rate_hz must be positive, got ", options.control_rate_hz);
    require(options.expected_latency.count() >= 0, "controller: expected_latency must not be negative");
    return options;
  }

  ScheduleShape shape() const {
    ScheduleShape s;
    s.rows = policy_.n_action_steps();
    s.action_dim = policy_.action_dim();
    s.period = period_;
    s.join = options_.join;
    s.ensemble_decay = options_.ensemble_decay;
    s.kept_chunks = options_.join == ChunkJoin::kTemporalEnsemble ? s.rows : 2;
    return s;
  }

  // Copies newly published chunks into the control thread's own schedule, without waiting: if the
  // inference thread is publishing right now, the copy waits for the next call. False then.
  bool refresh_local() {
    const std::uint64_t version = version_.load(std::memory_order_acquire);
    if (version == local_version_) return true;
    std::unique_lock<std::mutex> lock(publish_mutex_, std::try_to_lock);
    if (!lock.owns_lock()) return false;
    local_.assign(published_);
    local_version_ = version_.load(std::memory_order_relaxed);
    return true;
  }

  // In simulated time a finished inference is still in flight until its chunk arrives.
  bool wants_inference(Timestamp t) const {
    if (in_flight_flag_.load(std::memory_order_acquire) || local_.arrives_after(t)) return false;
    return options_.start_when_remaining < 0 || local_.remaining_at(t) <= options_.start_when_remaining;
  }

  // Under mutex_: a request that an observation can serve.
  bool startable() {
    return requested_.load(std::memory_order_acquire) &&
           store_.has_observation(Timestamp(requested_at_.load(std::memory_order_relaxed)), last_stamp_);
  }

  void run() {
    for (;;) {
      Timestamp started{};
      {
        std::unique_lock<std::mutex> lock(mutex_);
        while (!(stopping_ || reset_pending_ || startable())) {
          lock.unlock();
          wakeup_.wait();
          lock.lock();
        }
        if (stopping_) return;
        if (reset_pending_) {
          forget_episode();
          settled_.notify_all();
          continue;
        }
        started = Timestamp(requested_at_.load(std::memory_order_relaxed));
        if (!requested_.load(std::memory_order_acquire) || !store_.pick(started, last_stamp_, history_)) continue;
        requested_.store(false, std::memory_order_relaxed);
        in_flight_ = true;
        in_flight_flag_.store(true, std::memory_order_release);
        cancel_ = false;
      }
      infer(started);
      store_.release(history_);
      {
        std::lock_guard<std::mutex> lock(mutex_);
        in_flight_ = false;
        in_flight_flag_.store(false, std::memory_order_release);
      }
      settled_.notify_all();
    }
  }

  void infer(Timestamp started) {
    const auto real_start = std::chrono::steady_clock::now();
    const Timestamp first_due = history_.newest_stamp();
    try {
      feed_policy();
      PredictControl control;
      control.cancel = &cancel_;
      if (options_.join == ChunkJoin::kInpaint) {
        control.held_rows = hold_rows(first_due, started + latency_estimate());
        control.held_actions = held_.data();
      }
      const ActionChunk& chunk = policy_.predict(noise_, options_.sampler, control);
      const Timestamp arrival = clock_.inference_done(started, std::chrono::steady_clock::now() - real_start);
      publish(chunk, first_due, started, arrival);
    } catch (const Cancelled&) {
      std::lock_guard<std::mutex> lock(mutex_);
      ++stats_.cancelled;
      fed_.clear();  // the policy's history may hold frames of a cancelled episode
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> lock(mutex_);
      ++stats_.failed;
      last_error_ = e.what();
      fed_.clear();
      last_stamp_ = first_due;  // the next inference waits for a newer observation
    }
  }

  // Feeds the policy so that its history is history_: the newest observation alone when the
  // policy's history already ends with the older ones, else all of them after a reset.
  void feed_policy() {
    const std::size_t n = history_.observations.size();
    bool shifted = !fed_.empty() && fed_.size() >= n - 1;
    for (std::size_t k = 0; shifted && k + 1 < n; ++k) {
      shifted = fed_[fed_.size() - (n - 1) + k] == history_.observations[k]->id;
    }
    if (shifted && n > 1) {
      observe(*history_.observations.back());
      return;
    }
    policy_.reset();
    fed_.clear();
    for (std::size_t k = 0; k < n; ++k) {
      // The policy pads a short history with its oldest frame: a repeated first one is observed once.
      if (k > 0 && history_.observations[k] == history_.observations[k - 1] && fed_.size() == 1) continue;
      observe(*history_.observations[k]);
    }
  }

  void observe(const StoredObservation& observation) {
    if (observation.from_views) {
      policy_.observe_views(observation.views, observation.state.data(), observation.state.size());
    } else {
      policy_.observe(observation.cameras, observation.state.data(), observation.state.size());
    }
    if (fed_.size() == fed_.capacity()) fed_.erase(fed_.begin());
    fed_.push_back(observation.id);
  }

  Duration latency_estimate() {
    std::lock_guard<std::mutex> lock(mutex_);
    return stats_.inferences > 0 ? stats_.last_latency : options_.expected_latency;
  }

  // kInpaint: the rows of the next chunk that the current chunks will have executed by `arrival`,
  // copied to held_; returns how many (they stop at the first slot no arrived chunk covers).
  int hold_rows(Timestamp first_due, Timestamp arrival) {
    const std::size_t dim = std::size_t(policy_.action_dim());
    int rows = 0;
    for (; rows < policy_.n_action_steps(); ++rows) {
      const Timestamp due = first_due + period_ * rows;
      if (due >= arrival) break;
      if (planned_.action_at(due, held_.data() + std::size_t(rows) * dim).status != ActionStatus::kScheduled) break;
    }
    return rows;
  }

  void publish(const ActionChunk& chunk, Timestamp first_due, Timestamp started, Timestamp arrival) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (reset_pending_) return;
    if (cancel_) {  // cancelled after its last denoising step
      ++stats_.cancelled;
      return;
    }
    const std::uint64_t sequence = ++stats_.inferences;
    planned_.add(sequence, first_due, arrival, chunk.executed.data());
    {
      std::lock_guard<std::mutex> publishing(publish_mutex_);
      published_.assign(planned_);
      version_.fetch_add(1, std::memory_order_release);
    }
    const Duration latency = arrival - started;
    stats_.last_latency = latency;
    stats_.max_latency = std::max(stats_.max_latency, latency);
    last_stamp_ = first_due;
  }

  // Under mutex_, between inferences.
  void forget_episode() {
    policy_.reset();
    fed_.clear();
    store_.clear();
    planned_.clear();
    {
      std::lock_guard<std::mutex> publishing(publish_mutex_);
      published_.clear();
      version_.fetch_add(1, std::memory_order_release);
    }
    last_stamp_ = Timestamp(std::numeric_limits<Duration::rep>::min());
    reset_pending_ = false;
  }

  Policy& policy_;
  const ControllerOptions options_;
  const Clock& clock_;
  const Duration period_;
  ObservationStore store_;

  mutable std::mutex mutex_;  // guards what follows up to publish_mutex_
  std::condition_variable settled_;
  bool stopping_ = false, reset_pending_ = false, in_flight_ = false;
  std::atomic<bool> cancel_{false};
  ActionSchedule planned_;  // every chunk so far, as the inference thread plans with them
  ControllerStats stats_;
  std::string last_error_;
  Timestamp last_stamp_{std::numeric_limits<Duration::rep>::min()};  // newest observation used

  std::mutex publish_mutex_;  // the hand-over to the control thread
  ActionSchedule published_;
  std::atomic<std::uint64_t> version_{0};

  // The control thread's.
  ActionSchedule local_;
  std::uint64_t local_version_ = 0;
  std::uint64_t last_chunk_ = 0;
  std::atomic<std::uint64_t> held_ticks_{0}, late_actions_{0};

  // Shared without the lock.
  Wakeup wakeup_;  // of the inference thread: given without the lock, never lost
  std::atomic<bool> requested_{false}, in_flight_flag_{false};
  std::atomic<Duration::rep> requested_at_{0};

  // The inference thread's.
  diffusion::GaussianNoise noise_;
  History history_;
  std::vector<std::uint64_t> fed_;  // ids of the observations in the policy's history, oldest first
  std::vector<float> held_;
  std::thread worker_;
};

}  // namespace remapdp::control
