// TabletopTask: pick a cube up and put it on a target pad, as kinematics and rules without
// rendering (docs/simulator.md). World frame as RoboTwin's: metres, z up, the table top at z = 0.74.
//
//   sim::TabletopTask task;
//   task.reset(seed);                                   // cube, pad and gripper placed for the seed
//   task.step(sim::TabletopAction{{x, y, z}, 1.0});     // one 10 Hz control step towards the target
//   bool placed = task.success();
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "remapdp/core/error.hpp"
#include "remapdp/sim/seeded_random.hpp"

namespace remapdp::sim {

// The task's fixed geometry and rules, metres unless named otherwise.
struct TabletopLayout {
  static constexpr double kTableTop = 0.74;  // z of the table's surface
  static constexpr double kTableMinX = -0.55, kTableMaxX = 0.55, kTableMinY = -0.35, kTableMaxY = 0.30;
  static constexpr double kCubeSize = 0.04;      // edge
  static constexpr double kPadSize = 0.12;       // edge of the square pad
  static constexpr double kPadThickness = 0.02;  // raised, so that PointMaps show it
  // Cube and pad centres are drawn in this rectangle, at least kMinSeparation apart.
  static constexpr double kPlaceMinX = -0.25, kPlaceMaxX = 0.25, kPlaceMinY = -0.2, kPlaceMaxY = 0.15;
  static constexpr double kMinSeparation = 0.16;
  // The gripper starts open at kHome, shifted by up to kHomeJitter along x and y.
  static constexpr double kHomeX = 0.0, kHomeY = -0.15, kHomeZ = 0.95, kHomeJitter = 0.05;
  // Targets are clamped to this box (the grasp point's reach).
  static constexpr double kReachMinX = -0.45, kReachMaxX = 0.45, kReachMinY = -0.3, kReachMaxY = 0.25;
  static constexpr double kReachMinZ = kTableTop + 0.01, kReachMaxZ = 1.1;
  static constexpr double kControlRateHz = 10;
  static constexpr double kMaxStep = 0.03;         // grasp point travel per step (0.3 m/s)
  static constexpr double kMaxOpeningStep = 0.5;   // opening change per step: closing takes two steps
  static constexpr double kFingerGapOpen = 0.08;   // gap between the fingers at opening 1
  // Closing attaches the cube when its centre is this close to the grasp point, per axis.
  static constexpr double kGraspReachXY = 0.02, kGraspReachZ = 0.015;
  static constexpr double kSuccessTolerance = 0.03;  // cube centre to pad centre, horizontally
  static constexpr int kMaxSteps = 150;             // an episode's length at most (15 s)
};

// A command: where the grasp point should go and how open the gripper should be (1 open, 0 closed).
// As a policy's action vector: [target x, y, z, gripper].
struct TabletopAction {
  Eigen::Vector3d target = Eigen::Vector3d::Zero();
  double gripper = 1;

  static constexpr int kSize = 4;
  static TabletopAction from_vector(const float* values, std::size_t size) {
    require(size == kSize, "tabletop action: expected ", kSize, " values [x, y, z, gripper], got ", size);
    for (std::size_t i = 0; i < size; ++i) {
      require(std::isfinite(values[i]), "tabletop action: value ", i, " is not finite");
    }
    return {{values[0], values[1], values[2]}, values[3]};
  }
  std::array<float, kSize> to_vector() const {
    return {float(target.x()), float(target.y()), float(target.z()), float(gripper)};
  }
};

struct TabletopState {
  Eigen::Vector3d gripper = Eigen::Vector3d::Zero();  // grasp point, between the fingertips
  double opening = 1;                                 // 1 open, 0 closed
  Eigen::Vector3d cube = Eigen::Vector3d::Zero();     // cube centre
  Eigen::Vector3d pad = Eigen::Vector3d::Zero();      // centre of the pad's top face
  bool holding = false;
  Eigen::Vector3d cube_from_gripper = Eigen::Vector3d::Zero();  // cube centre - grasp point while held
  int steps = 0;

  static constexpr int kRobotStateSize = 4;
  // The robot's state as a policy sees it: [grasp point x, y, z, opening].
  std::array<float, kRobotStateSize> robot_state() const {
    return {float(gripper.x()), float(gripper.y()), float(gripper.z()), float(opening)};
  }
  bool closed() const { return opening < 0.5; }
};

class TabletopTask {
 public:
  using L = TabletopLayout;

  explicit TabletopTask(std::uint64_t seed = 0) { reset(seed); }

