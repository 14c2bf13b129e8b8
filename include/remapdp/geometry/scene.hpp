// Scene: a coloured triangle mesh (loaded with assimp from OBJ, PLY, glTF, or built from boxes) and
// a z-buffered rasteriser that renders RGB-D frames of it for a pinhole camera, so that tests,
// examples and demos can make realistic camera frames without Python.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <assimp/Importer.hpp>
#include <assimp/material.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <opencv2/core.hpp>

#include "remapdp/core/error.hpp"
#include "remapdp/geometry/camera.hpp"
#include "remapdp/geometry/rgbd_frame.hpp"

namespace remapdp::geometry {

class Scene {
 public:
  struct Triangle {
    std::array<Eigen::Vector3d, 3> vertices;  // world, metres
    std::array<Eigen::Vector3d, 3> colors;    // linear RGB in [0, 1], one per corner
  };

  // Loads every mesh of an assimp-readable file (OBJ with its MTL, PLY, glTF/GLB), node transforms
  // applied. Colours: per-vertex colours when present, else the material's base or diffuse colour.
  static Scene load(const std::string& path) {
    Assimp::Importer importer;
    const aiScene* scene = importer.ReadFile(
        path, aiProcess_Triangulate | aiProcess_PreTransformVertices | aiProcess_JoinIdenticalVertices);
    require(scene != nullptr && scene->mRootNode != nullptr, path, ": cannot load scene: ", importer.GetErrorString());
    Scene result;
    for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
      const aiMesh* mesh = scene->mMeshes[m];
      const Eigen::Vector3d material = material_color(scene->mMaterials[mesh->mMaterialIndex]);
      for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
        const aiFace& face = mesh->mFaces[f];
        if (face.mNumIndices != 3) continue;  // points and lines left by triangulation
        Triangle triangle;
        for (int k = 0; k < 3; ++k) {
          const unsigned i = face.mIndices[k];
          const aiVector3D& v = mesh->mVertices[i];
          triangle.vertices[k] = {v.x, v.y, v.z};
          triangle.colors[k] = material;
          if (mesh->HasVertexColors(0)) {
            const aiColor4D& c = mesh->mColors[0][i];
            triangle.colors[k] = {c.r, c.g, c.b};
          }
        }
        result.triangles_.push_back(triangle);
      }
    }
    require(!result.triangles_.empty(), path, ": scene has no triangles");
    return result;
  }

  void add_triangle(const Triangle& triangle) { triangles_.push_back(triangle); }

  // An axis-aligned box of one colour, as 12 triangles.
  void add_box(const Eigen::Vector3d& min, const Eigen::Vector3d& max, const Eigen::Vector3d& color) {
    static const int kFaces[6][4] = {{0, 2, 6, 4}, {1, 5, 7, 3}, {0, 4, 5, 1},
                                     {2, 3, 7, 6}, {0, 1, 3, 2}, {4, 6, 7, 5}};
    std::array<Eigen::Vector3d, 8> corners;
    for (int i = 0; i < 8; ++i) {
      corners[i] = {i & 4 ? max.x() : min.x(), i & 2 ? max.y() : min.y(), i & 1 ? max.z() : min.z()};
    }
    for (const auto& face : kFaces) {
      add_triangle({{corners[face[0]], corners[face[1]], corners[face[2]]}, {color, color, color}});
      add_triangle({{corners[face[0]], corners[face[2]], corners[face[3]]}, {color, color, color}});
    }
  }

  const std::vector<Triangle>& triangles() const { return triangles_; }

 private:
  static Eigen::Vector3d material_color(const aiMaterial* material) {
    aiColor4D color(0.7f, 0.7f, 0.7f, 1.0f);
    if (material != nullptr && material->Get(AI_MATKEY_BASE_COLOR, color) != AI_SUCCESS) {
      material->Get(AI_MATKEY_COLOR_DIFFUSE, color);
    }
    return {color.r, color.g, color.b};
  }

  std::vector<Triangle> triangles_;
};

