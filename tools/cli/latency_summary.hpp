// The mean and the largest of a stage's latency over the steps of a run, as the commands report it.
#pragma once

#include <algorithm>
#include <cstddef>

#include <nlohmann/json.hpp>

namespace remapdp::cli {

class LatencySummary {
 public:
  void add(double ms) { sum_ += ms, max_ = std::max(max_, ms), ++n_; }
  double mean() const { return n_ ? sum_ / double(n_) : 0.0; }
  double max() const { return max_; }
  nlohmann::json json() const { return {{"mean_ms", mean()}, {"max_ms", max()}}; }

 private:
  double sum_ = 0, max_ = 0;
  std::size_t n_ = 0;
};

}  // namespace remapdp::cli
