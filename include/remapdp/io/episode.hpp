// The episode JSON file (docs/rig-and-episode.md): recorded RGB-D frames and robot states.
//
//   {"rig": RIG (optional), "frames": [{"cameras": [{"name", "rgb": "a.png", "depth": "a_depth.png",
//    "depth_scale": 0.001, "K": 3x3, "world_to_camera": 4x4 or 3x4 (OpenCV axes),
//    "D": [k1, k2, p1, p2, k3] and "distortion_model": "plumb_bob" (both optional)}], "state": [floats]}]}
//
// Paths are relative to the episode file. load_episode validates the JSON; load_frame reads one
// frame's PNGs (8-bit colour, 16-bit depth) and checks their sizes.
#pragma once

#include <cmath>
#include <cstddef>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "remapdp/core/error.hpp"
#include "remapdp/geometry/camera.hpp"
#include "remapdp/geometry/lens_distortion.hpp"
#include "remapdp/geometry/rgbd_frame.hpp"
#include "remapdp/geometry/rig.hpp"
#include "remapdp/io/camera_info.hpp"
#include "remapdp/io/rig_json.hpp"

namespace remapdp::io {

struct EpisodeCamera {
  std::string name;
  std::string rgb;    // path relative to the episode file
  std::string depth;  // 16-bit PNG, metres = value * depth_scale
  double depth_scale = 0.001;
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  Eigen::Isometry3d camera_from_world = Eigen::Isometry3d::Identity();  // "world_to_camera"
  geometry::LensDistortion distortion;                                  // "D"; zero when absent
};

struct EpisodeFrame {
  std::vector<EpisodeCamera> cameras;
  std::vector<float> state;
};

struct Episode {
  std::string path;       // the episode file
  std::string directory;  // what relative paths are relative to
  std::optional<geometry::Rig> rig;
  std::vector<EpisodeFrame> frames;

  std::string resolve(const std::string& relative) const {
    return relative.empty() || relative[0] == '/' || directory.empty() ? relative : directory + "/" + relative;
  }
};

// One frame's images (owned) and the RgbdFrame views over them.
struct LoadedFrame {
  std::vector<cv::Mat> color, depth;
  std::vector<geometry::RgbdFrame> cameras;
  std::vector<float> state;
};

namespace detail {

template <int Rows, int Cols>
Eigen::Matrix<double, Rows, Cols> json_matrix(const nlohmann::json& value, const std::string& what) {
  require(value.is_array() && value.size() == Rows, what, ": expected a ", Rows, "x", Cols, " array of numbers");
  Eigen::Matrix<double, Rows, Cols> m;
  for (int r = 0; r < Rows; ++r) {
    require(value[r].is_array() && value[r].size() == Cols, what, ": row ", r, " must hold ", Cols, " numbers");
    for (int c = 0; c < Cols; ++c)
      m(r, c) = json_number(value[r][c], what + "[" + std::to_string(r) + "][" + std::to_string(c) + "]");
  }
  return m;
}

inline Eigen::Isometry3d json_pose(const nlohmann::json& value, const std::string& what) {
  require(value.is_array() && (value.size() == 3 || value.size() == 4), what, ": expected a 4x4 or 3x4 array");
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  if (value.size() == 4) m = json_matrix<4, 4>(value, what);
  else m.topRows<3>() = json_matrix<3, 4>(value, what);
  geometry::require_rigid(m, what);
  return Eigen::Isometry3d(m);
}

inline EpisodeCamera parse_camera(const nlohmann::json& json, const std::string& what) {
  require_keys(json, what, {"name", "rgb", "depth", "depth_scale", "K", "world_to_camera"},
               {"D", "distortion_model"});
  for (const char* key : {"name", "rgb", "depth"})
    require(json[key].is_string(), what, ".", key, ": expected a string");
  EpisodeCamera camera;
  camera.name = json["name"].get<std::string>();
  camera.rgb = json["rgb"].get<std::string>();
  camera.depth = json["depth"].get<std::string>();
  camera.depth_scale = json_number(json["depth_scale"], what + ".depth_scale");
  require(camera.depth_scale > 0, what, ".depth_scale: must be positive");
  camera.K = json_matrix<3, 3>(json["K"], what + ".K");
  require_camera_matrix(camera.K, what + ".K");
  camera.distortion =
      json_lens(find_field(json, "distortion_model"), find_field(json, "D"), what + ".distortion_model", what + ".D");
  camera.camera_from_world = json_pose(json["world_to_camera"], what + ".world_to_camera");
  return camera;
}

inline nlohmann::json json_of_matrix(const Eigen::MatrixXd& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    nlohmann::json row = nlohmann::json::array();
    for (Eigen::Index c = 0; c < m.cols(); ++c) row.push_back(m(r, c));
    rows.push_back(row);
  }
  return rows;
}

}  // namespace detail

