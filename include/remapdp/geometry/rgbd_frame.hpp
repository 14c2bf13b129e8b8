// RgbdFrame: one RGB-D camera image, as non-owning views over the caller's memory, with its
// intrinsics and world_from_camera pose (OpenCV axes).
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "remapdp/core/error.hpp"
#include "remapdp/geometry/camera.hpp"

namespace remapdp::geometry {

// Order of the three colour channels in memory.
enum class ChannelOrder { kRgb, kBgr };

inline const char* channel_order_name(ChannelOrder order) { return order == ChannelOrder::kRgb ? "rgb" : "bgr"; }

// HxWx3 uint8 colour image: row r starts at data + r * row_stride bytes.
struct ColorView {
  const std::uint8_t* data = nullptr;
  std::size_t row_stride = 0;
  ChannelOrder order = ChannelOrder::kRgb;
};

// HxW depth image, either uint16 units (metres = value * depth_scale) or float32 metres.
struct DepthView {
  enum class Format { kUint16, kFloat32 };
  const void* data = nullptr;
  std::size_t row_stride = 0;  // bytes
  Format format = Format::kUint16;
  double depth_scale = 0.001;  // metres per unit; used for kUint16 only

  std::uint16_t u16(int row, int col) const {
    return reinterpret_cast<const std::uint16_t*>(static_cast<const std::uint8_t*>(data) + row * row_stride)[col];
  }
  float f32(int row, int col) const {
    return reinterpret_cast<const float*>(static_cast<const std::uint8_t*>(data) + row * row_stride)[col];
  }
};

struct RgbdFrame {
  std::string name;  // the camera's name, for error messages
  ColorView color;
  DepthView depth;
  PinholeIntrinsics intrinsics;  // width and height are the images' size
  Eigen::Isometry3d world_from_camera = Eigen::Isometry3d::Identity();

  // Views over cv::Mats: colour CV_8UC3 (`order` says whether it is RGB or BGR, imread gives BGR),
  // depth CV_16UC1 (with `depth_scale` metres per unit) or CV_32FC1 (metres). The Mats must outlive
  // the frame.
  static RgbdFrame from_mats(const std::string& name, const cv::Mat& color, ChannelOrder order, const cv::Mat& depth,
                             double depth_scale, const PinholeIntrinsics& intrinsics,
                             const Eigen::Isometry3d& world_from_camera) {
    require(color.type() == CV_8UC3, name, ": colour image must be CV_8UC3");
    require(depth.type() == CV_16UC1 || depth.type() == CV_32FC1, name, ": depth image must be CV_16UC1 or CV_32FC1");
    RgbdFrame frame;
    frame.name = name;
    frame.color = ColorView{color.ptr<std::uint8_t>(), color.step[0], order};
    frame.depth = DepthView{depth.data, depth.step[0],
                            depth.type() == CV_16UC1 ? DepthView::Format::kUint16 : DepthView::Format::kFloat32,
                            depth_scale};
    frame.intrinsics = intrinsics;
    frame.intrinsics.width = color.cols;
    frame.intrinsics.height = color.rows;
    frame.world_from_camera = world_from_camera;
    require(depth.cols == color.cols && depth.rows == color.rows, name, ": depth is ", depth.cols, "x", depth.rows,
            ", colour is ", color.cols, "x", color.rows);
    frame.validate();
    return frame;
  }

  // Throws unless the views are set, the intrinsics are usable and the pose is rigid and finite.
  void validate() const {
    require(color.data != nullptr && depth.data != nullptr, name, ": colour and depth data must be set");
    intrinsics.validate(name);
    require(color.row_stride >= std::size_t(intrinsics.width) * 3, name, ": colour row stride ", color.row_stride,
            " is shorter than a row of ", intrinsics.width, " pixels");
    const std::size_t depth_bytes = depth.format == DepthView::Format::kUint16 ? 2 : 4;
    require(depth.row_stride >= std::size_t(intrinsics.width) * depth_bytes, name, ": depth row stride ",
            depth.row_stride, " is shorter than a row of ", intrinsics.width, " pixels");
    require(depth.format == DepthView::Format::kFloat32 || (std::isfinite(depth.depth_scale) && depth.depth_scale > 0),
            name, ": depth_scale must be positive and finite, got ", depth.depth_scale);
    require_rigid(world_from_camera.matrix(), name);
  }
};

}  // namespace remapdp::geometry
