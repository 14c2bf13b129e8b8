// Writing rendered views for people (PNG) and for the network (.npy): shared by the commands.
#pragma once

#include <array>
#include <cstddef>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "plot_axes.hpp"
#include "remapdp/core/error.hpp"
#include "remapdp/geometry/reprojection.hpp"
#include "remapdp/io/npy.hpp"

namespace remapdp::cli {

// Views as small as 28 pixels are enlarged to at least this width, so that their scale fits below.
constexpr int kPointmapPictureWidth = 240;

namespace detail {

// Each PointMap channel stretched over its valid range [lo, hi] to 0..255; empty pixels black.
inline cv::Mat pointmap_colours(const geometry::RenderedView& view, std::array<cv::Vec2d, 3>& ranges) {
  cv::Mat picture(view.pointmap.size(), CV_8UC3, cv::Scalar::all(0));
  for (int c = 0; c < 3; ++c) {
    cv::Mat channel;
    cv::extractChannel(view.pointmap, channel, c);
    double lo = 0, hi = 0;
    cv::minMaxLoc(channel, &lo, &hi, nullptr, nullptr, view.valid);
    ranges[c] = {lo, hi};
    cv::Mat scaled;
    channel.convertTo(scaled, CV_8U, hi > lo ? 255.0 / (hi - lo) : 0.0, hi > lo ? -lo * 255.0 / (hi - lo) : 0.0);
    scaled.setTo(0, view.valid == 0);
    cv::insertChannel(scaled, picture, 2 - c);  // x red, y green, z blue (imwrite takes BGR)
  }
  return picture;
}

// Channel c's scale: black to its colour over [lo, hi] metres, ticked, at row y of `picture`.
inline void draw_colour_scale(cv::Mat& picture, int c, const cv::Vec2d& range, int y) {
  const int left = 30, right = picture.cols - 30, height = 10;
  for (int x = left; x <= right; ++x) {
    cv::Scalar colour(0, 0, 0);
    colour[2 - c] = 255.0 * (x - left) / (right - left);
    cv::line(picture, {x, y}, {x, y + height}, colour, 1);
  }
  draw_text(picture, std::string(1, "xyz"[c]), 10, y + height / 2, cv::Scalar::all(230));
  const double lo = range[0], hi = std::max(range[1], range[0] + 1e-6), step = tick_step(lo, hi, 4);
  for (double v : ticks(lo, hi, 4)) {
    const int x = left + int((v - lo) / (hi - lo) * (right - left));
    cv::line(picture, {x, y + height}, {x, y + height + 3}, cv::Scalar::all(230), 1);
    draw_text_centred(picture, tick_text(v, step), x, y + height + 11, cv::Scalar::all(230));
  }
}

}  // namespace detail

// The PointMap for people: x, y, z as red, green, blue, enlarged to a readable size, over a colour
// scale per axis in metres (world frame).
inline cv::Mat pointmap_picture(const geometry::RenderedView& view) {
  std::array<cv::Vec2d, 3> ranges;
  const cv::Mat colours = detail::pointmap_colours(view, ranges);
  const int zoom = std::max(1, (kPointmapPictureWidth + colours.cols - 1) / colours.cols);
  const int scale_rows = 3 * 30 + 20;
  cv::Mat picture(colours.rows * zoom + scale_rows, colours.cols * zoom, CV_8UC3, cv::Scalar::all(30));
  cv::resize(colours, picture(cv::Rect(0, 0, colours.cols * zoom, colours.rows * zoom)), {}, zoom, zoom,
             cv::INTER_NEAREST);
  for (int c = 0; c < 3; ++c) detail::draw_colour_scale(picture, c, ranges[c], colours.rows * zoom + 8 + 30 * c);
  draw_text(picture, "metres", picture.cols - 50, colours.rows * zoom + scale_rows - 8, cv::Scalar::all(230));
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
