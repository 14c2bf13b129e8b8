// ScriptedExpert: the demonstrator of the tabletop task. It reads the task's full state (cube and
// pad positions included) and goes through fixed phases: approach above the cube, descend, close,
// lift, carry over the pad, lower, open, retreat. Each action's target is at most kMaxStep from the
// grasp point, so the recorded actions never ask for more than the robot does.
//
//   sim::ScriptedExpert expert;
//   while (!expert.finished()) task.step(expert.act(task.state()));
#pragma once

#include <Eigen/Core>

#include "remapdp/sim/tabletop_task.hpp"

namespace remapdp::sim {

class ScriptedExpert {
 public:
  enum class Phase { kApproach, kDescend, kClose, kLift, kCarry, kLower, kOpen, kRetreat, kFinished };

  static constexpr double kHoverHeight = 0.10;    // above the cube or pad while moving sideways
  static constexpr double kRetreatHeight = 0.20;  // above the pad once the cube is on it

  // The next action for `state`; phases whose goal `state` already meets are passed first.
  TabletopAction act(const TabletopState& state) {
    while (phase_ != Phase::kFinished && reached(state)) phase_ = Phase(int(phase_) + 1);
    const TabletopAction goal = phase_ == Phase::kFinished ? TabletopAction{state.gripper, 1.0} : goal_of(state);
    return {state.gripper + TabletopTask::limit_step(goal.target - state.gripper), goal.gripper};
  }

  bool finished() const { return phase_ == Phase::kFinished; }
  Phase phase() const { return phase_; }

 private:
  // Where the current phase takes the grasp point, and the gripper command it holds meanwhile.
  TabletopAction goal_of(const TabletopState& state) const {
    using L = TabletopLayout;
    const Eigen::Vector3d up(0, 0, kHoverHeight);
    const Eigen::Vector3d on_pad = state.pad + Eigen::Vector3d(0, 0, L::kCubeSize / 2);  // held cube's centre
    const double lifted_z = L::kTableTop + L::kCubeSize / 2 + kHoverHeight;
    switch (phase_) {
      case Phase::kApproach: return {state.cube + up, 1.0};
      case Phase::kDescend: return {state.cube, 1.0};
      case Phase::kClose: return {state.gripper, 0.0};
      case Phase::kLift: return {{state.gripper.x(), state.gripper.y(), lifted_z - state.cube_from_gripper.z()}, 0.0};
      case Phase::kCarry: return {on_pad + up - state.cube_from_gripper, 0.0};
      case Phase::kLower: return {on_pad - state.cube_from_gripper, 0.0};
      case Phase::kOpen: return {state.gripper, 1.0};
      default: return {state.pad + Eigen::Vector3d(0, 0, kRetreatHeight), 1.0};  // kRetreat
    }
  }

  // Whether `state` meets the current phase's goal: the grasp point there, the opening as commanded.
  bool reached(const TabletopState& state) const {
    const TabletopAction goal = goal_of(state);
    return (goal.target - state.gripper).norm() < 1e-9 && state.opening == goal.gripper;
  }

  Phase phase_ = Phase::kApproach;
};

}  // namespace remapdp::sim
