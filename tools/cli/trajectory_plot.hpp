// The action chunk as a plot people read: each action dimension over the horizon, with axes, ticks,
// a legend of dimension names and the time in control steps (and seconds when the rate is known).
#pragma once

#include <algorithm>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "plot_axes.hpp"
#include "remapdp/core/error.hpp"
#include "remapdp/policy.hpp"

namespace remapdp::cli {

// The plot's words, from the model config's optional "action_names" and "control_rate_hz"
// (docs/model-config.md): a0, a1, ... and steps only when it has none.
struct TrajectoryLabels {
  std::vector<std::string> dimensions;
  std::optional<double> control_rate_hz;

  static TrajectoryLabels from_config(const nlohmann::json& model, int action_dim) {
    TrajectoryLabels labels;
    if (model.contains("action_names")) {
      const nlohmann::json& names = model["action_names"];
      require(names.is_array() && names.size() == std::size_t(action_dim) &&
                  std::all_of(names.begin(), names.end(), [](const nlohmann::json& n) { return n.is_string(); }),
              "model config: \"action_names\" must hold ", action_dim, " strings, got ", names.dump());
      for (const nlohmann::json& name : names) labels.dimensions.push_back(name.get<std::string>());
    } else {
      for (int d = 0; d < action_dim; ++d) labels.dimensions.push_back("a" + std::to_string(d));
    }
    if (model.contains("control_rate_hz")) {
      const nlohmann::json& rate = model["control_rate_hz"];
      require(rate.is_number() && rate.get<double>() > 0, "model config: \"control_rate_hz\" must be a positive ",
              "number, got ", rate.dump());
      labels.control_rate_hz = rate.get<double>();
    }
    return labels;
  }
};

namespace detail {

inline cv::Scalar dimension_colour(int d, int dims) {
  cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar(180 * d / std::max(dims, 1), 220, 200)), bgr;
  cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
  const cv::Vec3b c = bgr.at<cv::Vec3b>(0, 0);
  return {double(c[0]), double(c[1]), double(c[2])};
}

constexpr int kLegendRow = 16;

inline int legend_column_width(const std::vector<std::string>& names) {
  int width = 0;
  for (const std::string& name : names) width = std::max(width, text_size(name).width + 26);
  return width;
}
inline int legend_width(const std::vector<std::string>& names, int plot_height) {
  const int rows = std::max(1, plot_height / kLegendRow);
  return (int(names.size()) + rows - 1) / rows * legend_column_width(names);
}

// Swatch and name per dimension, in as many columns as the plot's height needs, from x = left.
inline void draw_legend(cv::Mat& picture, const std::vector<std::string>& names, int left, int top, int bottom) {
  const int row = kLegendRow, rows = std::max(1, (bottom - top) / row), column_width = legend_column_width(names);
  for (std::size_t d = 0; d < names.size(); ++d) {
    const int x = left + int(d) / rows * column_width, y = top + int(d) % rows * row + row / 2;
    cv::line(picture, {x, y}, {x + 16, y}, dimension_colour(int(d), int(names.size())), 2, cv::LINE_AA);
    draw_text(picture, names[d], x + 20, y);
  }
}

}  // namespace detail

// A shaded band over rows [first, last] of a plot, with its label.
struct SeriesBand {
  int first = 0, last = 0;
  std::string label;
};

// Rows of values over time, one line per dimension; the time axis in control steps from 0.
struct SeriesPlot {
  const std::vector<float>& values;  // rows x dims
  int rows = 0, dims = 0;
  std::string title;
  std::optional<SeriesBand> band;
};

