// WorkspaceBounds: the box of the world a policy sees; points outside it are cropped at fusion.
#pragma once

#include <limits>

#include <Eigen/Core>

namespace remapdp::geometry {

// An axis-aligned box of the world, bounds inclusive. The published projection widens the float32
// points to double before it compares them with the bounds.
struct WorkspaceBounds {
  Eigen::Vector3d min = Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());
  Eigen::Vector3d max = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());

  static WorkspaceBounds everywhere() { return {}; }
  // The published RoboTwin workspace: x in [-0.6, 0.6], y in [-0.5, 0.38], z in [0.6, 1.5] metres.
  static WorkspaceBounds robotwin() { return {{-0.6, -0.5, 0.6}, {0.6, 0.38, 1.5}}; }

  bool contains(float x, float y, float z) const {
    return double(x) >= min.x() && double(x) <= max.x() && double(y) >= min.y() && double(y) <= max.y() &&
           double(z) >= min.z() && double(z) <= max.z();
  }
};

}  // namespace remapdp::geometry
