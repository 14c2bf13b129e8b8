// What the pictures share: axis ticks at 1, 2 or 5 times a power of ten, and their text.
#pragma once

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace remapdp::cli {

constexpr double kTextScale = 0.4;
const cv::Scalar kInk(40, 40, 40);

// About `target` round values covering [lo, hi], each a multiple of tick_step(lo, hi, target).
inline double tick_step(double lo, double hi, int target) {
  const double raw = std::max(hi - lo, 1e-9) / std::max(target, 1);
  const double power = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0}) {
    if (m * power >= raw) return m * power;
  }
  return 10 * power;
}
inline std::vector<double> ticks(double lo, double hi, int target) {
  const double step = tick_step(lo, hi, target);
  std::vector<double> values;
  for (double v = std::ceil(lo / step - 1e-9) * step; v <= hi + step * 1e-9; v += step) {
    values.push_back(std::fabs(v) < step * 1e-9 ? 0.0 : v);
  }
  return values;
}
// A tick's label with as many decimals as its step needs.
inline std::string tick_text(double value, double step) {
  const int decimals = std::max(0, int(std::ceil(-std::log10(step) - 1e-9)));
  char text[32];
  std::snprintf(text, sizeof text, "%.*f", decimals, value);
  return text;
}

inline cv::Size text_size(const std::string& text) {
  int baseline = 0;
  return cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, kTextScale, 1, &baseline);
}
// `text` with its left end at x and its vertical middle at y.
inline void draw_text(cv::Mat& picture, const std::string& text, int x, int y, const cv::Scalar& colour = kInk) {
  cv::putText(picture, text, {x, y + text_size(text).height / 2}, cv::FONT_HERSHEY_SIMPLEX, kTextScale, colour, 1,
              cv::LINE_AA);
}
inline void draw_text_centred(cv::Mat& picture, const std::string& text, int x, int y,
                              const cv::Scalar& colour = kInk) {
  draw_text(picture, text, x - text_size(text).width / 2, y, colour);
}
inline void draw_text_right(cv::Mat& picture, const std::string& text, int x, int y,
                            const cv::Scalar& colour = kInk) {
  draw_text(picture, text, x - text_size(text).width, y, colour);
}

}  // namespace remapdp::cli
