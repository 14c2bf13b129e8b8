// TabletopEnv: the tabletop task as a policy meets it, an observation (the three cameras'
// RgbdFrames and the robot state) after each reset and step.
//
//   sim::TabletopEnv env;
//   const sim::TabletopObservation* obs = &env.reset(seed);
//   while (!env.done()) obs = &env.step(policy(obs->frames, obs->state));   // [x, y, z, gripper]
//   bool placed = env.success();
#pragma once

#include <cstdint>
#include <vector>

#include "remapdp/geometry/rgbd_frame.hpp"
#include "remapdp/sim/tabletop_cameras.hpp"
#include "remapdp/sim/tabletop_scene.hpp"
#include "remapdp/sim/tabletop_task.hpp"

namespace remapdp::sim {

struct TabletopObservation {
  std::vector<geometry::RgbdFrame> frames;  // head, front, side; over the env's buffers
  std::vector<float> state;                 // [grasp point x, y, z, opening]
};

class TabletopEnv {
 public:
  // The observations returned stay valid, and are overwritten, until the next reset or step.
  const TabletopObservation& reset(std::uint64_t seed) {
    task_.reset(seed);
    return observe();
  }
  const TabletopObservation& step(const TabletopAction& action) {
    task_.step(action);
    return observe();
  }
  const TabletopObservation& step(const std::vector<float>& action) {
    return step(TabletopAction::from_vector(action.data(), action.size()));
  }

  bool done() const { return task_.done(); }
  bool success() const { return task_.success(); }
  const TabletopTask& task() const { return task_; }
  const TabletopCameras& cameras() const { return cameras_; }

 private:
  const TabletopObservation& observe() {
    observation_.frames = cameras_.render(tabletop_scene(task_.state()));
    const auto state = task_.state().robot_state();
    observation_.state.assign(state.begin(), state.end());
    return observation_;
  }

  TabletopTask task_;
  TabletopCameras cameras_;
  TabletopObservation observation_;
};

}  // namespace remapdp::sim
