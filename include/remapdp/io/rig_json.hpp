// The rig JSON file (docs/rig-and-episode.md): parsing with validation, and writing.
//
//   {"views": [{"name": "xy", "pos": [x, y, z], "lookat": [x, y, z], "up": [x, y, z]}, ...],
//    "workspace_bounds": [[xmin, xmax], [ymin, ymax], [zmin, zmax]], "voxel_size": 0.005,
//    "fov_deg": 37, "image_size": [width, height], "point_size": 2, "channel_order": "bgr"}
#pragma once

#include <cmath>
#include <fstream>
#include <initializer_list>
#include <string>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "remapdp/core/error.hpp"
#include "remapdp/geometry/rig.hpp"

namespace remapdp::io {

namespace detail {

// Throws unless `object` is a JSON object with all the `required` keys and no keys but those and
// the `optional` ones; `what` names it.
inline void require_keys(const nlohmann::json& object, const std::string& what,
                         std::initializer_list<const char*> required,
                         std::initializer_list<const char*> optional = {}) {
  require(object.is_object(), what, ": expected a JSON object");
  for (const char* key : required) require(object.contains(key), what, ": missing field '", key, "'");
  for (const auto& item : object.items()) {
    bool known = false;
    for (const char* key : required) known = known || item.key() == key;
    for (const char* key : optional) known = known || item.key() == key;
    require(known, what, ": unknown field '", item.key(), "'");
  }
}

inline double json_number(const nlohmann::json& value, const std::string& what) {
  require(value.is_number(), what, ": expected a number, got ", value.dump());
  const double number = value.get<double>();
  require(std::isfinite(number), what, ": expected a finite number");
  return number;
}

inline int json_int(const nlohmann::json& value, const std::string& what) {
  require(value.is_number_integer(), what, ": expected an integer, got ", value.dump());
  return value.get<int>();
}

inline Eigen::Vector3d json_vector3(const nlohmann::json& value, const std::string& what) {
  require(value.is_array() && value.size() == 3, what, ": expected an array of 3 numbers, got ", value.dump());
  return {json_number(value[0], what + "[0]"), json_number(value[1], what + "[1]"),
          json_number(value[2], what + "[2]")};
}

inline nlohmann::json json_of(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

}  // namespace detail

// `what` names the JSON (a file, or "episode.json: rig") in error messages.
inline geometry::Rig rig_from_json(const nlohmann::json& json, const std::string& what) {
  using detail::json_int;
  using detail::json_number;
  detail::require_keys(json, what,
                       {"views", "workspace_bounds", "voxel_size", "fov_deg", "image_size", "point_size",
                        "channel_order"});
  geometry::Rig rig;
  const nlohmann::json& views = json["views"];
  require(views.is_array() && !views.empty(), what, ": views: expected a non-empty array");
  for (std::size_t i = 0; i < views.size(); ++i) {
    const std::string where = what + ": views[" + std::to_string(i) + "]";
    detail::require_keys(views[i], where, {"name", "pos", "lookat", "up"});
    require(views[i]["name"].is_string(), where, ".name: expected a string");
    rig.views.push_back({views[i]["name"].get<std::string>(), detail::json_vector3(views[i]["pos"], where + ".pos"),
                         detail::json_vector3(views[i]["lookat"], where + ".lookat"),
                         detail::json_vector3(views[i]["up"], where + ".up")});
  }
  const nlohmann::json& bounds = json["workspace_bounds"];
  require(bounds.is_array() && bounds.size() == 3, what,
          ": workspace_bounds: expected [[xmin, xmax], [ymin, ymax], [zmin, zmax]]");
  for (int axis = 0; axis < 3; ++axis) {
    const std::string where = what + ": workspace_bounds[" + std::to_string(axis) + "]";
    require(bounds[axis].is_array() && bounds[axis].size() == 2, where, ": expected [min, max]");
    rig.workspace.min(axis) = json_number(bounds[axis][0], where + "[0]");
    rig.workspace.max(axis) = json_number(bounds[axis][1], where + "[1]");
  }
  rig.voxel_size = json_number(json["voxel_size"], what + ": voxel_size");
  rig.fov_deg = json_number(json["fov_deg"], what + ": fov_deg");
  const nlohmann::json& size = json["image_size"];
  require(size.is_array() && size.size() == 2, what, ": image_size: expected [width, height]");
  rig.width = json_int(size[0], what + ": image_size[0]");
  rig.height = json_int(size[1], what + ": image_size[1]");
  rig.point_size = json_int(json["point_size"], what + ": point_size");
  const nlohmann::json& order = json["channel_order"];
  require(order == "rgb" || order == "bgr", what, ": channel_order: expected \"rgb\" or \"bgr\", got ", order.dump());
  rig.channel_order = order == "rgb" ? geometry::ChannelOrder::kRgb : geometry::ChannelOrder::kBgr;
  rig.validate(what);
  return rig;
}

inline nlohmann::json rig_to_json(const geometry::Rig& rig) {
  nlohmann::json views = nlohmann::json::array();
  for (const geometry::RigView& view : rig.views) {
    views.push_back({{"name", view.name},
                     {"pos", detail::json_of(view.position)},
                     {"lookat", detail::json_of(view.lookat)},
                     {"up", detail::json_of(view.up)}});
  }
  nlohmann::json bounds = nlohmann::json::array();
  for (int axis = 0; axis < 3; ++axis) bounds.push_back({rig.workspace.min(axis), rig.workspace.max(axis)});
  return {{"views", views},
          {"workspace_bounds", bounds},
          {"voxel_size", rig.voxel_size},
          {"fov_deg", rig.fov_deg},
          {"image_size", {rig.width, rig.height}},
          {"point_size", rig.point_size},
          {"channel_order", geometry::channel_order_name(rig.channel_order)}};
}

// Parses a JSON file; errors name `path` (and the parser's position for malformed JSON).
inline nlohmann::json read_json_file(const std::string& path) {
  std::ifstream in(path);
  require(in.good(), path, ": cannot open file");
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {  // syntax errors, and numbers that overflow a double
    throw Error(path + ": malformed JSON: " + e.what());
  }
}

inline geometry::Rig load_rig(const std::string& path) { return rig_from_json(read_json_file(path), path); }

inline void save_rig(const geometry::Rig& rig, const std::string& path) {
  std::ofstream out(path);
  require(out.good(), path, ": cannot write file");
  out << rig_to_json(rig).dump(2) << "\n";
  require(out.good(), path, ": failed writing");
}

}  // namespace remapdp::io
