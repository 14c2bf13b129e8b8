// Helpers of the nn tests: golden .npy files from REMAPDP_TEST_DATA and max-abs comparisons.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "../support/test_support.hpp"
#include "remapdp/io/npy.hpp"
#include "remapdp/nn/tensor.hpp"

namespace remapdp::nn::test {

using remapdp::test::test_data;

// A float32 golden array with its shape.
struct Golden {
  std::vector<float> values;
  std::vector<std::size_t> shape;
  ConstMatrixRef matrix() const {
    const std::size_t cols = shape.empty() ? 1 : shape.back();
    return ConstMatrixRef(values.data(), values.size() / cols, cols);
  }
};
inline Golden load(const std::string& path) {
  const io::NpyArray array = io::read_npy(path);
  return Golden{array.to_vector<float>(path), array.shape};
}

inline float max_abs(const float* v, std::size_t n) {
  float m = 0.0f;
  for (std::size_t i = 0; i < n; ++i) m = std::max(m, std::abs(v[i]));
  return m;
}

// max |got - want| / max |want|: the parity measure of the issue ("relative to output scale").
inline double scaled_max_diff(ConstMatrixRef got, const Golden& want) {
  EXPECT_EQ(got.rows * got.cols, want.values.size());
  double diff = 0.0;
  for (std::size_t r = 0; r < got.rows; ++r)
    for (std::size_t c = 0; c < got.cols; ++c)
      diff = std::max(diff, double(std::abs(got(r, c) - want.values[r * got.cols + c])));
  return diff / std::max(1e-30f, max_abs(want.values.data(), want.values.size()));
}

}  // namespace remapdp::nn::test
