// The tabletop task's state as a mesh scene of coloured boxes: floor, table, pad, cube and a
// two-finger gripper whose fingers open and close, for geometry::render_rgbd.
#pragma once

#include <algorithm>

#include <Eigen/Core>

#include "remapdp/geometry/scene.hpp"
#include "remapdp/sim/tabletop_task.hpp"

namespace remapdp::sim {

struct TabletopColors {
  static Eigen::Vector3d floor() { return {0.45, 0.45, 0.48}; }
  static Eigen::Vector3d table() { return {0.62, 0.47, 0.32}; }
  static Eigen::Vector3d pad() { return {0.15, 0.65, 0.25}; }
  static Eigen::Vector3d cube() { return {0.85, 0.15, 0.12}; }
  static Eigen::Vector3d gripper() { return {0.2, 0.25, 0.75}; }  // blue, unlike anything else
};

namespace detail {

// A box given by its centre and half extents.
inline void add_centered_box(geometry::Scene& scene, const Eigen::Vector3d& center, const Eigen::Vector3d& half,
                             const Eigen::Vector3d& color) {
  scene.add_box(center - half, center + half, color);
}

// Two fingers either side of the grasp point along x (a held cube keeps them apart), a palm
// above them and a wrist rising from it.
inline void add_gripper(geometry::Scene& scene, const TabletopState& state) {
  using L = TabletopLayout;
  const double gap = std::max(state.opening * L::kFingerGapOpen, state.holding ? L::kCubeSize : 0.0);
  const double finger_half_width = 0.006, finger_half_height = 0.03;
  const Eigen::Vector3d& grip = state.gripper;
  const Eigen::Vector3d finger_half(finger_half_width, 0.012, finger_half_height);
  const Eigen::Vector3d color = TabletopColors::gripper();
  for (const double side : {-1.0, 1.0}) {
    const Eigen::Vector3d center = grip + Eigen::Vector3d(side * (gap / 2 + finger_half_width), 0, 0.01);
    add_centered_box(scene, center, finger_half, color);
  }
  const double palm_z = grip.z() + 0.01 + finger_half_height + 0.008;
  add_centered_box(scene, {grip.x(), grip.y(), palm_z}, {gap / 2 + 2 * finger_half_width, 0.018, 0.008}, color);
  add_centered_box(scene, {grip.x(), grip.y(), palm_z + 0.068}, {0.012, 0.012, 0.06}, color);
}

}  // namespace detail

inline geometry::Scene tabletop_scene(const TabletopState& state) {
  using L = TabletopLayout;
  geometry::Scene scene;
  scene.add_box({-1.5, -1.5, -0.01}, {1.5, 1.5, 0}, TabletopColors::floor());
  scene.add_box({L::kTableMinX, L::kTableMinY, L::kTableTop - 0.04}, {L::kTableMaxX, L::kTableMaxY, L::kTableTop},
                TabletopColors::table());
  for (const double x : {L::kTableMinX + 0.03, L::kTableMaxX - 0.03}) {
    for (const double y : {L::kTableMinY + 0.03, L::kTableMaxY - 0.03}) {
      detail::add_centered_box(scene, {x, y, (L::kTableTop - 0.04) / 2}, {0.02, 0.02, (L::kTableTop - 0.04) / 2},
                               TabletopColors::table());
    }
  }
  const Eigen::Vector3d pad_half(L::kPadSize / 2, L::kPadSize / 2, L::kPadThickness / 2);
  detail::add_centered_box(scene, state.pad - Eigen::Vector3d(0, 0, L::kPadThickness / 2), pad_half,
                           TabletopColors::pad());
  detail::add_centered_box(scene, state.cube, Eigen::Vector3d::Constant(L::kCubeSize / 2), TabletopColors::cube());
  detail::add_gripper(scene, state);
  return scene;
}

}  // namespace remapdp::sim