namespace detail {

// A triangle's surface at a pixel centre.
struct Fragment {
  double z = std::numeric_limits<double>::infinity();
  std::array<double, 3> w{};  // barycentric weights
  int triangle = -1;
};

// The columns [first, last] of row v in [u0, u1] that may be inside the projected triangle q: each
// edge function is linear along the row, so each bounds the row on one side. Widened by a pixel,
// so that rounding never drops a pixel the exact per-pixel test would keep.
inline std::pair<int, int> row_span(const std::array<Eigen::Vector2d, 3>& q, double area, int v, int u0, int u1) {
  double first = u0, last = u1;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector2d& a = q[(k + 1) % 3];
    const Eigen::Vector2d& b = q[(k + 2) % 3];
    const double along = (b.x() - a.x()) * (v - a.y()), dy = b.y() - a.y();
    if (dy == 0) {
      if (along != 0 && (along < 0) != (area < 0)) return {1, 0};
      continue;
    }
    const double crossing = a.x() + along / dy;  // where the edge function is zero on this row
    if ((dy > 0) == (area > 0)) {
      last = std::min(last, std::floor(crossing) + 1);
    } else {
      first = std::max(first, std::ceil(crossing) - 1);
    }
  }
  if (!(first <= last)) return {1, 0};
  return {int(first), int(last)};
}

// Colour and depth of each pixel's nearest fragment (render_rgbd): colours interpolated
// perspective-correctly and shaded by the face's light, depth in `depth_scale` units.
inline void shade_fragments(const Scene& scene, const std::vector<std::array<Eigen::Vector3d, 3>>& camera_vertices,
                            const std::vector<double>& shades, const std::vector<Fragment>& nearest,
                            double depth_scale, ChannelOrder order, cv::Mat& color, cv::Mat& depth) {
  const int width = color.cols;
  const int red = order == ChannelOrder::kRgb ? 0 : 2;
  color.setTo(cv::Scalar::all(0));
  depth.setTo(cv::Scalar::all(0));
  for (int v = 0; v < color.rows; ++v) {
    for (int u = 0; u < width; ++u) {
      const Fragment& f = nearest[std::size_t(v) * width + u];
      if (f.triangle < 0) continue;
      const Scene::Triangle& triangle = scene.triangles()[std::size_t(f.triangle)];
      const std::array<Eigen::Vector3d, 3>& p = camera_vertices[std::size_t(f.triangle)];
      Eigen::Vector3d c = Eigen::Vector3d::Zero();
      for (int k = 0; k < 3; ++k) c += triangle.colors[k] * (f.w[k] / p[k].z() * f.z);
      std::uint8_t* pixel = color.ptr<std::uint8_t>(v) + 3 * u;
      for (int ch = 0; ch < 3; ++ch) {
        const int at = ch == 1 ? 1 : (ch == 0 ? red : 2 - red);
        pixel[at] = std::uint8_t(std::clamp(std::lround(c(ch) * shades[std::size_t(f.triangle)] * 255.0), 0L, 255L));
      }
      const double units = std::round(f.z / depth_scale);
      depth.at<std::uint16_t>(v, u) = units <= 65535 ? std::uint16_t(units) : 0;
    }
  }
}

}  // namespace detail

