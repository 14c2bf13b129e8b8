// Conv1d microkernels in plain C++: the kScalar ISA's, and the reference the SIMD ones match.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "remapdp/nn/kernels/conv1d_microkernels.hpp"

namespace remapdp::nn::conv1d_detail {

inline float widen(float w) { return w; }
inline float widen(std::uint16_t w) {
  const std::uint32_t bits = std::uint32_t{w} << 16;
  float f;
  std::memcpy(&f, &bits, sizeof f);
  return f;
}

template <typename Taps, int Chunk, int NB, typename W>
void microkernel_scalar(const void* weights, std::size_t interleave, const float* x_begin, std::size_t in_channels,
                        std::size_t x_stride, float* out) {
  constexpr int K = Taps::kTaps;
  const std::size_t tap_step = interleave * kLanes;
  for (int b = 0; b < NB; ++b) {
    const W* w = static_cast<const W*>(weights) + b * kLanes;
    const float* x = x_begin;
    float acc[Chunk][kLanes] = {};
    for (std::size_t i = 0; i < in_channels; ++i, w += K * tap_step, x += x_stride) {
      for (int k = 0; k < K; ++k) {
        for (int c = 0; c < Chunk; ++c) {
          const int p = input_of<Taps, Chunk>(c, k);
          if (p < 0) continue;
          for (int lane = 0; lane < kLanes; ++lane) {
            acc[c][lane] = std::fma(widen(w[k * tap_step + lane]), x[p], acc[c][lane]);
          }
        }
      }
    }
    std::memcpy(out + b * Chunk * kLanes, acc, sizeof acc);
  }
}

}  // namespace remapdp::nn::conv1d_detail
