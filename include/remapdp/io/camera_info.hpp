// The real-camera JSON (docs/rig-and-episode.md): a ROS 2 sensor_msgs/CameraInfo as JSON, the fields
// `ros2 topic echo --once /camera/color/camera_info` prints, converted from YAML:
//
//   {"header": {"stamp": {...}, "frame_id": "camera_color_optical_frame"}, "height": 480, "width": 640,
//    "distortion_model": "plumb_bob", "d": [k1, k2, p1, p2, k3], "k": [fx, 0, cx, 0, fy, cy, 0, 0, 1],
//    "r": [9 numbers], "p": [12 numbers], "binning_x": 0, "binning_y": 0, "roi": {...}}
//
// Required: width, height, distortion_model, d, k. The rectification fields r and p describe another
// image than the raw one the SDK back-projects, so they are read for their shape only.
#pragma once

#include <array>
#include <cstddef>
#include <string>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "remapdp/core/error.hpp"
#include "remapdp/geometry/camera.hpp"
#include "remapdp/geometry/lens_distortion.hpp"
#include "remapdp/io/rig_json.hpp"

namespace remapdp::io {

// What the SDK takes from a CameraInfo: the raw image's intrinsics and lens.
struct CameraInfo {
  geometry::PinholeIntrinsics intrinsics;
  geometry::LensDistortion distortion;
  std::string frame_id;  // header.frame_id, e.g. "camera_color_optical_frame"; empty when absent
};

namespace detail {

// Throws unless K has positive focal lengths and the last row [0, 0, 1] (skew is not used).
inline void require_camera_matrix(const Eigen::Matrix3d& K, const std::string& what) {
  require(K(0, 0) > 0 && K(1, 1) > 0 && K(2, 0) == 0 && K(2, 1) == 0 && K(2, 2) == 1, what,
          ": expected [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] with fx, fy > 0");
}

// The lens of `distortion_model` (null when absent: plumb_bob) and D (null when absent: none).
inline geometry::LensDistortion json_lens(const nlohmann::json* model, const nlohmann::json* d,
                                          const std::string& what_model, const std::string& what_d) {
  if (model != nullptr) {
    require(model->is_string(), what_model, ": expected a string, got ", model->dump());
    require(*model == geometry::kPlumbBobModel, what_model, ": unsupported distortion model ", model->dump(),
            "; only \"", geometry::kPlumbBobModel, "\" (OpenCV's [k1, k2, p1, p2, k3]) is supported");
  }
  if (d == nullptr) return {};
  require(d->is_array() && d->size() == 5, what_d, ": expected 5 numbers [k1, k2, p1, p2, k3] for \"",
          geometry::kPlumbBobModel, "\", got ", d->dump());
  std::array<double, 5> coefficients{};
  for (std::size_t i = 0; i < 5; ++i) coefficients[i] = json_number((*d)[i], what_d + "[" + std::to_string(i) + "]");
  return geometry::LensDistortion::from_coefficients(coefficients);
}

inline const nlohmann::json* find_field(const nlohmann::json& object, const char* key) {
  return object.contains(key) ? &object[key] : nullptr;
}

inline void require_numbers(const nlohmann::json& value, std::size_t count, const std::string& what) {
  require(value.is_array() && value.size() == count, what, ": expected ", count, " numbers, got ", value.dump());
  for (std::size_t i = 0; i < count; ++i) json_number(value[i], what + "[" + std::to_string(i) + "]");
}

}  // namespace detail

// `what` names the JSON (its file) in error messages.
inline CameraInfo camera_info_from_json(const nlohmann::json& json, const std::string& what) {
  detail::require_keys(json, what, {"width", "height", "distortion_model", "d", "k"},
                       {"header", "r", "p", "binning_x", "binning_y", "roi"});
  CameraInfo info;
  const int width = detail::json_int(json["width"], what + ": width");
  const int height = detail::json_int(json["height"], what + ": height");
  detail::require_numbers(json["k"], 9, what + ": k");
  Eigen::Matrix3d K;
  for (int i = 0; i < 9; ++i) K(i / 3, i % 3) = json["k"][i].get<double>();  // row-major, as ROS stores it
  detail::require_camera_matrix(K, what + ": k");
  info.intrinsics = geometry::PinholeIntrinsics::from_matrix(K, width, height);
  info.intrinsics.validate(what);
  info.distortion =
      detail::json_lens(&json["distortion_model"], &json["d"], what + ": distortion_model", what + ": d");
  if (json.contains("r")) detail::require_numbers(json["r"], 9, what + ": r");
  if (json.contains("p")) detail::require_numbers(json["p"], 12, what + ": p");
  for (const char* binning : {"binning_x", "binning_y"}) {
    if (!json.contains(binning)) continue;
    const int factor = detail::json_int(json[binning], what + ": " + binning);
    require(factor == 0 || factor == 1, what, ": ", binning, ": binned images (", factor,
            ") are not supported; publish the full-resolution stream");
  }
  if (json.contains("roi")) {  // all zero: the whole image
    const nlohmann::json& roi = json["roi"];
    require(roi.is_object(), what, ": roi: expected an object");
    for (const char* key : {"x_offset", "y_offset", "width", "height"}) {
      if (!roi.contains(key)) continue;
      require(detail::json_int(roi[key], what + ": roi." + key) == 0, what, ": roi.", key,
              ": a region of interest is not supported; publish the whole image (roi all zero)");
    }
  }
  if (json.contains("header")) {
    const nlohmann::json& header = json["header"];
    require(header.is_object(), what, ": header: expected an object");
    if (header.contains("frame_id")) {
      require(header["frame_id"].is_string(), what, ": header.frame_id: expected a string");
      info.frame_id = header["frame_id"].get<std::string>();
    }
  }
  return info;
}

inline CameraInfo load_camera_info(const std::string& path) {
  return camera_info_from_json(read_json_file(path), path);
}

}  // namespace remapdp::io
