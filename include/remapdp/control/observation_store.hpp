// ObservationStore: the controller's copies of the observations its caller pushes, and the pick of
// an inference's history from them.
//
// A push copies the frames (camera images or views) and the state into a slot the store owns, so
// the caller's buffers are free as soon as push returns; slots are reused, and their images are
// reallocated only when a size changes. An inference's history is n_obs_steps observations one
// control period apart, ending at the newest one stamped by the inference's start: each slot takes
// the observation nearest its time, so at an episode's start the first observation fills the older
// slots, as the published deployment wrapper pads its history. The store keeps `capacity`
// observations, which must span (n_obs_steps - 1) control periods at the rate they are pushed.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <mutex>
#include <vector>

#include <opencv2/core.hpp>

#include "remapdp/control/clock.hpp"
#include "remapdp/core/error.hpp"
#include "remapdp/geometry/rgbd_frame.hpp"
#include "remapdp/policy.hpp"

namespace remapdp::control {

// One pushed observation, in buffers the store owns.
struct StoredObservation {
  std::uint64_t id = 0;  // in push order from 1; 0: never used
  Timestamp stamp{};
  bool from_views = false;
  std::vector<cv::Mat> colors, depths;
  std::vector<geometry::RgbdFrame> cameras;  // views over colors and depths
  std::vector<ViewImages> views;
  std::vector<float> state;
  int pins = 0;  // histories reading it
};

// The observations of one inference, oldest first; they stay pinned until released.
struct History {
  std::vector<StoredObservation*> observations;
  Timestamp newest_stamp() const { return observations.back()->stamp; }
};

class ObservationStore {
 public:
  ObservationStore(int capacity, int n_obs_steps, Duration period)
      : slots_(std::size_t(capacity)), n_obs_steps_(n_obs_steps), period_(period) {
    require(n_obs_steps >= 1, "observation store: n_obs_steps must be at least 1");
    require(capacity > n_obs_steps, "observation store: capacity ", capacity,
            " must exceed n_obs_steps (", n_obs_steps, "), so that a push never waits for an inference");
  }

  void push_cameras(Timestamp stamp, const std::vector<geometry::RgbdFrame>& cameras, const float* state,
                    std::size_t state_size) {
    for (const geometry::RgbdFrame& camera : cameras) camera.validate();
    std::lock_guard<std::mutex> lock(mutex_);
    StoredObservation& slot = claim(stamp, state, state_size);
    slot.from_views = false;
    slot.colors.resize(cameras.size());
    slot.depths.resize(cameras.size());
    slot.cameras.resize(cameras.size());
    for (std::size_t c = 0; c < cameras.size(); ++c) copy_camera(cameras[c], slot, c);
  }

  void push_views(Timestamp stamp, const std::vector<ViewImages>& views, const float* state, std::size_t state_size) {
    std::lock_guard<std::mutex> lock(mutex_);
    StoredObservation& slot = claim(stamp, state, state_size);
    slot.from_views = true;
    slot.views.resize(views.size());
    for (std::size_t v = 0; v < views.size(); ++v) {
      views[v].rgb.copyTo(slot.views[v].rgb);
      views[v].pointmap.copyTo(slot.views[v].pointmap);
    }
  }

  // Whether an observation stamped at or before `t` and after `after` exists.
  bool has_observation(Timestamp t, Timestamp after) {
    std::lock_guard<std::mutex> lock(mutex_);
    return newest_at(t, after) != nullptr;
  }

  // The history of an inference starting at `t` whose newest observation is stamped after `after`,
  // pinned; false (and nothing pinned) when there is no such observation.
  bool pick(Timestamp t, Timestamp after, History& history) {
    std::lock_guard<std::mutex> lock(mutex_);
    StoredObservation* newest = newest_at(t, after);
    if (newest == nullptr) return false;
    history.observations.resize(std::size_t(n_obs_steps_));
    for (int k = 0; k < n_obs_steps_; ++k) {
      StoredObservation* picked = nearest_to(newest->stamp - period_ * (n_obs_steps_ - 1 - k), newest->stamp);
      ++picked->pins;
      history.observations[std::size_t(k)] = picked;
    }
    return true;
  }