  // Places the cube, the pad and the gripper for `seed` (docs/simulator.md gives the draws).
  void reset(std::uint64_t seed) {
    SeededRandom random(seed);
    TabletopState state;
    state.cube = {random.uniform(L::kPlaceMinX, L::kPlaceMaxX), random.uniform(L::kPlaceMinY, L::kPlaceMaxY),
                  L::kTableTop + L::kCubeSize / 2};
    do {
      state.pad = {random.uniform(L::kPlaceMinX, L::kPlaceMaxX), random.uniform(L::kPlaceMinY, L::kPlaceMaxY),
                   L::kTableTop + L::kPadThickness};
    } while (std::hypot(state.pad.x() - state.cube.x(), state.pad.y() - state.cube.y()) < L::kMinSeparation);
    state.gripper = {L::kHomeX + random.uniform(-L::kHomeJitter, L::kHomeJitter),
                     L::kHomeY + random.uniform(-L::kHomeJitter, L::kHomeJitter), L::kHomeZ};
    state_ = state;
  }

  // Starts from a given state instead (a replayed or hand-made layout); a held cube follows the
  // gripper from where it is.
  void reset(const TabletopState& state) {
    require(state.gripper.allFinite() && state.cube.allFinite() && state.pad.allFinite() &&
                state.cube_from_gripper.allFinite() && std::isfinite(state.opening),
            "tabletop state: positions and opening must be finite");
    require(state.opening >= 0 && state.opening <= 1, "tabletop state: opening must be in [0, 1], got ",
            state.opening);
    state_ = state;
  }

  // One control step: the grasp point moves towards the (clamped) target by at most kMaxStep, the
  // opening towards the command by at most kMaxOpeningStep; then the grasp and drop rule applies.
  void step(const TabletopAction& action) {
    require(action.target.allFinite() && std::isfinite(action.gripper), "tabletop action: values must be finite");
    TabletopState& s = state_;
    s.gripper += limit_step(clamp_to_reach(action.target) - s.gripper);
    const bool was_closed = s.closed();
    const double command = std::clamp(action.gripper, 0.0, 1.0);
    s.opening += std::clamp(command - s.opening, -L::kMaxOpeningStep, L::kMaxOpeningStep);
    if (!was_closed && s.closed() && !s.holding && cube_in_reach()) {
      s.holding = true;
      s.cube_from_gripper = s.cube - s.gripper;
    } else if (was_closed && !s.closed() && s.holding) {
      s.holding = false;
      s.cube.z() = support_height(s.cube.x(), s.cube.y()) + L::kCubeSize / 2;
    }
    if (s.holding) s.cube = s.gripper + s.cube_from_gripper;
    ++s.steps;
  }
  void step(const std::vector<float>& action) { step(TabletopAction::from_vector(action.data(), action.size())); }

  // The cube rests on the pad (released, its centre within kSuccessTolerance of the pad's centre
  // horizontally, its bottom on the pad's top).
  bool success() const {
    const TabletopState& s = state_;
    const bool on_pad_surface = std::abs(s.cube.z() - (s.pad.z() + L::kCubeSize / 2)) < 1e-9;
    return !s.holding && on_pad_surface &&
           std::hypot(s.cube.x() - s.pad.x(), s.cube.y() - s.pad.y()) <= L::kSuccessTolerance;
  }
  bool done() const { return state_.steps >= L::kMaxSteps; }

  const TabletopState& state() const { return state_; }

  // `delta` shortened to at most kMaxStep long, direction kept.
  static Eigen::Vector3d limit_step(const Eigen::Vector3d& delta) {
    const double length = delta.norm();
    return length <= L::kMaxStep ? delta : Eigen::Vector3d(delta * (L::kMaxStep / length));
  }
  static Eigen::Vector3d clamp_to_reach(const Eigen::Vector3d& target) {
    return {std::clamp(target.x(), L::kReachMinX, L::kReachMaxX), std::clamp(target.y(), L::kReachMinY, L::kReachMaxY),
            std::clamp(target.z(), L::kReachMinZ, L::kReachMaxZ)};
  }

 private:
  bool cube_in_reach() const {
    const Eigen::Vector3d d = state_.cube - state_.gripper;
    return std::abs(d.x()) <= L::kGraspReachXY && std::abs(d.y()) <= L::kGraspReachXY &&
           std::abs(d.z()) <= L::kGraspReachZ;
  }

  // What a released cube lands on at (x, y): the pad's top, the table's, or the floor (z = 0).
  double support_height(double x, double y) const {
    const TabletopState& s = state_;
    if (std::abs(x - s.pad.x()) <= L::kPadSize / 2 && std::abs(y - s.pad.y()) <= L::kPadSize / 2) return s.pad.z();
    const bool over_table = x >= L::kTableMinX && x <= L::kTableMaxX && y >= L::kTableMinY && y <= L::kTableMaxY;
    return over_table ? L::kTableTop : 0.0;
  }

  TabletopState state_;
};

}  // namespace remapdp::sim
