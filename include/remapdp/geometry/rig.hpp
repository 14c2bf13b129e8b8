// Rig: the virtual views, workspace and rendering settings of a checkpoint; ObservationBuilder:
// RGB-D frames -> fused, cropped, voxelised cloud -> one RenderedView per rig view.
//
//   remapdp::geometry::ObservationBuilder builder(remapdp::geometry::Rig::robotwin());
//   const auto& views = builder.build(frames);   // views[i].rgb CV_8UC3, views[i].pointmap CV_32FC3
//
// build() takes an optional ThreadPool: the views are then rendered side by side, each with its
// own z-buffer, so the result is the same for any thread count.
#pragma once

#include <cmath>
#include <cstddef>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "remapdp/core/error.hpp"
#include "remapdp/core/thread_pool.hpp"
#include "remapdp/geometry/camera.hpp"
#include "remapdp/geometry/fusion.hpp"
#include "remapdp/geometry/point_cloud.hpp"
#include "remapdp/geometry/reprojection.hpp"
#include "remapdp/geometry/rgbd_frame.hpp"
#include "remapdp/geometry/voxel_grid.hpp"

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

// Turns the frames of one control step into one RenderedView per rig view, in the rig's order.
// Owns every buffer: after the first call with frames of a given size, build() does not allocate.
class ObservationBuilder {
 public:
  explicit ObservationBuilder(Rig rig, OutOfView out_of_view = OutOfView::kClampToBorder)
      : rig_(validated(std::move(rig))),
        options_(rig_.reprojection_options(out_of_view)),
        voxel_grid_(rig_.voxel_size) {
    for (const RigView& view : rig_.views) {
      cameras_.push_back(rig_.camera(view));
      reprojectors_.emplace_back(rig_.width, rig_.height);
      views_.emplace_back();
      views_.back().name = view.name;
      views_.back().allocate(rig_.width, rig_.height);
    }
  }

  // The returned views stay valid (and are overwritten) until the next build(). `pool` (optional)
  // renders the views in parallel.
  const std::vector<RenderedView>& build(const std::vector<RgbdFrame>& frames, ThreadPool* pool = nullptr) {
    fuse_frames(frames, rig_.workspace, cloud_);
    reserve(cloud_.capacity());
    voxel_grid_.down_sample(cloud_, voxels_, cpu_features().best_isa(), pool);
    auto render = [&](std::size_t begin, std::size_t end) {
      for (std::size_t i = begin; i < end; ++i) reprojectors_[i].render(voxels_, cameras_[i], options_, views_[i]);
    };
    if (pool != nullptr) pool->parallel_for(views_.size(), render);
    else render(0, views_.size());
    return views_;
  }

  const Rig& rig() const { return rig_; }
  const std::vector<RenderedView>& views() const { return views_; }
  const PointCloud& cloud() const { return cloud_; }      // last fused, cropped cloud
  const VoxelCloud& voxels() const { return voxels_; }    // last down-sampled cloud

 private:
  // A cloud holds at most one point per camera pixel (its capacity) and one voxel per point, so a
  // frame with more points or voxels than the last does not reallocate (and fault in fresh pages).
  void reserve(std::size_t points) {
    voxel_grid_.reserve(points);
    voxels_.reserve(points);
    for (Reprojector& reprojector : reprojectors_) reprojector.reserve(points);
  }

  static Rig validated(Rig rig) {
    rig.validate("rig");
    return rig;
  }

  Rig rig_;
  ReprojectionOptions options_;
  VoxelGrid voxel_grid_;
  std::vector<Reprojector> reprojectors_;  // one per view: views render side by side
  std::vector<VirtualCamera> cameras_;
  std::vector<RenderedView> views_;
  PointCloud cloud_;
  VoxelCloud voxels_;
};

}  // namespace remapdp::geometry
