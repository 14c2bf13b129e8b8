// Conv1d microkernels on AVX2 + FMA: each block of 16 output channels as two 8-lane halves.
#pragma once

#include <cstddef>
#include <cstdint>
#include <utility>

#include "remapdp/core/isa.hpp"
#include "remapdp/nn/kernels/conv1d_microkernels.hpp"

#if defined(REMAPDP_X86)

namespace remapdp::nn::conv1d_detail {

REMAPDP_TARGET_AVX2 REMAPDP_CONV1D_INLINE __m256 load8(const float* w) { return _mm256_loadu_ps(w); }

REMAPDP_TARGET_AVX2 REMAPDP_CONV1D_INLINE __m256 load8(const std::uint16_t* w) {
  const __m128i half = _mm_loadu_si128(reinterpret_cast<const __m128i*>(w));
  return _mm256_castsi256_ps(_mm256_slli_epi32(_mm256_cvtepu16_epi32(half), 16));
}

// An AVX2 pass over NB blocks runs over 8-lane vectors V: with Halves 2, both halves of every
// block (V is half V % 2 of block V / 2); with Halves 1, one half of each (the one the weight
// pointer starts at). weight_offset: where V starts in a row of the group; accumulator: the index
// of V's sum for chunk output C, such that storing sum j at out + 8 j (Halves 2) or out + 16 j
// (Halves 1, out at the half) fills out[(b * Chunk + c) * 16 + lane].
template <int Halves, int Chunk>
struct Avx2Vectors {
  static constexpr int weight_offset(int v) { return (v / Halves) * kLanes + (v % Halves) * 8; }
  static constexpr int accumulator(int v, int c) { return ((v / Halves) * Chunk + c) * Halves + v % Halves; }
};

template <typename Vectors, int P, int C, int... Vs>
REMAPDP_TARGET_AVX2 REMAPDP_CONV1D_INLINE void position_avx2(__m256* acc, const __m256* wk, const float* x,
                                                             std::integer_sequence<int, Vs...>) {
  if constexpr (P >= 0) {
    const __m256 xp = _mm256_set1_ps(x[P]);
    ((acc[Vectors::accumulator(Vs, C)] = _mm256_fmadd_ps(wk[Vs], xp, acc[Vectors::accumulator(Vs, C)])), ...);
  }
}

template <typename Taps, int Chunk, typename Vectors, int K, typename W, int... Vs, int... Cs>
REMAPDP_TARGET_AVX2 REMAPDP_CONV1D_INLINE void tap_avx2(__m256* acc, const W* w, std::size_t tap_step,
                                                        const float* x, std::integer_sequence<int, Vs...> vectors,
                                                        std::integer_sequence<int, Cs...>) {
  (prefetch_ahead(w + K * tap_step + Vectors::weight_offset(Vs)), ...);
  const __m256 wk[] = {load8(w + K * tap_step + Vectors::weight_offset(Vs))...};
  (position_avx2<Vectors, input_of<Taps, Chunk>(Cs, K), Cs>(acc, wk, x, vectors), ...);
}

template <typename Taps, int Chunk, typename Vectors, typename W, int... Ks, typename VectorIndices>
REMAPDP_TARGET_AVX2 REMAPDP_CONV1D_INLINE void channels_avx2(__m256* acc, const W* w, std::size_t tap_step,
                                                             const float* x, std::size_t in_channels,
                                                             std::size_t x_stride, std::integer_sequence<int, Ks...>,
                                                             VectorIndices vectors) {
  for (std::size_t i = 0; i < in_channels; ++i, w += sizeof...(Ks) * tap_step, x += x_stride) {
    (tap_avx2<Taps, Chunk, Vectors, Ks>(acc, w, tap_step, x, vectors, std::make_integer_sequence<int, Chunk>()),
     ...);
  }
}

// NB blocks in Halves passes of 8-lane vectors, each pass summing over all input channels into
// Halves * NB * Chunk <= 8 accumulators (with the weight vectors and a broadcast, 16 registers).
// Not inlined: inlined into the loop over halves, GCC 12 spilled an accumulator in the channel loop.
template <typename Taps, int Chunk, int NB, int Halves, typename W>
REMAPDP_TARGET_AVX2 __attribute__((noinline)) void pass_avx2(const W* w, std::size_t tap_step, const float* x,
                                                             std::size_t in_channels, std::size_t x_stride,
                                                             float* out, std::size_t out_stride) {
  constexpr int kVectors = Halves * NB;
  __m256 acc[kVectors * Chunk];
  for (int c = 0; c < kVectors * Chunk; ++c) acc[c] = _mm256_setzero_ps();
  channels_avx2<Taps, Chunk, Avx2Vectors<Halves, Chunk>>(acc, w, tap_step, x, in_channels, x_stride,
                                                         std::make_integer_sequence<int, Taps::kTaps>(),
                                                         std::make_integer_sequence<int, kVectors>());
  for (int c = 0; c < kVectors * Chunk; ++c) _mm256_storeu_ps(out + c * out_stride, acc[c]);
}

// Chunks of up to 4 outputs per block (NB * Chunk <= 4) sum both halves of their blocks in one
// pass over the weights, a single stream from memory. Longer chunks need 8 accumulators per half,
// so the two halves of a block are two passes (the second reads the block's weights from cache).
template <typename Taps, int Chunk, int NB, typename W>
REMAPDP_TARGET_AVX2 void microkernel_avx2(const void* weights, std::size_t interleave, const float* x,
                                          std::size_t in_channels, std::size_t x_stride, float* out) {
  const W* w = static_cast<const W*>(weights);
  const std::size_t tap_step = interleave * kLanes;
  if constexpr (NB * Chunk <= 4) {
    pass_avx2<Taps, Chunk, NB, 2>(w, tap_step, x, in_channels, x_stride, out, 8);
  } else {
    for (int half = 0; half < 2; ++half)
      pass_avx2<Taps, Chunk, NB, 1>(w + half * 8, tap_step, x, in_channels, x_stride, out + half * 8, kLanes);
  }
}

}  // namespace remapdp::nn::conv1d_detail

#endif  // REMAPDP_X86
