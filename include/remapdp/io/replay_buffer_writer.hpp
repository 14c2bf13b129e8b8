// ReplayBufferWriter: a training set in diffusion_policy's ReplayBuffer layout (docs/datasets.md),
// as the published ManiSkillDataset reads it, written step by step as raw zarr v2 arrays:
// data/state, data/action, data/NAME_plane (uint8 RGB), data/pmp_NAME_plane (float32 world xyz)
// per rig view, and meta/episode_ends.
//
//   io::ReplayBufferWriter out("train.zarr", 4, 4, rig);
//   out.append_step(state, action, builder.build(frames));   // each step of an episode
//   out.end_episode();                                       // after each episode
//   out.close();
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "remapdp/core/error.hpp"
#include "remapdp/geometry/reprojection.hpp"
#include "remapdp/geometry/rig.hpp"
#include "remapdp/io/zarr_writer.hpp"

namespace remapdp::io {

class ReplayBufferWriter {
 public:
  // Chunks hold chunk_rows steps, across episode boundaries as ReplayBuffer's own chunks do.
  ReplayBufferWriter(const std::string& directory, std::size_t state_dim, std::size_t action_dim,
                     const geometry::Rig& rig, std::size_t chunk_rows = 100)
      : directory_(directory),
        state_(begin_group(directory) + "/data/state", {state_dim}, chunk_rows),
        action_(directory + "/data/action", {action_dim}, chunk_rows) {
    const std::vector<std::size_t> plane{std::size_t(rig.height), std::size_t(rig.width), 3};
    for (const geometry::RigView& view : rig.views) {
      names_.push_back(view.name);
      rgb_.emplace_back(directory + "/data/" + view.name + "_plane", plane, chunk_rows);
      pointmap_.emplace_back(directory + "/data/pmp_" + view.name + "_plane", plane, chunk_rows);
    }
  }

  // One step: the state and the action taken from it, and the step's views in the rig's order.
  void append_step(const std::vector<float>& state, const std::vector<float>& action,
                   const std::vector<geometry::RenderedView>& views) {
    require(state.size() == state_.row_size(), directory_, ": state has ", state.size(), " values, expected ",
            state_.row_size());
    require(action.size() == action_.row_size(), directory_, ": action has ", action.size(), " values, expected ",
            action_.row_size());
    require(views.size() == names_.size(), directory_, ": ", views.size(), " views, the rig has ", names_.size());
    for (std::size_t i = 0; i < views.size(); ++i) {
      const geometry::RenderedView& view = views[i];
      require(view.name == names_[i], directory_, ": view ", i, " is '", view.name, "', the rig's is '", names_[i],
              "'");
      require(view.rgb.isContinuous() && view.rgb.total() * 3 == rgb_[i].row_size() &&
                  view.pointmap.isContinuous() && view.pointmap.total() * 3 == pointmap_[i].row_size(),
              directory_, ": view '", view.name, "' is not a continuous image of the rig's size");
      rgb_[i].append(view.rgb.ptr<std::uint8_t>(), 1);
      pointmap_[i].append(view.pointmap.ptr<float>(), 1);
    }
    state_.append(state);
    action_.append(action);
  }

  // Ends the current episode at the steps appended so far.
  void end_episode() {
    require(episode_ends_.empty() ? state_.rows() > 0 : std::size_t(episode_ends_.back()) < state_.rows(),
            directory_, ": an episode has no steps");
    episode_ends_.push_back(std::int64_t(state_.rows()));
  }

  // Writes the last chunks, every .zarray and meta/episode_ends.
  void close() {
    require(!episode_ends_.empty() && std::size_t(episode_ends_.back()) == state_.rows(), directory_,
            ": steps after the last end_episode()");
    state_.close();
    action_.close();
    for (auto& array : rgb_) array.close();
    for (auto& array : pointmap_) array.close();
    write_zarr_group(directory_ + "/meta");
    ZarrArrayWriter<std::int64_t> ends(directory_ + "/meta/episode_ends", {}, episode_ends_.size());
    ends.append(episode_ends_);
    ends.close();
  }

  std::size_t steps() const { return state_.rows(); }
  std::size_t episodes() const { return episode_ends_.size(); }

 private:
  static const std::string& begin_group(const std::string& directory) {
    write_zarr_group(directory);
    write_zarr_group(directory + "/data");
    return directory;
  }

  std::string directory_;
  ZarrArrayWriter<float> state_, action_;
  std::vector<std::string> names_;
  std::vector<ZarrArrayWriter<std::uint8_t>> rgb_;  // one per rig view
  std::vector<ZarrArrayWriter<float>> pointmap_;
  std::vector<std::int64_t> episode_ends_;
};

}  // namespace remapdp::io
