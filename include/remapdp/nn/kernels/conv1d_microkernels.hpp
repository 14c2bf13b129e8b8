// Conv1d microkernels: NB blocks of 16 output channels x a chunk of output positions, per ISA.
//
// Packed weights hold, per group of G blocks of 16 output channels, [in_channel][tap][G][16 lanes]:
// a group is one linear read, and each weight vector is used for every position of the chunk while
// it is in a register. Inputs are channel-major and zero-padded ([in_channel][padded position]).
// NB <= G blocks of a group run side by side, so that short chunks still have 16 independent
// accumulator chains in flight (a fused multiply-add has 4 cycles of latency) while the weights
// stay one sequential stream (several streams read slower). Every output lane sums its terms in the same order
// on every ISA and for every NB (input channel, then tap, one fused multiply-add each), so the
// AVX-512, AVX2 and scalar variants give bit-identical results.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <utility>

#include "remapdp/core/isa.hpp"

namespace remapdp::nn::conv1d_detail {

inline constexpr int kLanes = 16;  // output channels per packed block
// Weights are read once per step, so each vector is prefetched this far ahead of its load, past
// the caches (non-temporal): the hardware prefetcher alone left a thread at about half of its
// read bandwidth (docs/benchmarks.md).
inline constexpr int kPrefetchBytes = 4096;

// Conv1d with K taps and stride S over an input padded by the conv's padding: output position l
// (within a chunk) reads padded positions S*l + k; a chunk of C outputs reads S*(C-1) + K of them.
template <int K, int S>
struct ConvTaps {
  static constexpr int kTaps = K;
  static constexpr int inputs(int chunk) { return S * (chunk - 1) + K; }
  static constexpr int output(int p, int k, int chunk) {
    const int d = p - k;
    return d >= 0 && d % S == 0 && d / S < chunk ? d / S : -1;
  }
  static constexpr int first_input(int first_output) { return S * first_output; }
};

// ConvTranspose1d(kernel 4, stride 2, padding 1) over an input padded by one zero on each side:
// output m = 2 l - 1 + k, so an even-aligned chunk of C outputs starting at m0 reads padded
// positions m0 / 2 .. m0 / 2 + C / 2 + 1, and padded position p feeds chunk output 2 p + k - 3.
struct UpsampleTaps {
  static constexpr int kTaps = 4;
  static constexpr int inputs(int chunk) { return chunk / 2 + 2; }
  static constexpr int output(int p, int k, int chunk) {
    const int m = 2 * p + k - 3;
    return m >= 0 && m < chunk ? m : -1;
  }
  static constexpr int first_input(int first_output) { return first_output / 2; }
};

// For NB blocks b of a group interleaving G: out[(b * Chunk + c) * 16 + lane] = sum over i, k, p of
// w[i][k][b][lane] * x[i * x_stride + p] where Taps::output(p, k, Chunk) == c. `w` points at block 0
// of the group's first row; the weights are float or std::uint16_t (bfloat16 bits).
using Microkernel = void (*)(const void* w, std::size_t interleave, const float* x, std::size_t in_channels,
                             std::size_t x_stride, float* out);
// The bf16-dot form: weights [pair of input channels][tap][G][16 lanes][2] and inputs as bf16
// pairs, [pair][padded position] (channel 2j in the low half), summed by vdpbf16ps.
using DotMicrokernel = void (*)(const void* w, std::size_t interleave, const std::uint32_t* x,
                                std::size_t in_pairs, std::size_t x_stride, float* out);

inline float widen(float w) { return w; }
inline float widen(std::uint16_t w) {
  const std::uint32_t bits = std::uint32_t{w} << 16;
  float f;
  std::memcpy(&f, &bits, sizeof f);
  return f;
}

// Input position p that tap k of chunk output c reads (the inverse of Taps::output).
template <typename Taps, int Chunk>
constexpr int input_of(int c, int k) {
  for (int p = 0; p < Taps::inputs(Chunk); ++p) {
    if (Taps::output(p, k, Chunk) == c) return p;
  }
  return -1;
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

#if defined(REMAPDP_X86)

#define REMAPDP_CONV1D_INLINE inline __attribute__((always_inline))

// The loops over taps, positions and blocks are unrolled at compile time (index sequences), so
// each accumulator stays in a register and taps that feed no output of the chunk cost nothing.
REMAPDP_TARGET_AVX512 REMAPDP_CONV1D_INLINE __m512 load16(const float* w) { return _mm512_loadu_ps(w); }
REMAPDP_TARGET_AVX512 REMAPDP_CONV1D_INLINE __m512 load16(const std::uint16_t* w) {
  const __m256i half = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(w));
  // The maskz forms: GCC 12 warns about the undefined source operand of the unmasked ones.
  const __m512i wide = _mm512_maskz_cvtepu16_epi32(__mmask16(0xffff), half);
  return _mm512_castsi512_ps(_mm512_maskz_slli_epi32(__mmask16(0xffff), wide, 16));
}
REMAPDP_TARGET_AVX2 REMAPDP_CONV1D_INLINE __m256 load8(const float* w) { return _mm256_loadu_ps(w); }
REMAPDP_TARGET_AVX2 REMAPDP_CONV1D_INLINE __m256 load8(const std::uint16_t* w) {
  const __m128i half = _mm_loadu_si128(reinterpret_cast<const __m128i*>(w));
  return _mm256_castsi256_ps(_mm256_slli_epi32(_mm256_cvtepu16_epi32(half), 16));
}

template <typename W>
REMAPDP_CONV1D_INLINE void prefetch_ahead(const W* w) {
  _mm_prefetch(reinterpret_cast<const char*>(w) + kPrefetchBytes, _MM_HINT_NTA);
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

template <typename Taps, int Chunk, int K, typename W, int... Bs, int... Cs>
REMAPDP_TARGET_AVX512 REMAPDP_CONV1D_INLINE void tap_avx512(__m512* acc, const W* w, std::size_t tap_step,
                                                             const float* x, std::integer_sequence<int, Bs...> blocks,
                                                             std::integer_sequence<int, Cs...>) {
  (prefetch_ahead(w + K * tap_step + Bs * kLanes), ...);
  const __m512 wk[] = {load16(w + K * tap_step + Bs * kLanes)...};
  (position_avx512<Chunk, input_of<Taps, Chunk>(Cs, K), Cs>(acc, wk, x, blocks), ...);
}
template <typename Taps, int Chunk, typename Vectors, int K, typename W, int... Vs, int... Cs>
REMAPDP_TARGET_AVX2 REMAPDP_CONV1D_INLINE void tap_avx2(__m256* acc, const W* w, std::size_t tap_step,
                                                        const float* x, std::integer_sequence<int, Vs...> vectors,
                                                        std::integer_sequence<int, Cs...>) {
  (prefetch_ahead(w + K * tap_step + Vectors::weight_offset(Vs)), ...);
  const __m256 wk[] = {load8(w + K * tap_step + Vectors::weight_offset(Vs))...};
  (position_avx2<Vectors, input_of<Taps, Chunk>(Cs, K), Cs>(acc, wk, x, vectors), ...);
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

// NB * Chunk <= 16 accumulators, plus NB weight vectors and a broadcast, in 32 registers.
template <typename Taps, int Chunk, int NB, typename W>
REMAPDP_TARGET_AVX512 void microkernel_avx512(const void* weights, std::size_t interleave, const float* x,
                                               std::size_t in_channels, std::size_t x_stride, float* out) {
  __m512 acc[NB * Chunk];
  for (int c = 0; c < NB * Chunk; ++c) acc[c] = _mm512_setzero_ps();
  channels_avx512<Taps, Chunk>(acc, static_cast<const W*>(weights), interleave * kLanes, x, in_channels, x_stride,
                               std::make_integer_sequence<int, Taps::kTaps>(), std::make_integer_sequence<int, NB>());
  for (int c = 0; c < NB * Chunk; ++c) _mm512_storeu_ps(out + c * kLanes, acc[c]);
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

// bf16-dot: one vdpbf16ps adds two input channels' products per lane, so a weight vector holds
// 16 lanes x 2 channels and each (tap, chunk output) broadcasts one pair of inputs.
template <int Chunk, int P, int C, int... Bs>
REMAPDP_TARGET_AVX512_BF16 REMAPDP_CONV1D_INLINE void position_dot(__m512* acc, const __m512bh* wk,
                                                                    const std::uint32_t* x,
                                                                    std::integer_sequence<int, Bs...>) {
  if constexpr (P >= 0) {
    const __m512bh xp = reinterpret_cast<__m512bh>(_mm512_set1_epi32(std::int32_t(x[P])));
    ((acc[Bs * Chunk + C] = _mm512_dpbf16_ps(acc[Bs * Chunk + C], wk[Bs], xp)), ...);
  }
}

template <typename Taps, int Chunk, int K, int... Bs, int... Cs>
REMAPDP_TARGET_AVX512_BF16 REMAPDP_CONV1D_INLINE void tap_dot(__m512* acc, const std::uint16_t* w,
                                                               std::size_t tap_step, const std::uint32_t* x,
                                                               std::integer_sequence<int, Bs...> blocks,
                                                               std::integer_sequence<int, Cs...>) {
  (prefetch_ahead(w + K * tap_step + Bs * 2 * kLanes), ...);
  const __m512bh wk[] = {reinterpret_cast<__m512bh>(_mm512_loadu_si512(w + K * tap_step + Bs * 2 * kLanes))...};
  (position_dot<Chunk, input_of<Taps, Chunk>(Cs, K), Cs>(acc, wk, x, blocks), ...);
}

template <typename Taps, int Chunk, int... Ks, typename Blocks>
REMAPDP_TARGET_AVX512_BF16 REMAPDP_CONV1D_INLINE void channels_dot(__m512* acc, const std::uint16_t* w,
                                                                    std::size_t tap_step, const std::uint32_t* x,
                                                                    std::size_t in_pairs, std::size_t x_stride,
                                                                    std::integer_sequence<int, Ks...>, Blocks blocks) {
  for (std::size_t j = 0; j < in_pairs; ++j, w += sizeof...(Ks) * tap_step, x += x_stride) {
    (tap_dot<Taps, Chunk, Ks>(acc, w, tap_step, x, blocks, std::make_integer_sequence<int, Chunk>()), ...);
  }
}

template <typename Taps, int Chunk, int NB>
REMAPDP_TARGET_AVX512_BF16 void microkernel_avx512_dot(const void* weights, std::size_t interleave,
                                                       const std::uint32_t* x, std::size_t in_pairs,
                                                       std::size_t x_stride, float* out) {
  __m512 acc[NB * Chunk];
  for (int c = 0; c < NB * Chunk; ++c) acc[c] = _mm512_setzero_ps();
  channels_dot<Taps, Chunk>(acc, static_cast<const std::uint16_t*>(weights), interleave * 2 * kLanes, x, in_pairs,
                            x_stride, std::make_integer_sequence<int, Taps::kTaps>(),
                            std::make_integer_sequence<int, NB>());
  for (int c = 0; c < NB * Chunk; ++c) _mm512_storeu_ps(out + c * kLanes, acc[c]);
}

#endif  // REMAPDP_X86

}  // namespace remapdp::nn::conv1d_detail
