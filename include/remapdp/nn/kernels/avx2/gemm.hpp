// GEMM microkernels on AVX2 + FMA: 6 x 16 tiles.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <utility>

#include "remapdp/core/isa.hpp"
#include "remapdp/nn/kernels/gemm_tile.hpp"

#if defined(REMAPDP_X86)

namespace remapdp::nn::kernels {

REMAPDP_X86_KERNELS_BEGIN

// One packed row of 16 columns as two 8-lane halves; a bf16 row's pairs (packed_column) split by a
// shift and an AND, where two 16-byte loads each took a zero-extension and a shift.
REMAPDP_TARGET_AVX2 inline void load16_avx2(const float* p, __m256& low, __m256& high) {
  low = _mm256_loadu_ps(p);
  high = _mm256_loadu_ps(p + 8);
}

REMAPDP_TARGET_AVX2 inline void load16_avx2(const std::uint16_t* p, __m256& low, __m256& high) {
  const __m256i pairs = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p));
  low = _mm256_castsi256_ps(_mm256_slli_epi32(pairs, 16));
  high = _mm256_castsi256_ps(_mm256_and_si256(pairs, _mm256_set1_epi32(static_cast<int>(0xffff0000u))));
}

// Lane mask for columns [base, base + 8) of a tile n wide.
REMAPDP_TARGET_AVX2 inline __m256i lane_mask_avx2(int n, int base) {
  const __m256i lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  return _mm256_cmpgt_epi32(_mm256_set1_epi32(n - base), lanes);
}

// AVX2 + FMA: M (<= 6) rows x 16 columns in 2M ymm accumulators.
template <int M, typename BType>
REMAPDP_TARGET_AVX2 void microkernel_avx2(const MicroTile& t) {
  constexpr int kNr = 16;
  const __m256i mask0 = lane_mask_avx2(t.n, 0);
  const __m256i mask1 = lane_mask_avx2(t.n, 8);
  __m256 acc0[M];
  __m256 acc1[M];
#pragma GCC unroll 6
  for (int i = 0; i < M; ++i) {
    acc0[i] = _mm256_setzero_ps();
    acc1[i] = _mm256_setzero_ps();
  }
  const BType* b = static_cast<const BType*>(t.b);
  for (std::size_t k = 0; k < t.kc; ++k) {
    __m256 b0;
    __m256 b1;
    load16_avx2(b + k * kNr, b0, b1);
#pragma GCC unroll 6
    for (int i = 0; i < M; ++i) {
      const __m256 ai = _mm256_broadcast_ss(static_cast<const float*>(t.a) + static_cast<std::size_t>(i) * t.lda + k);
      acc0[i] = _mm256_fmadd_ps(ai, b0, acc0[i]);
      acc1[i] = _mm256_fmadd_ps(ai, b1, acc1[i]);
    }
  }
  __m256 bias0 = _mm256_setzero_ps();
  __m256 bias1 = _mm256_setzero_ps();
  if (t.bias != nullptr) {
    bias0 = _mm256_maskload_ps(t.bias, mask0);
    bias1 = _mm256_maskload_ps(t.bias + 8, mask1);
  }
  // Full tiles store unmasked: vmaskmovps stores are slow on AMD's Zen cores (vector_math.hpp).
  const bool full = t.n == kNr;
#pragma GCC unroll 6
  for (int i = 0; i < M; ++i) {
    float* c = t.c + static_cast<std::size_t>(i) * t.ldc;
    __m256 r0 = acc0[i];
    __m256 r1 = acc1[i];
    if (t.accumulate) {
      r0 = _mm256_add_ps(_mm256_maskload_ps(c, mask0), r0);
      r1 = _mm256_add_ps(_mm256_maskload_ps(c + 8, mask1), r1);
    }
    if (t.bias != nullptr) {
      r0 = _mm256_add_ps(r0, bias0);
      r1 = _mm256_add_ps(r1, bias1);
    }
    if (full) {
      _mm256_storeu_ps(c, r0);
      _mm256_storeu_ps(c + 8, r1);
    } else {
      _mm256_maskstore_ps(c, mask0, r0);
      _mm256_maskstore_ps(c + 8, mask1, r1);
    }
  }
}

template <typename BType, std::size_t... Rows>
constexpr std::array<Microkernel, sizeof...(Rows)> avx2_table(std::index_sequence<Rows...>) {
  return {&microkernel_avx2<static_cast<int>(Rows) + 1, BType>...};
}

REMAPDP_X86_KERNELS_END

}  // namespace remapdp::nn::kernels

#endif  // REMAPDP_X86
