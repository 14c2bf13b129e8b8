// Rig: the virtual views, workspace and rendering settings of a checkpoint (the observation
// pipeline that renders them is geometry/observation_builder.hpp).
#pragma once

#include <cmath>
#include <set>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "remapdp/core/error.hpp"
#include "remapdp/geometry/camera.hpp"
#include "remapdp/geometry/reprojection_options.hpp"
#include "remapdp/geometry/rgbd_frame.hpp"
#include "remapdp/geometry/workspace_bounds.hpp"

namespace remapdp::geometry {

struct RigView {
  std::string name;  // feeds the network keys NAME_plane and pmp_NAME_plane
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  Eigen::Vector3d lookat = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d up = Eigen::Vector3d::UnitY();
};

struct Rig {
  std::vector<RigView> views;
  WorkspaceBounds workspace;
  double voxel_size = 0.005;  // metres
  double fov_deg = 37;        // vertical field of view
  int width = 224, height = 224;
  int point_size = 2;
  ChannelOrder channel_order = ChannelOrder::kRgb;  // of the rendered rgb images

  // The published RoboTwin 2.0 deployment rig (published-semantics.md §1), BGR.
  static Rig robotwin() {
    Rig rig;
    rig.views = {{"xy", {-0.032, -0.6, 1.55}, {-0.032, 0.15, 0.55}, {0, 0.8, 0.6}},
                 {"xz", {-0.05, -0.9, 0.9}, {-0.05, 0, 0.9}, {0, 0, 1}},
                 {"yz", {1.0, 0, 0.9}, {-0.05, 0, 0.9}, {0, 0, 1}}};
    rig.workspace = WorkspaceBounds::robotwin();
    rig.channel_order = ChannelOrder::kBgr;
    return rig;
  }

  VirtualCamera camera(const RigView& view) const {
    return VirtualCamera::look_at(view.position, view.lookat, view.up, fov_deg, width, height);
  }
  ReprojectionOptions reprojection_options(OutOfView out_of_view = OutOfView::kClampToBorder) const {
    return ReprojectionOptions{point_size, channel_order, out_of_view};
  }

  // Throws unless every setting is usable; `what` names the rig (e.g. its file) in the message.
  void validate(const std::string& what) const {
    require(!views.empty(), what, ": rig has no views");
    std::set<std::string> names;
    for (const RigView& view : views) {
      require(!view.name.empty(), what, ": a view has an empty name");
      require(names.insert(view.name).second, what, ": view name '", view.name, "' appears twice");
      camera(view);  // throws on degenerate geometry
    }
    for (int axis = 0; axis < 3; ++axis) {
      require(!std::isnan(workspace.min(axis)) && !std::isnan(workspace.max(axis)) &&
                  workspace.min(axis) <= workspace.max(axis),
              what, ": workspace_bounds axis ", axis, " must be [min, max] with min <= max");
    }
    require(std::isfinite(voxel_size) && voxel_size > 0, what, ": voxel_size must be positive, got ", voxel_size);
    require(point_size >= 0, what, ": point_size must be >= 0, got ", point_size);
  }
};

}  // namespace remapdp::geometry
