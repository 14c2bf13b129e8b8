// Conv1d microkernels on AVX-512: a block of 16 output channels per register, f32 or bf16 weights.
#pragma once

#include <cstddef>
#include <cstdint>
#include <utility>

#include "remapdp/core/isa.hpp"
#include "remapdp/nn/kernels/conv1d_microkernels.hpp"

#if defined(REMAPDP_X86)

namespace remapdp::nn::conv1d_detail {

REMAPDP_TARGET_AVX512 REMAPDP_CONV1D_INLINE __m512 load16(const float* w) { return _mm512_loadu_ps(w); }

REMAPDP_TARGET_AVX512 REMAPDP_CONV1D_INLINE __m512 load16(const std::uint16_t* w) {
  const __m256i half = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(w));
  // The maskz forms: GCC 12 warns about the undefined source operand of the unmasked ones.
  const __m512i wide = _mm512_maskz_cvtepu16_epi32(__mmask16(0xffff), half);
  return _mm512_castsi512_ps(_mm512_maskz_slli_epi32(__mmask16(0xffff), wide, 16));
}

// One (tap, chunk output) pair: broadcast its input once, one FMA per block.
template <int Chunk, int P, int C, int... Bs>
REMAPDP_TARGET_AVX512 REMAPDP_CONV1D_INLINE void position_avx512(__m512* acc, const __m512* wk, const float* x,
                                                                  std::integer_sequence<int, Bs...>) {
  if constexpr (P >= 0) {
    const __m512 xp = _mm512_set1_ps(x[P]);
    ((acc[Bs * Chunk + C] = _mm512_fmadd_ps(wk[Bs], xp, acc[Bs * Chunk + C])), ...);
  }
}

template <typename Taps, int Chunk, int K, typename W, int... Bs, int... Cs>
REMAPDP_TARGET_AVX512 REMAPDP_CONV1D_INLINE void tap_avx512(__m512* acc, const W* w, std::size_t tap_step,
                                                             const float* x, std::integer_sequence<int, Bs...> blocks,
                                                             std::integer_sequence<int, Cs...>) {
  (prefetch_ahead(w + K * tap_step + Bs * kLanes), ...);
  const __m512 wk[] = {load16(w + K * tap_step + Bs * kLanes)...};
  (position_avx512<Chunk, input_of<Taps, Chunk>(Cs, K), Cs>(acc, wk, x, blocks), ...);
}

template <typename Taps, int Chunk, typename W, int... Ks, typename Blocks>
REMAPDP_TARGET_AVX512 REMAPDP_CONV1D_INLINE void channels_avx512(__m512* acc, const W* w, std::size_t tap_step,
                                                                  const float* x, std::size_t in_channels,
                                                                  std::size_t x_stride,
                                                                  std::integer_sequence<int, Ks...>,
                                                                  Blocks blocks) {
  for (std::size_t i = 0; i < in_channels; ++i, w += sizeof...(Ks) * tap_step, x += x_stride) {
    (tap_avx512<Taps, Chunk, Ks>(acc, w, tap_step, x, blocks, std::make_integer_sequence<int, Chunk>()), ...);
  }
}

// NB * Chunk <= 16 accumulators, plus NB weight vectors and a broadcast, in 32 registers.
template <typename Taps, int Chunk, int NB, typename W>
REMAPDP_TARGET_AVX512 REMAPDP_TUNE_AVX512 void microkernel_avx512(const void* weights, std::size_t interleave,
                                                                   const float* x, std::size_t in_channels,
                                                                   std::size_t x_stride, float* out) {
  __m512 acc[NB * Chunk];
  for (int c = 0; c < NB * Chunk; ++c) acc[c] = _mm512_setzero_ps();
  channels_avx512<Taps, Chunk>(acc, static_cast<const W*>(weights), interleave * kLanes, x, in_channels, x_stride,
                               std::make_integer_sequence<int, Taps::kTaps>(), std::make_integer_sequence<int, NB>());
  for (int c = 0; c < NB * Chunk; ++c) _mm512_storeu_ps(out + c * kLanes, acc[c]);
}

}  // namespace remapdp::nn::conv1d_detail

#endif  // REMAPDP_X86
