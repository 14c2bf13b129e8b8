// Camera model: pinhole intrinsics, poses named by their frames, axis conventions, and the
// look-at VirtualCamera of the published reprojection (published-semantics.md §1).
//
// Conventions, kept everywhere in the SDK:
// - Camera axes are OpenCV's: x right, y down, z forward. A pixel (u, v) is (column, row) and its
//   centre is at integer coordinates.
// - A pose is an Eigen::Isometry3d named by its frames: `world_from_camera` maps camera-frame
//   points to the world (p_world = world_from_camera * p_camera); `camera_from_world` is its inverse.
#pragma once

#include <cmath>
#include <ostream>
#include <string>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "remapdp/core/error.hpp"
#include "remapdp/core/isa.hpp"

namespace remapdp::geometry {

inline constexpr double kPi = 3.14159265358979323846;

struct PinholeIntrinsics {
  double fx = 0, fy = 0, cx = 0, cy = 0;
  int width = 0, height = 0;

  // From K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]; skew and the last row are not used.
  static PinholeIntrinsics from_matrix(const Eigen::Matrix3d& K, int width, int height) {
    return PinholeIntrinsics{K(0, 0), K(1, 1), K(0, 2), K(1, 2), width, height};
  }
  Eigen::Matrix3d matrix() const {
    Eigen::Matrix3d K;
    K << fx, 0, cx, 0, fy, cy, 0, 0, 1;
    return K;
  }
  // Camera point of pixel (u, v) at depth z: x = (u - cx) z / fx, y = (v - cy) z / fy.
  Eigen::Vector3d back_project(double u, double v, double z) const {
    return {(u - cx) * z / fx, (v - cy) * z / fy, z};
  }
  // Pixel of a camera point in front of the camera: u = fx x / z + cx, v = fy y / z + cy.
  Eigen::Vector2d project(const Eigen::Vector3d& p_camera) const {
    return {fx * p_camera.x() / p_camera.z() + cx, fy * p_camera.y() / p_camera.z() + cy};
  }
  // Throws unless focal lengths are positive and finite and the size is positive; `what` names it.
  void validate(const std::string& what) const {
    require(std::isfinite(fx) && std::isfinite(fy) && fx > 0 && fy > 0, what,
            ": focal lengths must be positive and finite, got fx=", fx, " fy=", fy);
    require(std::isfinite(cx) && std::isfinite(cy), what, ": principal point must be finite");
    require(width > 0 && height > 0, what, ": image size must be positive, got ", width, "x", height);
  }

