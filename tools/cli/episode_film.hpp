// An episode of the tabletop task as an H.264 MP4 that browsers play: per control step, the three
// cameras' colour images on the top row and the rig's virtual views (the policy's RGB input) below,
// with the step, the gripper and the outcome so far.
#pragma once

#include <array>
#include <cstdio>
#include <string>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "plot_axes.hpp"
#include "remapdp/core/error.hpp"
#include "remapdp/geometry/observation_builder.hpp"
#include "remapdp/sim/tabletop_env.hpp"

namespace remapdp::cli {

class EpisodeFilm {
 public:
  EpisodeFilm(const std::string& path, const geometry::Rig& rig) : path_(path), rig_(rig), builder_(rig) {}

  void add(const sim::TabletopEnv& env, const sim::TabletopObservation& observation) {
    const cv::Mat frame = compose(env, observation);
    if (!writer_.isOpened()) open(frame.size());
    writer_.write(frame);
  }

  const std::string& path() const { return path_; }

 private:
  static constexpr int kRowHeight = 240;

  void open(cv::Size size) {
    writer_.open(path_, cv::VideoWriter::fourcc('a', 'v', 'c', '1'), sim::TabletopLayout::kControlRateHz, size);
    require(writer_.isOpened(), path_, ": OpenCV could not open an H.264 MP4 writer (its FFmpeg backend)");
  }

  static cv::Mat to_bgr(const cv::Mat& image, geometry::ChannelOrder order, int height) {
    cv::Mat bgr, scaled;
    if (order == geometry::ChannelOrder::kRgb) {
      cv::cvtColor(image, bgr, cv::COLOR_RGB2BGR);
    } else {
      bgr = image;
    }
    cv::resize(bgr, scaled, {bgr.cols * height / bgr.rows, height}, 0, 0, cv::INTER_NEAREST);
    return scaled;
  }

  cv::Mat compose(const sim::TabletopEnv& env, const sim::TabletopObservation& observation) {
    cv::Mat cameras, views;
    std::vector<cv::Mat> row;
    for (int c = 0; c < sim::TabletopCameras::kCount; ++c) {
      row.push_back(to_bgr(env.cameras().color(c), geometry::ChannelOrder::kRgb, kRowHeight));
    }
    cv::hconcat(row, cameras);
    row.clear();
    for (const geometry::RenderedView& view : builder_.build(observation.frames)) {
      row.push_back(to_bgr(view.rgb, rig_.channel_order, kRowHeight));
    }
    row.push_back(caption(env, cameras.cols - int(row.size()) * kRowHeight));
    cv::hconcat(row, views);
    cv::Mat frame;
    cv::vconcat(cameras, views, frame);
    return frame;
  }

  static cv::Mat caption(const sim::TabletopEnv& env, int width) {
    cv::Mat panel(kRowHeight, std::max(width, 1), CV_8UC3, cv::Scalar::all(255));
    const sim::TabletopState& s = env.task().state();
    char line[96];
    std::snprintf(line, sizeof line, "step %d (%.1f s)", s.steps, s.steps / sim::TabletopLayout::kControlRateHz);
    draw_text(panel, line, 8, 20);
    std::snprintf(line, sizeof line, "gripper %.2f %s", s.opening, s.holding ? "holding" : "");
    draw_text(panel, line, 8, 44);
    draw_text(panel, env.success() ? "cube on the pad" : "", 8, 68, cv::Scalar(40, 140, 40));
    draw_text(panel, "top: cameras; bottom: views", 8, kRowHeight - 16, cv::Scalar::all(110));
    return panel;
  }

  std::string path_;
  geometry::Rig rig_;
  geometry::ObservationBuilder builder_;
  cv::VideoWriter writer_;
};

}  // namespace remapdp::cli