  void release(History& history) {
    std::lock_guard<std::mutex> lock(mutex_);
    for (StoredObservation* observation : history.observations) --observation->pins;
    history.observations.clear();
  }

  // Forgets every observation pushed so far (a new episode); a history still reading one keeps it
  // until released.
  void clear() {
    std::lock_guard<std::mutex> lock(mutex_);
    forgotten_up_to_ = pushed_;
  }

 private:
  // The slot for a new observation: an empty one, else the oldest one no history reads.
  StoredObservation& claim(Timestamp stamp, const float* state, std::size_t state_size) {
    StoredObservation* chosen = nullptr;
    for (StoredObservation& slot : slots_) {
      if (slot.pins > 0) continue;
      if (chosen == nullptr || !current(slot) || (current(*chosen) && slot.stamp < chosen->stamp)) chosen = &slot;
      if (!current(*chosen)) break;
    }
    require(chosen != nullptr, "observation store: every slot is read by an inference");
    chosen->id = ++pushed_;
    chosen->stamp = stamp;
    chosen->state.assign(state, state + state_size);
    return *chosen;
  }

  static void copy_camera(const geometry::RgbdFrame& from, StoredObservation& slot, std::size_t c) {
    const int width = from.intrinsics.width, height = from.intrinsics.height;
    const bool float_depth = from.depth.format == geometry::DepthView::Format::kFloat32;
    cv::Mat& color = slot.colors[c];
    cv::Mat& depth = slot.depths[c];
    color.create(height, width, CV_8UC3);
    depth.create(height, width, float_depth ? CV_32FC1 : CV_16UC1);
    const std::size_t color_row = std::size_t(width) * 3, depth_row = std::size_t(width) * depth.elemSize();
    const auto* color_data = from.color.data;
    const auto* depth_data = static_cast<const std::uint8_t*>(from.depth.data);
    for (int r = 0; r < height; ++r) {
      std::memcpy(color.ptr(r), color_data + std::size_t(r) * from.color.row_stride, color_row);
      std::memcpy(depth.ptr(r), depth_data + std::size_t(r) * from.depth.row_stride, depth_row);
    }
    geometry::RgbdFrame& copy = slot.cameras[c];
    copy = from;
    copy.color.data = color.ptr<std::uint8_t>();
    copy.color.row_stride = color.step[0];
    copy.depth.data = depth.data;
    copy.depth.row_stride = depth.step[0];
  }

  // Whether a slot holds an observation of this episode.
  bool current(const StoredObservation& slot) const { return slot.id > forgotten_up_to_; }

  StoredObservation* newest_at(Timestamp t, Timestamp after) {
    StoredObservation* newest = nullptr;
    for (StoredObservation& slot : slots_) {
      if (!current(slot) || slot.stamp > t || slot.stamp <= after) continue;
      if (newest == nullptr || slot.stamp > newest->stamp) newest = &slot;
    }
    return newest;
  }

  // The observation stamped nearest `target` among those up to `latest` (ties: the older one).
  StoredObservation* nearest_to(Timestamp target, Timestamp latest) {
    StoredObservation* nearest = nullptr;
    auto distance = [&](const StoredObservation& s) { return s.stamp > target ? s.stamp - target : target - s.stamp; };
    for (StoredObservation& slot : slots_) {
      if (!current(slot) || slot.stamp > latest) continue;
      if (nearest == nullptr || distance(slot) < distance(*nearest) ||
          (distance(slot) == distance(*nearest) && slot.stamp < nearest->stamp)) {
        nearest = &slot;
      }
    }
    return nearest;
  }

  mutable std::mutex mutex_;
  std::vector<StoredObservation> slots_;
  int n_obs_steps_;
  Duration period_;
  std::uint64_t pushed_ = 0;
  std::uint64_t forgotten_up_to_ = 0;  // ids up to this one belong to an earlier episode
};

}  // namespace remapdp::control
