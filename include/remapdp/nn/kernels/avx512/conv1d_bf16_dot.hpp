// Conv1d microkernels on AVX512-BF16: kBF16Dot weights on bf16 input pairs, summed by vdpbf16ps.
#pragma once

#include <cstddef>
#include <cstdint>
#include <utility>

#include "remapdp/core/isa.hpp"
#include "remapdp/nn/kernels/conv1d_microkernels.hpp"

#if defined(REMAPDP_X86)

namespace remapdp::nn::conv1d_detail {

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

}  // namespace remapdp::nn::conv1d_detail

#endif  // REMAPDP_X86
