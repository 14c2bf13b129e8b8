// GEMM microkernels on AVX-512 (14 x 32 tiles), with AVX512-BF16's bf16-dot tiles, the rounding
// of A's rows to bf16 and the packing of bf16-dot panels.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <utility>

#include "remapdp/core/isa.hpp"
#include "remapdp/nn/kernels/gemm_tile.hpp"

#if defined(REMAPDP_X86)

namespace remapdp::nn::kernels {

REMAPDP_X86_KERNELS_BEGIN

REMAPDP_TARGET_AVX512 inline __m512 load16_avx512(const float* p) { return _mm512_loadu_ps(p); }

REMAPDP_TARGET_AVX512 inline __m512 load16_avx512(const std::uint16_t* p) {
  const __m256i h = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p));
  // maskz forms: the plain ones trip GCC 12's -Wmaybe-uninitialized on _mm512_undefined_epi32.
  const __m512i wide = _mm512_maskz_cvtepu16_epi32(__mmask16(0xffff), h);
  return _mm512_castsi512_ps(_mm512_maskz_slli_epi32(__mmask16(0xffff), wide, 16));
}

// Lane masks of the first `count` of 32 values (all 32 from 32 on), as two halves of 16: a tile's
// columns, a row's tail.
struct HalfMasks {
  __mmask16 low, high;
};

inline HalfMasks first_lanes_of_32(std::size_t count) {
  const auto first = [](std::size_t n) { return n >= 16 ? __mmask16(0xffff) : __mmask16((1u << n) - 1); };
  return {first(count), first(count > 16 ? count - 16 : 0)};
}

// C (+)= the 2M accumulators (+ bias), columns past t.n masked.
template <int M>
REMAPDP_TARGET_AVX512 inline void store_tile_avx512(const MicroTile& t, const __m512* acc0, const __m512* acc1) {
  const HalfMasks columns = first_lanes_of_32(static_cast<std::size_t>(t.n));
  __m512 bias0 = _mm512_setzero_ps();
  __m512 bias1 = _mm512_setzero_ps();
  if (t.bias != nullptr) {
    bias0 = _mm512_maskz_loadu_ps(columns.low, t.bias);
    bias1 = _mm512_maskz_loadu_ps(columns.high, t.bias + 16);
  }
#pragma GCC unroll 14
  for (int i = 0; i < M; ++i) {
    float* c = t.c + static_cast<std::size_t>(i) * t.ldc;
    __m512 r0 = acc0[i];
    __m512 r1 = acc1[i];
    if (t.accumulate) {
      r0 = _mm512_add_ps(_mm512_maskz_loadu_ps(columns.low, c), r0);
      r1 = _mm512_add_ps(_mm512_maskz_loadu_ps(columns.high, c + 16), r1);
    }
    if (t.bias != nullptr) {
      r0 = _mm512_add_ps(r0, bias0);
      r1 = _mm512_add_ps(r1, bias1);
    }
    _mm512_mask_storeu_ps(c, columns.low, r0);
    _mm512_mask_storeu_ps(c + 16, columns.high, r1);
  }
}

// The 2M accumulators of an M x 32 tile, before its first k.
template <int M>
REMAPDP_TARGET_AVX512 inline void zero_accumulators_avx512(__m512* acc0, __m512* acc1) {
#pragma GCC unroll 14
  for (int i = 0; i < M; ++i) acc0[i] = acc1[i] = _mm512_setzero_ps();
}

// AVX-512: M (<= 14) rows x 32 columns in 2M zmm accumulators; columns past t.n are masked.
template <int M, typename BType>
REMAPDP_TARGET_AVX512 void microkernel_avx512(const MicroTile& t) {
  constexpr int kNr = 32;
  __m512 acc0[M];
  __m512 acc1[M];
  zero_accumulators_avx512<M>(acc0, acc1);
  const BType* b = static_cast<const BType*>(t.b);
  const float* a = static_cast<const float*>(t.a);
  const std::size_t lda = t.lda;
  for (std::size_t k = 0; k < t.kc; ++k) {
    const __m512 b0 = load16_avx512(b + k * kNr);
    const __m512 b1 = load16_avx512(b + k * kNr + 16);
#pragma GCC unroll 14
    for (int i = 0; i < M; ++i) {
      const __m512 ai = _mm512_set1_ps(a[static_cast<std::size_t>(i) * lda + k]);
      acc0[i] = _mm512_fmadd_ps(ai, b0, acc0[i]);
      acc1[i] = _mm512_fmadd_ps(ai, b1, acc1[i]);
    }
  }
  store_tile_avx512<M>(t, acc0, acc1);
}

// AVX512-BF16: M (<= 14) rows x 32 columns; per k-pair one 32-bit broadcast of A's two bf16 values
// and two vdpbf16ps per row. kc is even (A rows and B panels are zero-padded to even K).
template <int M>
REMAPDP_TARGET_AVX512_BF16 void microkernel_avx512_bf16_dot(const MicroTile& t) {
  __m512 acc0[M];
  __m512 acc1[M];
  zero_accumulators_avx512<M>(acc0, acc1);
  const std::uint16_t* b = static_cast<const std::uint16_t*>(t.b);
  const std::uint16_t* a = static_cast<const std::uint16_t*>(t.a);
  for (std::size_t k = 0; k < t.kc; k += 2) {
    const __m512bh b0 = reinterpret_cast<__m512bh>(_mm512_loadu_si512(b + k * 32));
    const __m512bh b1 = reinterpret_cast<__m512bh>(_mm512_loadu_si512(b + k * 32 + 32));
#pragma GCC unroll 14
    for (int i = 0; i < M; ++i) {
      std::int32_t pair;
      std::memcpy(&pair, a + static_cast<std::size_t>(i) * t.lda + k, sizeof pair);
      const __m512bh ai = reinterpret_cast<__m512bh>(_mm512_set1_epi32(pair));
      acc0[i] = _mm512_dpbf16_ps(acc0[i], ai, b0);
      acc1[i] = _mm512_dpbf16_ps(acc1[i], ai, b1);
    }
  }
  store_tile_avx512<M>(t, acc0, acc1);
}

