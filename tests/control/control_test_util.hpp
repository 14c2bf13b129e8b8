// Shared by the controller tests: the small policy goldens' model and camera frames, and a loop in
// simulated time that pushes one observation per control period, asks for its action and settles.
#pragma once

#include <gtest/gtest.h>

#include <chrono>
#include <cstddef>
#include <vector>

#include "../support/test_support.hpp"
#include "remapdp/control/controller.hpp"
#include "remapdp/io/episode.hpp"
#include "remapdp/policy.hpp"

namespace remapdp::test {

inline std::string control_model() { return test_data("policy/small/model.rmap"); }

// The small goldens' recorded frames: camera frame k of a run is frame k % frames().
class RecordedFrames {
 public:
  RecordedFrames() : episode_(io::load_episode(test_data("policy/small/episode.json"))) {
    for (std::size_t f = 0; f < episode_.frames.size(); ++f) frames_.push_back(io::load_frame(episode_, f));
  }
  const io::LoadedFrame& at(std::size_t k) const { return frames_[k % frames_.size()]; }

 private:
  io::Episode episode_;
  std::vector<io::LoadedFrame> frames_;
};

// What action_at returned at one tick.
struct Tick {
  control::ScheduledAction action;
  std::vector<float> values;
};

// Ticks [from, to) of a loop at the controller's period: at tick k, time k * period, the frame k is
// pushed, its action asked for, and the inference it may start is waited for.
inline std::vector<Tick> run_ticks(control::Controller& controller, control::SimulatedClock& clock,
                                   const RecordedFrames& frames, int from, int to, int action_dim) {
  std::vector<Tick> ticks;
  for (int k = from; k < to; ++k) {
    const control::Timestamp t = controller.period() * k;
    clock.set(t);
    const io::LoadedFrame& frame = frames.at(std::size_t(k));
    controller.push(t, frame.cameras, frame.state.data(), frame.state.size());
    Tick tick;
    tick.values.resize(std::size_t(action_dim));
    tick.action = controller.action_at(t, tick.values.data());
    controller.settle();
    ticks.push_back(tick);
  }
  return ticks;
}

}  // namespace remapdp::test