inline cv::Mat series_picture(const SeriesPlot& plot, const TrajectoryLabels& labels) {
  require(plot.rows >= 1 && plot.dims >= 1 && plot.values.size() == std::size_t(plot.rows) * std::size_t(plot.dims),
          "plot: ", plot.values.size(), " values are not ", plot.rows, " rows of ", plot.dims);
  const int plot_w = 560, plot_h = 300, left = 70, top = 30, bottom = labels.control_rate_hz ? 80 : 60;
  const int legend_w = detail::legend_width(labels.dimensions, plot_h);
  cv::Mat picture(top + plot_h + bottom, left + plot_w + 20 + legend_w + 10, CV_8UC3, cv::Scalar::all(255));
  const int last = std::max(1, plot.rows - 1);
  const auto x_of = [&](double t) { return left + int(t * plot_w / last); };

  const auto [lo, hi] = std::minmax_element(plot.values.begin(), plot.values.end());
  const double pad = std::max(0.05 * (*hi - *lo), 1e-3);
  const double y_lo = *lo - pad, y_hi = *hi + pad;
  const auto y_of = [&](double v) { return top + plot_h - int((v - y_lo) / (y_hi - y_lo) * plot_h); };

  if (plot.band) {
    cv::rectangle(picture, {x_of(plot.band->first), top}, {x_of(plot.band->last), top + plot_h},
                  cv::Scalar(225, 240, 225), cv::FILLED);
    draw_text_centred(picture, plot.band->label, (x_of(plot.band->first) + x_of(plot.band->last)) / 2, top + 10);
  }

  const double y_step = tick_step(y_lo, y_hi, 8);
  for (double v : ticks(y_lo, y_hi, 8)) {
    cv::line(picture, {left - 4, y_of(v)}, {left + plot_w, y_of(v)}, cv::Scalar::all(225), 1);
    draw_text_right(picture, tick_text(v, y_step), left - 7, y_of(v));
  }
  const double t_step = tick_step(0, last, 8);
  for (double t : ticks(0, last, 8)) {
    cv::line(picture, {x_of(t), top + plot_h}, {x_of(t), top + plot_h + 4}, kInk, 1);
    draw_text_centred(picture, tick_text(t, std::max(t_step, 1.0)), x_of(t), top + plot_h + 14);
    if (labels.control_rate_hz) {
      draw_text_centred(picture, tick_text(t / *labels.control_rate_hz, t_step / *labels.control_rate_hz), x_of(t),
                        top + plot_h + 32, cv::Scalar::all(110));
    }
  }
  cv::rectangle(picture, {left, top}, {left + plot_w, top + plot_h}, kInk, 1);
  const std::string time_axis =
      labels.control_rate_hz
          ? "time: control steps (black), seconds at " + tick_text(*labels.control_rate_hz, 0.1) + " Hz (grey)"
          : "time: control steps (the model config gives no control_rate_hz)";
  draw_text_centred(picture, time_axis, left + plot_w / 2, top + plot_h + bottom - 14);
  draw_text(picture, plot.title, left, top - 14);

  const auto value = [&](int t, int d) { return plot.values[std::size_t(t) * std::size_t(plot.dims) + std::size_t(d)]; };
  for (int d = 0; d < plot.dims; ++d) {
    const cv::Scalar colour = detail::dimension_colour(d, plot.dims);
    for (int t = 1; t < plot.rows; ++t) {
      cv::line(picture, {x_of(t - 1), y_of(value(t - 1, d))}, {x_of(t), y_of(value(t, d))}, colour, 2, cv::LINE_AA);
    }
  }
  detail::draw_legend(picture, labels.dimensions, left + plot_w + 20, top, top + plot_h);
  return picture;
}

// The horizon's action dimensions over time; the executed steps on a shaded band.
inline cv::Mat trajectory_picture(const ActionChunk& chunk, int n_obs_steps, const TrajectoryLabels& labels) {
  return series_picture({chunk.trajectory, chunk.horizon, chunk.action_dim,
                         "action (the training data's units), horizon of " + std::to_string(chunk.horizon) + " steps",
                         SeriesBand{n_obs_steps - 1, n_obs_steps - 2 + chunk.n_action_steps, "executed"}},
                        labels);
}

}  // namespace remapdp::cli
