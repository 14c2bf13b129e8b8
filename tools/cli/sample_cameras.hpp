// The RGB-D cameras our sample episodes and the demo film the tabletop scene with.
#pragma once

#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

#include "remapdp/geometry/camera.hpp"

namespace remapdp::cli {

// 320x240 with a RealSense-like 69-degree horizontal field of view.
inline geometry::PinholeIntrinsics sample_intrinsics() {
  const int width = 320, height = 240;
  const double focal = 0.5 * width / std::tan(69.0 / 2 * geometry::kPi / 180);
  return {focal, focal, (width - 1) / 2.0, (height - 1) / 2.0, width, height};
}

// Four cameras around the RoboTwin table at step t: two fixed, two "wrist" cameras that move with t.
inline std::vector<std::pair<std::string, Eigen::Isometry3d>> sample_camera_poses(int t) {
  const double s = 0.04 * t;
  const Eigen::Vector3d up(0, 0, 1);
  return {{"head", geometry::look_at_pose({0.0, -0.65, 1.35}, {0.0, 0.0, 0.74}, up)},
          {"front", geometry::look_at_pose({0.05, 0.75, 1.15}, {0.0, -0.05, 0.76}, up)},
          {"left_wrist", geometry::look_at_pose({-0.45 + s, -0.25, 1.10 - s}, {-0.2, -0.02, 0.76}, up)},
          {"right_wrist", geometry::look_at_pose({0.45 - s, -0.2, 1.05}, {0.15 - s, 0.05, 0.78}, up)}};
}

// A 28-value robot state (arms, grippers, end poses) that moves smoothly with t.
inline std::vector<float> sample_state(int t) {
  std::vector<float> state;
  for (int i = 0; i < 28; ++i) state.push_back(float(0.1 * std::sin(0.3 * t + i)));
  return state;
}

}  // namespace remapdp::cli