inline Episode episode_from_json(const nlohmann::json& json, const std::string& path) {
  require(json.is_object() && json.contains("frames"), path, ": missing field 'frames'");
  for (const auto& item : json.items()) {
    require(item.key() == "frames" || item.key() == "rig", path, ": unknown field '", item.key(), "'");
  }
  Episode episode;
  episode.path = path;
  const std::size_t slash = path.find_last_of('/');
  episode.directory = slash == std::string::npos ? "." : path.substr(0, slash);
  if (json.contains("rig")) episode.rig = rig_from_json(json["rig"], path + ": rig");
  const nlohmann::json& frames = json["frames"];
  require(frames.is_array() && !frames.empty(), path, ": frames: expected a non-empty array");
  for (std::size_t f = 0; f < frames.size(); ++f) {
    const std::string where = path + ": frames[" + std::to_string(f) + "]";
    detail::require_keys(frames[f], where, {"cameras", "state"});
    const nlohmann::json& cameras = frames[f]["cameras"];
    require(cameras.is_array() && !cameras.empty(), where, ".cameras: expected a non-empty array");
    EpisodeFrame frame;
    for (std::size_t c = 0; c < cameras.size(); ++c) {
      frame.cameras.push_back(detail::parse_camera(cameras[c], where + ".cameras[" + std::to_string(c) + "]"));
    }
    const nlohmann::json& state = frames[f]["state"];
    require(state.is_array(), where, ".state: expected an array of numbers");
    for (std::size_t i = 0; i < state.size(); ++i) {
      frame.state.push_back(float(detail::json_number(state[i], where + ".state[" + std::to_string(i) + "]")));
    }
    if (f > 0) {
      const EpisodeFrame& first = episode.frames[0];
      require(frame.cameras.size() == first.cameras.size(), where, ".cameras: has ", frame.cameras.size(),
              " cameras, frame 0 has ", first.cameras.size());
      for (std::size_t c = 0; c < frame.cameras.size(); ++c) {
        require(frame.cameras[c].name == first.cameras[c].name, where, ".cameras[", c, "]: named '",
                frame.cameras[c].name, "', frame 0 has '", first.cameras[c].name, "' there");
      }
      require(frame.state.size() == episode.frames[0].state.size(), where, ".state: has ", frame.state.size(),
              " values, frame 0 has ", episode.frames[0].state.size());
    }
    episode.frames.push_back(std::move(frame));
  }
  return episode;
}

inline Episode load_episode(const std::string& path) { return episode_from_json(read_json_file(path), path); }

// Reads frame `index`'s images; every camera's colour and depth must have the same size.
inline LoadedFrame load_frame(const Episode& episode, std::size_t index) {
  require(index < episode.frames.size(), episode.path, ": frame ", index, " does not exist (", episode.frames.size(),
          " frames)");
  const EpisodeFrame& frame = episode.frames[index];
  LoadedFrame loaded;
  loaded.state = frame.state;
  for (const EpisodeCamera& camera : frame.cameras) {
    const std::string where = episode.path + ": frame " + std::to_string(index) + " camera '" + camera.name + "'";
    const std::string rgb_path = episode.resolve(camera.rgb), depth_path = episode.resolve(camera.depth);
    require(std::filesystem::is_regular_file(rgb_path), where, ": colour image ", rgb_path, " does not exist");
    require(std::filesystem::is_regular_file(depth_path), where, ": depth image ", depth_path, " does not exist");
    cv::Mat color = cv::imread(rgb_path, cv::IMREAD_COLOR);
    require(!color.empty(), where, ": cannot read colour image ", rgb_path);
    cv::Mat depth = cv::imread(depth_path, cv::IMREAD_UNCHANGED);
    require(!depth.empty(), where, ": cannot read depth image ", depth_path);
    require(depth.type() == CV_16UC1, where, ": depth image ", depth_path, " must be a 16-bit single-channel PNG");
    require(depth.size() == color.size(), where, ": depth is ", depth.cols, "x", depth.rows, ", colour is ", color.cols,
            "x", color.rows);
    loaded.color.push_back(color);
    loaded.depth.push_back(depth);
  }
  for (std::size_t c = 0; c < frame.cameras.size(); ++c) {
    const EpisodeCamera& camera = frame.cameras[c];
    const cv::Mat& color = loaded.color[c];
    loaded.cameras.push_back(geometry::RgbdFrame::from_mats(
        episode.path + ": frame " + std::to_string(index) + " camera '" + camera.name + "'", color,
        geometry::ChannelOrder::kBgr, loaded.depth[c], camera.depth_scale,
        geometry::PinholeIntrinsics::from_matrix(camera.K, color.cols, color.rows),
        geometry::rigid_inverse(camera.camera_from_world), camera.distortion));
  }
  return loaded;
}

inline nlohmann::json episode_to_json(const Episode& episode) {
  nlohmann::json frames = nlohmann::json::array();
  for (const EpisodeFrame& frame : episode.frames) {
    nlohmann::json cameras = nlohmann::json::array();
    for (const EpisodeCamera& camera : frame.cameras) {
      nlohmann::json object = {{"name", camera.name},
                               {"rgb", camera.rgb},
                               {"depth", camera.depth},
                               {"depth_scale", camera.depth_scale},
                               {"K", detail::json_of_matrix(camera.K)},
                               {"world_to_camera", detail::json_of_matrix(camera.camera_from_world.matrix())}};
      if (!camera.distortion.is_zero()) {
        object["distortion_model"] = geometry::kPlumbBobModel;
        object["D"] = camera.distortion.coefficients();
      }
      cameras.push_back(object);
    }
    frames.push_back({{"cameras", cameras}, {"state", frame.state}});
  }
  nlohmann::json json = {{"frames", frames}};
  if (episode.rig) json["rig"] = rig_to_json(*episode.rig);
  return json;
}

inline void save_episode(const Episode& episode, const std::string& path) {
  std::ofstream out(path);
  require(out.good(), path, ": cannot write file");
  out << episode_to_json(episode).dump(1) << "\n";
  require(out.good(), path, ": failed writing");
}

}  // namespace remapdp::io