// Renders `scene` as seen by a pinhole camera: colour (CV_8UC3, channels in `order`) and depth
// (CV_16UC1, round(z / depth_scale), 0 where nothing is seen or beyond the uint16 range).
// Pixel centres are at integer (u, v); depth is interpolated perspective-correctly; each face is
// shaded by 0.6 + 0.4 |n . l| for a fixed light so that faces of one colour stay distinguishable.
// Triangles with a corner closer than `near` metres are skipped (no clipping).
inline void render_rgbd(const Scene& scene, const PinholeIntrinsics& intrinsics,
                        const Eigen::Isometry3d& world_from_camera, double depth_scale, cv::Mat& color, cv::Mat& depth,
                        ChannelOrder order = ChannelOrder::kRgb, double near = 0.05) {
  intrinsics.validate("render_rgbd");
  require(depth_scale > 0, "render_rgbd: depth_scale must be positive");
  const int width = intrinsics.width, height = intrinsics.height;
  // The nearest surface so far per pixel; shaded once, when every triangle has been drawn.
  std::vector<detail::Fragment> nearest(std::size_t(width) * height);
  std::vector<std::array<Eigen::Vector3d, 3>> camera_vertices(scene.triangles().size());
  std::vector<double> shades(scene.triangles().size());
  const Eigen::Isometry3d camera_from_world = rigid_inverse(world_from_camera);
  const Eigen::Vector3d light = Eigen::Vector3d(0.3, -0.5, 0.8).normalized();
  for (std::size_t t = 0; t < scene.triangles().size(); ++t) {
    const Scene::Triangle& triangle = scene.triangles()[t];
    std::array<Eigen::Vector3d, 3>& p = camera_vertices[t];
    std::array<Eigen::Vector2d, 3> q{Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
    bool in_front = true;
    for (int k = 0; k < 3; ++k) {
      p[k] = camera_from_world * triangle.vertices[k];
      in_front = in_front && p[k].z() >= near;
      if (in_front) q[k] = intrinsics.project(p[k]);
    }
    if (!in_front) continue;
    const Eigen::Vector3d normal =
        (triangle.vertices[1] - triangle.vertices[0]).cross(triangle.vertices[2] - triangle.vertices[0]);
    if (normal.norm() == 0) continue;
    shades[t] = 0.6 + 0.4 * std::abs(normal.normalized().dot(light));
    const double area = (q[1] - q[0]).x() * (q[2] - q[0]).y() - (q[1] - q[0]).y() * (q[2] - q[0]).x();
    if (area == 0) continue;
    const int u0 = std::max(0, int(std::ceil(std::min({q[0].x(), q[1].x(), q[2].x()}))));
    const int u1 = std::min(width - 1, int(std::floor(std::max({q[0].x(), q[1].x(), q[2].x()}))));
    const int v0 = std::max(0, int(std::ceil(std::min({q[0].y(), q[1].y(), q[2].y()}))));
    const int v1 = std::min(height - 1, int(std::floor(std::max({q[0].y(), q[1].y(), q[2].y()}))));
    for (int v = v0; v <= v1; ++v) {
      const auto [first, last] = detail::row_span(q, area, v, u0, u1);
      for (int u = first; u <= last; ++u) {
        // Edge functions of the pixel centre: it is inside (either winding) when none has the
        // opposite sign of the area, and only then are they divided into barycentric weights.
        std::array<double, 3> e;
        bool inside = true;
        for (int k = 0; k < 3; ++k) {
          const Eigen::Vector2d& a = q[(k + 1) % 3];
          const Eigen::Vector2d& b = q[(k + 2) % 3];
          e[k] = (b.x() - a.x()) * (v - a.y()) - (b.y() - a.y()) * (u - a.x());
          inside = inside && (e[k] == 0 || (e[k] < 0) == (area < 0));
        }
        if (!inside) continue;
        const std::array<double, 3> w{e[0] / area, e[1] / area, e[2] / area};
        const double inverse_z = w[0] / p[0].z() + w[1] / p[1].z() + w[2] / p[2].z();
        const double z = 1.0 / inverse_z;
        detail::Fragment& f = nearest[std::size_t(v) * width + u];
        if (z >= f.z) continue;
        f = {z, w, int(t)};
      }
    }
  }
  color.create(height, width, CV_8UC3);
  depth.create(height, width, CV_16UC1);
  detail::shade_fragments(scene, camera_vertices, shades, nearest, depth_scale, order, color, depth);
}

}  // namespace remapdp::geometry
