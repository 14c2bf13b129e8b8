// Mish after GroupNorm's scale and shift in plain C++: the kScalar ISA's, and the reference.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>

namespace remapdp::nn::conv1d_detail {

// Above 20, tanh(softplus(x)) is 1 in float32; clamping also keeps n finite.
inline constexpr float kMishLinearFrom = 20.0f;

inline float mish_scalar(float x) {
  const float e = std::exp(std::min(x, kMishLinearFrom));
  const float n = e * (e + 2.0f);
  return x * (n / (n + 2.0f));
}

inline void scale_shift_mish_scalar(float* x, std::size_t rows, std::size_t stride, std::size_t width,
                                    const float* scale, const float* shift) {
  for (std::size_t r = 0; r < rows; ++r, x += stride) {
    for (std::size_t c = 0; c < width; ++c) {
      const float v = x[c] * scale[c];
      x[c] = mish_scalar(v + shift[c]);
    }
  }
}

}  // namespace remapdp::nn::conv1d_detail
