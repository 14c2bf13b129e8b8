// One recorded frame's arrays, keyed as the published obs dict keys them (xy_plane, pmp_xy_plane,
// ...), turned into the views and state Policy::observe_views takes.
#pragma once

#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "remapdp/core/error.hpp"
#include "remapdp/io/model_config.hpp"
#include "remapdp/io/npy.hpp"
#include "remapdp/policy.hpp"

namespace remapdp::cli {

// The frame's array of obs key `key`, shaped as one frame (no time axis).
using FrameArray = std::function<io::NpyArray(const std::string& key)>;

namespace detail {

// An HxWx3 array of element T as a cv::Mat of `type` (a copy the Mat owns).
template <typename T>
cv::Mat image_of(const io::NpyArray& array, int type, const Policy& policy, const std::string& key,
                 const std::string& what) {
  const std::size_t h = static_cast<std::size_t>(policy.rig().height), w = static_cast<std::size_t>(policy.rig().width);
  require(array.descr == io::npy_descr<T>() && array.shape == std::vector<std::size_t>{h, w, 3}, what, ": ", key,
          " is ", io::shape_text(array.shape), " ", array.descr, ", the model expects (", h, ", ", w, ", 3) ",
          io::npy_descr<T>());
  cv::Mat image(static_cast<int>(h), static_cast<int>(w), type);
  std::memcpy(image.data, array.bytes.data(), array.bytes.size());
  return image;
}

}  // namespace detail

// Rig view NAME is keys NAME_plane (uint8, the checkpoint's channel order) and pmp_NAME_plane (float32).
inline std::vector<ViewImages> frame_views(const Policy& policy, const FrameArray& array, const std::string& what) {
  std::vector<ViewImages> views;
  for (const geometry::RigView& view : policy.rig().views) {
    const std::string rgb = view.name + "_plane", pointmap = "pmp_" + view.name + "_plane";
    views.push_back({detail::image_of<std::uint8_t>(array(rgb), CV_8UC3, policy, rgb, what),
                     detail::image_of<float>(array(pointmap), CV_32FC3, policy, pointmap, what)});
  }
  return views;
}

// The state: the model's lowdim keys (float32 vectors), concatenated in the config's order.
inline std::vector<float> frame_state(const Policy& policy, const FrameArray& array, const std::string& what) {
  const std::vector<std::string>& keys = policy.config().lowdim_keys;
  const std::vector<std::size_t>& dims = policy.config().lowdim_dims;
  std::vector<float> state;
  for (std::size_t k = 0; k < keys.size(); ++k) {
    const io::NpyArray values = array(keys[k]);
    require(values.descr == "<f4" && values.shape == std::vector<std::size_t>{dims[k]}, what, ": ", keys[k], " is ",
            io::shape_text(values.shape), " ", values.descr, ", the model expects (", dims[k], ",) <f4");
    const float* v = values.data<float>(keys[k]);
    state.insert(state.end(), v, v + dims[k]);
  }
  return state;
}

}  // namespace remapdp::cli
