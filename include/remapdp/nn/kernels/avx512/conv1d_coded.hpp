// Conv1d microkernels on AVX512-BF16 with VBMI2: coded kBF16Dot weights (conv1d_coded_weights.hpp),
// decoded to the plain layout's vectors in registers.
#pragma once

#include <cstddef>
#include <cstdint>
#include <utility>

#include "remapdp/core/isa.hpp"
#include "remapdp/nn/kernels/avx512/conv1d_bf16_dot.hpp"
#include "remapdp/nn/kernels/conv1d_coded_weights.hpp"
#include "remapdp/nn/kernels/conv1d_microkernels.hpp"

#if defined(REMAPDP_X86)

namespace remapdp::nn::conv1d_detail {

// vpermb reads 6 index bits and the table repeats every 16 bytes, so a code's byte needs no
// masking (the maskz form: GCC 12 warns about the undefined source operand of the unmasked one).
REMAPDP_TARGET_AVX512_BF16_VBMI REMAPDP_CONV1D_INLINE __m512i look_up(__m512i codes, __m512i table) {
  return _mm512_maskz_permutexvar_epi8(~__mmask64{0}, codes, table);
}

// The register form: the memory form of vpexpandb is microcoded and slow on Zen 5.
REMAPDP_TARGET_AVX512_BF16_VBMI REMAPDP_CONV1D_INLINE __m512i merge_exceptions(__m512i high, __mmask64 marked,
                                                                              const std::uint8_t*& exceptions) {
  high = _mm512_mask_expand_epi8(high, marked, _mm512_loadu_si512(exceptions));
  exceptions += __builtin_popcountll(marked);
  return high;
}

REMAPDP_TARGET_AVX512_BF16_VBMI REMAPDP_CONV1D_INLINE void interleave(__m512i low, __m512i high, __m512bh* w) {
  w[0] = reinterpret_cast<__m512bh>(_mm512_unpacklo_epi8(low, high));
  w[1] = reinterpret_cast<__m512bh>(_mm512_unpackhi_epi8(low, high));
}

// One unit's G vectors, from its low bytes and the table's high bytes, exceptions merged in.
template <int G>
REMAPDP_TARGET_AVX512_BF16_VBMI REMAPDP_CONV1D_INLINE void decode_unit(const std::uint8_t* unit, __m512i table,
                                                                       __m512i exception_mark,
                                                                       const std::uint8_t*& exceptions,
                                                                       __m512bh* w) {
  const __m512i low01 = _mm512_loadu_si512(unit);
  if constexpr (G == 4) {
    const __m512i low23 = _mm512_loadu_si512(unit + 64);
    const __m512i codes = _mm512_loadu_si512(unit + 128);
    __m512i high01 = look_up(codes, table);
    __m512i high23 = look_up(_mm512_srli_epi16(codes, 4), table);
    const __mmask64 marked01 = _mm512_cmpeq_epi8_mask(high01, exception_mark);
    const __mmask64 marked23 = _mm512_cmpeq_epi8_mask(high23, exception_mark);
    if (__builtin_expect((marked01 | marked23) != 0, 0)) {
      high01 = merge_exceptions(high01, marked01, exceptions);
      high23 = merge_exceptions(high23, marked23, exceptions);
    }
    interleave(low01, high01, w);
    interleave(low23, high23, w + 2);
  } else {
    static_assert(G == 2, "groups of 2 or 4 blocks");
    // The 32 code bytes in both halves (maskz: as for vpermb); the upper half's words shifted by 4
    // bring in the high nibbles (a masked immediate shift: vpsrlvw is much slower on Zen 5).
    const __m512i codes =
        _mm512_maskz_broadcast_i64x4(__mmask8{0xff}, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(unit + 64)));
    __m512i high01 = look_up(_mm512_mask_srli_epi16(codes, __mmask32{0xffff0000u}, codes, 4), table);
    const __mmask64 marked = _mm512_cmpeq_epi8_mask(high01, exception_mark);
    if (__builtin_expect(marked != 0, 0)) high01 = merge_exceptions(high01, marked, exceptions);
    interleave(low01, high01, w);
  }
}

template <typename Taps, int Chunk, int G, int K, int... Cs>
REMAPDP_TARGET_AVX512_BF16_VBMI REMAPDP_CONV1D_INLINE void tap_coded(__m512* acc, const std::uint8_t* units,
                                                                     __m512i table, __m512i exception_mark,
                                                                     const std::uint8_t*& exceptions,
                                                                     const std::uint32_t* x,
                                                                     std::integer_sequence<int, Cs...>) {
  const std::uint8_t* unit = units + K * coded_unit_bytes(G);
  // The plain layout's distance: longer ones were no faster in a whole call
  // (docs/design/conv1d-weight-streaming.md, "The coded layout").
  for (std::size_t line = 0; line < coded_unit_bytes(G); line += 64) prefetch_ahead(unit + line);
  __m512bh wk[G];
  decode_unit<G>(unit, table, exception_mark, exceptions, wk);
  (position_dot<Chunk, input_of<Taps, Chunk>(Cs, K), Cs>(acc, wk, x, std::make_integer_sequence<int, G>()), ...);
}

template <typename Taps, int Chunk, int G, int... Ks>
REMAPDP_TARGET_AVX512_BF16_VBMI REMAPDP_CONV1D_INLINE void channels_coded(
    __m512* acc, const std::uint8_t* units, __m512i table, __m512i exception_mark, const std::uint8_t* exceptions,
    const std::uint32_t* x, std::size_t in_pairs, std::size_t x_stride, std::integer_sequence<int, Ks...>) {
  for (std::size_t j = 0; j < in_pairs; ++j, units += sizeof...(Ks) * coded_unit_bytes(G), x += x_stride) {
    (tap_coded<Taps, Chunk, G, Ks>(acc, units, table, exception_mark, exceptions, x,
                                   std::make_integer_sequence<int, Chunk>()),
     ...);
  }
}

template <typename Taps, int Chunk, int G>
REMAPDP_TARGET_AVX512_BF16_VBMI void microkernel_avx512_coded(const std::uint8_t* units, const std::uint8_t* table,
                                                              const std::uint8_t* exceptions, const std::uint32_t* x,
                                                              std::size_t in_pairs, std::size_t x_stride,
                                                              float* out) {
  static_assert(Chunk <= coded_max_chunk(G), "16 accumulators at most");
  __m512 acc[G * Chunk];
  for (int c = 0; c < G * Chunk; ++c) acc[c] = _mm512_setzero_ps();
  const __m512i table_bytes = _mm512_loadu_si512(table);
  const __m512i exception_mark = _mm512_set1_epi8(char(table[kExceptionCode]));
  channels_coded<Taps, Chunk, G>(acc, units, table_bytes, exception_mark, exceptions, x, in_pairs, x_stride,
                                 std::make_integer_sequence<int, Taps::kTaps>());
  for (int c = 0; c < G * Chunk; ++c) _mm512_storeu_ps(out + c * kLanes, acc[c]);
}

}  // namespace remapdp::nn::conv1d_detail

#endif  // REMAPDP_X86
