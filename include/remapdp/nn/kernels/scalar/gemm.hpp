// GEMM microkernels in plain C++: the reference of every tile shape (the tests' too), the kScalar
// ISA's tiles and the rounding of rows to bf16.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <type_traits>
#include <utility>

#include "remapdp/core/bf16.hpp"
#include "remapdp/core/isa.hpp"
#include "remapdp/nn/kernels/gemm_tile.hpp"

namespace remapdp::nn::kernels {

template <typename BType>
inline float widen(BType v) {
  if constexpr (std::is_same_v<BType, float>) return v;
  else return bf16_to_float(v);
}

// The scalar reference for any tile shape: plain loops, used by the kScalar ISA and by the tests.
template <typename BType>
void microkernel_reference(const MicroTile& t, int nr) {
  const BType* b = static_cast<const BType*>(t.b);
  for (int i = 0; i < t.m; ++i) {
    float* c = t.c + static_cast<std::size_t>(i) * t.ldc;
    const float* a = static_cast<const float*>(t.a) + static_cast<std::size_t>(i) * t.lda;
    for (int j = 0; j < t.n; ++j) {
      float acc = t.accumulate ? c[j] : 0.0f;
      const std::size_t column = packed_column<BType>(static_cast<std::size_t>(j), static_cast<std::size_t>(nr));
      for (std::size_t k = 0; k < t.kc; ++k) acc += a[k] * widen(b[k * static_cast<std::size_t>(nr) + column]);
      c[j] = t.bias != nullptr ? acc + t.bias[j] : acc;
    }
  }
}

// The reference of the bf16-dot layout: A and B bfloat16, B's k-pairs interleaved per column
// (element (k, j) at ((k / 2) * nr + j) * 2 + k % 2), kc even; sums in float32.
inline void microkernel_reference_bf16_dot(const MicroTile& t, int nr) {
  const std::uint16_t* b = static_cast<const std::uint16_t*>(t.b);
  for (int i = 0; i < t.m; ++i) {
    float* c = t.c + static_cast<std::size_t>(i) * t.ldc;
    const std::uint16_t* a = static_cast<const std::uint16_t*>(t.a) + static_cast<std::size_t>(i) * t.lda;
    for (int j = 0; j < t.n; ++j) {
      float acc = t.accumulate ? c[j] : 0.0f;
      for (std::size_t k = 0; k < t.kc; ++k)
        acc += bf16_to_float(a[k]) * bf16_to_float(b[((k / 2) * static_cast<std::size_t>(nr) + j) * 2 + k % 2]);
      c[j] = t.bias != nullptr ? acc + t.bias[j] : acc;
    }
  }
}

template <typename BType>
void microkernel_scalar(const MicroTile& t) {
  microkernel_reference<BType>(t, tile_shape(Isa::kScalar).nr);
}

// dst[0:n] = src[0:n] rounded to bfloat16 (to nearest even), then a zero if n is odd (even pairs).
inline void round_row_to_bf16_scalar(const float* src, std::size_t n, std::uint16_t* dst) {
  for (std::size_t i = 0; i < n; ++i) dst[i] = float_to_bf16(src[i]);
  if (n % 2 != 0) dst[n] = 0;
}

template <typename BType, std::size_t... Rows>
constexpr std::array<Microkernel, sizeof...(Rows)> scalar_table(std::index_sequence<Rows...>) {
  return {(static_cast<void>(Rows), Microkernel{&microkernel_scalar<BType>})...};
}

}  // namespace remapdp::nn::kernels