  bool operator==(const PinholeIntrinsics& o) const {
    return fx == o.fx && fy == o.fy && cx == o.cx && cy == o.cy && width == o.width && height == o.height;
  }
  bool operator!=(const PinholeIntrinsics& o) const { return !(*this == o); }
};

// "fx=386.1 fy=385.7 cx=321.2 cy=242.9 640x480", for error messages.
inline std::ostream& operator<<(std::ostream& out, const PinholeIntrinsics& k) {
  return out << "fx=" << k.fx << " fy=" << k.fy << " cx=" << k.cx << " cy=" << k.cy << " " << k.width << "x"
             << k.height;
}

// Which axes a camera pose's camera frame uses.
enum class AxisConvention {
  kOpenCV,  // x right, y down, z forward (the SDK's own)
  kOpenGL,  // x right, y up, z backward (renderers, simulators)
};

// The OpenCV-axes world_from_camera of a pose given in `convention`: for OpenGL, camera y and z are
// negated before the pose is applied, as the published code does.
inline Eigen::Isometry3d world_from_camera_opencv(const Eigen::Isometry3d& world_from_camera,
                                                  AxisConvention convention) {
  if (convention == AxisConvention::kOpenCV) return world_from_camera;
  Eigen::Isometry3d flip = Eigen::Isometry3d::Identity();
  flip.linear() = Eigen::Vector3d(1, -1, -1).asDiagonal();
  return world_from_camera * flip;
}

// Throws unless `m` is finite, has last row (0, 0, 0, 1) and a rotation block that is orthonormal
// with determinant +1 to `tolerance`; `what` names the matrix in the message.
inline void require_rigid(const Eigen::Matrix4d& m, const std::string& what, double tolerance = 1e-5) {
  require(m.allFinite(), what, ": pose has non-finite entries");
  require(m(3, 0) == 0 && m(3, 1) == 0 && m(3, 2) == 0 && m(3, 3) == 1, what,
          ": pose's last row must be [0, 0, 0, 1]");
  const Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
  const double error = (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  require(error <= tolerance && r.determinant() > 0, what,
          ": rotation block is not a rotation (|R^T R - I| = ", error, ", det = ", r.determinant(), ")");
}

// Inverse of a rigid pose as [R^T | -R^T t], each entry summed left to right (the Python reference
// does the same, so both sides move points to the world with the same bits).
REMAPDP_EXACT_FLOAT inline Eigen::Isometry3d rigid_inverse(const Eigen::Isometry3d& pose) {
  REMAPDP_EXACT_FLOAT_BODY
  const Eigen::Matrix3d r = pose.linear();
  const Eigen::Vector3d t = pose.translation();
  Eigen::Isometry3d inverse = Eigen::Isometry3d::Identity();
  inverse.linear() = r.transpose();
  for (int i = 0; i < 3; ++i) {
    inverse.translation()(i) = -(r(0, i) * t(0) + r(1, i) * t(1) + r(2, i) * t(2));
  }
  return inverse;
}

// world_from_camera (OpenCV axes) of a camera at `eye` looking at `target`, with the world's `up`
// pointing up the image: x = normalize(forward x up) (right), y = forward x x (down), z = forward.
inline Eigen::Isometry3d look_at_pose(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
                                      const Eigen::Vector3d& up) {
  const Eigen::Vector3d forward = (target - eye).normalized();
  const Eigen::Vector3d right = forward.cross(up);
  require(right.norm() > 1e-9, "look_at_pose: up is parallel to the viewing direction");
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear().col(0) = right.normalized();
  pose.linear().col(1) = forward.cross(pose.linear().col(0));
  pose.linear().col(2) = forward;
  pose.translation() = eye;
  return pose;
}

// A virtual pinhole view looking from `position` at `lookat`, as published-semantics.md §1 builds it, in
// double precision:
//   forward = normalize(lookat - position); right = normalize(forward x up) (up = (0, 1, 0) when
//   |forward x up| < 1e-6); up' = normalize(right x forward).
//   Camera coordinates of p: x = (p - position).right, y = (p - position).up', z = (p - position).forward.
//   Image plane u = x / z, v = y / z over [umin, umax] x [vmin, vmax], vmax = tan(fov_y / 2),
//   umax = vmax * W / H; pixel px = (u - umin) / (umax - umin) (W - 1), py = (vmax - v) / (vmax - vmin) (H - 1).
// Note that up' points up the image (py decreases with v), unlike OpenCV's y.
struct VirtualCamera {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  Eigen::Vector3d right = Eigen::Vector3d::UnitX();
  Eigen::Vector3d up = Eigen::Vector3d::UnitY();
  Eigen::Vector3d forward = Eigen::Vector3d::UnitZ();
  int width = 0, height = 0;
  double umin = 0, umax = 0, vmin = 0, vmax = 0;

  static constexpr double kNearPlane = 0.01;  // points with camera z <= this are not drawn

  REMAPDP_EXACT_FLOAT static VirtualCamera look_at(const Eigen::Vector3d& position, const Eigen::Vector3d& lookat,
                                                   const Eigen::Vector3d& up, double fov_y_deg, int width,
                                                   int height) {
    REMAPDP_EXACT_FLOAT_BODY
    require(position.allFinite() && lookat.allFinite() && up.allFinite(),
            "virtual camera: position, lookat and up must be finite");
    require(lookat != position, "virtual camera: lookat must differ from position");
    require(fov_y_deg > 0 && fov_y_deg < 180, "virtual camera: fov must be in (0, 180) degrees, got ", fov_y_deg);
    require(width > 1 && height > 1, "virtual camera: image must be at least 2x2, got ", width, "x", height);
    VirtualCamera camera;
    camera.position = position;
    camera.forward = normalized(lookat - position);
    Eigen::Vector3d side = cross(camera.forward, up);
    if (length(side) < 1e-6) side = cross(camera.forward, Eigen::Vector3d::UnitY());
    require(length(side) >= 1e-6,
            "virtual camera: up is parallel to the viewing direction, and so is the fallback up (0, 1, 0)");
    camera.right = normalized(side);
    camera.up = normalized(cross(camera.right, camera.forward));
    camera.width = width;
    camera.height = height;
    camera.vmax = std::tan(fov_y_deg * (kPi / 180.0) / 2.0);
    camera.vmin = -camera.vmax;
    camera.umax = camera.vmax * width / height;
    camera.umin = -camera.umax;
    return camera;
  }

  // (x, y, z) of a world point in this view's axes (right, up', forward).
  REMAPDP_EXACT_FLOAT Eigen::Vector3d to_camera(const Eigen::Vector3d& p_world) const {
    REMAPDP_EXACT_FLOAT_BODY
    const Eigen::Vector3d d = p_world - position;
    return {d.x() * right.x() + d.y() * right.y() + d.z() * right.z(),
            d.x() * up.x() + d.y() * up.y() + d.z() * up.z(),
            d.x() * forward.x() + d.y() * forward.y() + d.z() * forward.z()};
  }
  // Continuous pixel (px, py) of a camera point, before rounding and clamping.
  REMAPDP_EXACT_FLOAT Eigen::Vector2d pixel(const Eigen::Vector3d& p_camera) const {
    REMAPDP_EXACT_FLOAT_BODY
    const double u = p_camera.x() / p_camera.z();
    const double v = p_camera.y() / p_camera.z();
    return {(u - umin) / (umax - umin) * (width - 1), (vmax - v) / (vmax - vmin) * (height - 1)};
  }

 private:
  // Spelled out (not Eigen's, which may fuse or reorder) so that Python computes the same bits.
  REMAPDP_EXACT_FLOAT static double length(const Eigen::Vector3d& a) {
    REMAPDP_EXACT_FLOAT_BODY
    return std::sqrt(a.x() * a.x() + a.y() * a.y() + a.z() * a.z());
  }
  static Eigen::Vector3d normalized(const Eigen::Vector3d& a) {
    const double n = length(a);
    return {a.x() / n, a.y() / n, a.z() / n};
  }
  REMAPDP_EXACT_FLOAT static Eigen::Vector3d cross(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    REMAPDP_EXACT_FLOAT_BODY
    return {a.y() * b.z() - a.z() * b.y(), a.z() * b.x() - a.x() * b.z(), a.x() * b.y() - a.y() * b.x()};
  }
};

}  // namespace remapdp::geometry
