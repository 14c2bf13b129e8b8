// ObservationBuilder: the RGB-D frames of one control step -> fused, cropped, voxelised cloud ->
// one RenderedView per rig view.
//
//   remapdp::geometry::ObservationBuilder builder(remapdp::geometry::Rig::robotwin());
//   const auto& views = builder.build(frames);   // views[i].rgb CV_8UC3, views[i].pointmap CV_32FC3
//
// build() takes an optional ThreadPool: the views are then rendered side by side, each with its
// own z-buffer, so the result is the same for any thread count.
#pragma once

#include <cstddef>
#include <utility>
#include <vector>

#include "remapdp/core/isa.hpp"
#include "remapdp/core/thread_pool.hpp"
#include "remapdp/geometry/camera.hpp"
#include "remapdp/geometry/fusion.hpp"
#include "remapdp/geometry/point_cloud.hpp"
#include "remapdp/geometry/reprojection.hpp"
#include "remapdp/geometry/rgbd_frame.hpp"
#include "remapdp/geometry/rig.hpp"
#include "remapdp/geometry/undistortion_map.hpp"
#include "remapdp/geometry/voxel_grid.hpp"

namespace remapdp::geometry {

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
    fuse_frames(frames, rig_.workspace, cloud_, undistortion_maps_);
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
  UndistortionMaps undistortion_maps_;  // of the distorted cameras among the frames
  PointCloud cloud_;
  VoxelCloud voxels_;
};

}  // namespace remapdp::geometry
