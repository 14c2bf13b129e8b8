// RgbdFrame: one RGB-D camera image, as non-owning views over the caller's memory, with its
// intrinsics, lens distortion and world_from_camera pose (OpenCV axes).
//
// Depth must be registered to colour: depth pixel (u, v) sees what colour pixel (u, v) sees, through
// the colour camera's intrinsics and lens (a RealSense's align-to-colour gives this). The SDK does not
// register depth itself; a frame that says its depth intrinsics differ is refused.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "remapdp/core/error.hpp"
#include "remapdp/geometry/camera.hpp"
#include "remapdp/geometry/lens_distortion.hpp"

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

// Ends the errors of a depth image that is not registered to colour.
inline constexpr const char* kRegisterDepthAdvice =
    ": register depth to colour first (RealSense: rs2::align to RS2_STREAM_COLOR, or the ROS driver's "
    "align_depth.enable:=true, then use the colour camera's intrinsics for both)";

struct RgbdFrame {
  std::string name;  // the camera's name, for error messages
  ColorView color;
  DepthView depth;
  PinholeIntrinsics intrinsics;  // the colour camera's; width and height are the images' size
  LensDistortion distortion;     // the colour camera's lens; all zero (the default) is a pinhole camera
  // The depth stream's own intrinsics, when the caller knows them: they must equal `intrinsics`
  // (depth registered to colour). Unset, the caller vouches that depth is registered.
  std::optional<PinholeIntrinsics> depth_intrinsics;
  Eigen::Isometry3d world_from_camera = Eigen::Isometry3d::Identity();

  // Views over cv::Mats: colour CV_8UC3 (`order` says whether it is RGB or BGR, imread gives BGR),
  // depth CV_16UC1 (with `depth_scale` metres per unit) or CV_32FC1 (metres), registered to colour.
  // The Mats must outlive the frame.
  static RgbdFrame from_mats(const std::string& name, const cv::Mat& color, ChannelOrder order, const cv::Mat& depth,
                             double depth_scale, const PinholeIntrinsics& intrinsics,
                             const Eigen::Isometry3d& world_from_camera, const LensDistortion& distortion = {}) {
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
    frame.distortion = distortion;
    frame.world_from_camera = world_from_camera;
    require(depth.cols == color.cols && depth.rows == color.rows, name, ": depth is ", depth.cols, "x", depth.rows,
            ", colour is ", color.cols, "x", color.rows, kRegisterDepthAdvice);
    frame.validate();
    return frame;
  }

  // Throws unless the views are set, the intrinsics and lens are usable, depth is registered to
  // colour and the pose is rigid and finite.
  void validate() const {
    require(color.data != nullptr && depth.data != nullptr, name, ": colour and depth data must be set");
    intrinsics.validate(name);
    distortion.validate(name);
    require(!depth_intrinsics || *depth_intrinsics == intrinsics, name, ": depth intrinsics (",
            depth_intrinsics.value_or(intrinsics), ") differ from colour intrinsics (", intrinsics, ")",
            kRegisterDepthAdvice);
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
