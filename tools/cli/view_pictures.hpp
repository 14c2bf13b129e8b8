// Writing rendered views for people (PNG) and for the network (.npy): shared by the commands.
#pragma once

#include <cstddef>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "remapdp/core/error.hpp"
#include "remapdp/geometry/reprojection.hpp"
#include "remapdp/io/npy.hpp"

namespace remapdp::cli {

// Each PointMap channel stretched over its valid range to 0..255; empty pixels black.
inline cv::Mat pointmap_picture(const geometry::RenderedView& view) {
  cv::Mat picture(view.pointmap.size(), CV_8UC3, cv::Scalar::all(0));
  for (int c = 0; c < 3; ++c) {
    cv::Mat channel;
    cv::extractChannel(view.pointmap, channel, c);
    double lo = 0, hi = 0;
    cv::minMaxLoc(channel, &lo, &hi, nullptr, nullptr, view.valid);
    cv::Mat scaled;
    channel.convertTo(scaled, CV_8U, hi > lo ? 255.0 / (hi - lo) : 0.0, hi > lo ? -lo * 255.0 / (hi - lo) : 0.0);
    scaled.setTo(0, view.valid == 0);
    cv::insertChannel(scaled, picture, 2 - c);  // x red, y green, z blue (imwrite takes BGR)
  }
  return picture;
}

inline void write_view(const geometry::RenderedView& view, geometry::ChannelOrder order, const std::string& dir) {
  const std::string stem = dir + "/" + view.name;
  const std::size_t h = std::size_t(view.rgb.rows), w = std::size_t(view.rgb.cols);
  io::write_npy(stem + "_rgb.npy", view.rgb.ptr<std::uint8_t>(), {h, w, 3});
  io::write_npy(stem + "_pointmap.npy", view.pointmap.ptr<float>(), {h, w, 3});
  cv::Mat bgr;
  if (order == geometry::ChannelOrder::kBgr) bgr = view.rgb;
  else cv::cvtColor(view.rgb, bgr, cv::COLOR_RGB2BGR);
  require(cv::imwrite(stem + ".png", bgr), stem, ".png: cannot write");
  require(cv::imwrite(stem + "_pointmap.png", pointmap_picture(view)), stem, "_pointmap.png: cannot write");
}

}  // namespace remapdp::cli