// bf16 of the first `count` (< 32) values of [lo | hi] into dst, and the zero that completes an
// odd last pair (lo and hi hold zeros past `count`). Rows' tails are rounded by the instruction
// that rounds their bodies, so that every value is rounded alike wherever a row is cut
// (vcvtne2ps2bf16 flushes denormals to zero, float_to_bf16 does not).
REMAPDP_TARGET_AVX512_BF16 inline void store_bf16_head_avx512(__m512 lo, __m512 hi, std::size_t count,
                                                              std::uint16_t* dst) {
  const std::size_t written = count + count % 2;
  _mm512_mask_storeu_epi16(dst, __mmask32((std::uint64_t{1} << written) - 1),
                           reinterpret_cast<__m512i>(_mm512_cvtne2ps_pbh(hi, lo)));
}

REMAPDP_TARGET_AVX512_BF16 inline void round_row_to_bf16_avx512(const float* src, std::size_t n, std::uint16_t* dst) {
  std::size_t i = 0;
  for (; i + 32 <= n; i += 32) {
    const __m512bh packed = _mm512_cvtne2ps_pbh(_mm512_loadu_ps(src + i + 16), _mm512_loadu_ps(src + i));
    _mm512_storeu_si512(dst + i, reinterpret_cast<__m512i>(packed));
  }
  if (i == n) return;
  const HalfMasks m = first_lanes_of_32(n - i);
  store_bf16_head_avx512(_mm512_maskz_loadu_ps(m.low, src + i), _mm512_maskz_loadu_ps(m.high, src + i + 16), n - i,
                         dst + i);
}

// A 32-column bf16-dot panel from bf16 operands (bf16-dot implies AVX-512), zero past `width`
// columns: out[q][j] is the 32-bit pair q of row j of src (gather_pairs_bf16_avx512), or rows 2q
// and 2q + 1 of column j interleaved (interleave_rows_bf16_avx512; a missing row 2q + 1 is zero).
REMAPDP_TARGET_AVX512 inline void gather_pairs_bf16_avx512(const std::uint16_t* src, std::size_t ld,
                                                           std::size_t width, std::size_t pairs,
                                                           std::uint16_t* out) {
  const __m512i rows = _mm512_mullo_epi32(_mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15),
                                          _mm512_set1_epi32(static_cast<int>(ld * 2)));
  const __m512i second = _mm512_add_epi32(rows, _mm512_set1_epi32(static_cast<int>(ld * 32)));
  const HalfMasks columns = first_lanes_of_32(width);
  for (std::size_t q = 0; q < pairs; ++q) {
    const void* base = src + 2 * q;
    _mm512_storeu_si512(out + q * 64, _mm512_mask_i32gather_epi32(_mm512_setzero_si512(), columns.low, rows, base, 1));
    _mm512_storeu_si512(out + q * 64 + 32,
                        _mm512_mask_i32gather_epi32(_mm512_setzero_si512(), columns.high, second, base, 1));
  }
}

REMAPDP_TARGET_AVX512 inline void interleave_rows_bf16_avx512(const std::uint16_t* src, std::size_t ld,
                                                              std::size_t rows, std::size_t width,
                                                              std::uint16_t* out) {
  // Word j of `even` then word j of `odd`: columns 0-15 into the first half, 16-31 the second.
  const __m512i pick_lo = _mm512_set_epi16(47, 15, 46, 14, 45, 13, 44, 12, 43, 11, 42, 10, 41, 9, 40, 8, 39, 7, 38,
                                           6, 37, 5, 36, 4, 35, 3, 34, 2, 33, 1, 32, 0);
  const __m512i pick_hi = _mm512_add_epi16(pick_lo, _mm512_set1_epi16(16));
  const __mmask32 mask = width >= 32 ? ~__mmask32(0) : __mmask32((1u << width) - 1u);
  for (std::size_t r = 0; r < rows; r += 2, out += 64) {
    const __m512i even = _mm512_maskz_loadu_epi16(mask, src + r * ld);
    const __m512i odd = r + 1 < rows ? _mm512_maskz_loadu_epi16(mask, src + (r + 1) * ld) : _mm512_setzero_si512();
    _mm512_storeu_si512(out, _mm512_permutex2var_epi16(even, pick_lo, odd));
    _mm512_storeu_si512(out + 32, _mm512_permutex2var_epi16(even, pick_hi, odd));
  }
}

template <typename BType, std::size_t... Rows>
constexpr std::array<Microkernel, sizeof...(Rows)> avx512_table(std::index_sequence<Rows...>) {
  return {&microkernel_avx512<static_cast<int>(Rows) + 1, BType>...};
}

template <std::size_t... Rows>
constexpr std::array<Microkernel, sizeof...(Rows)> avx512_bf16_dot_table(std::index_sequence<Rows...>) {
  return {&microkernel_avx512_bf16_dot<static_cast<int>(Rows) + 1>...};
}

REMAPDP_X86_KERNELS_END

}  // namespace remapdp::nn::kernels

#endif  // REMAPDP_X86
