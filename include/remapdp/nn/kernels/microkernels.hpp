// GEMM microkernels: one register-blocked tile update per ISA, plus the scalar reference.
//
// A tile is C[0:m, 0:n] (+)= A[0:m, 0:kc] * B[0:kc, 0:n] (+ bias[0:n]) with m <= MR, n <= NR.
// A is read in place (row-major, row stride lda); B is one packed panel: kc rows of NR values,
// float32 or bfloat16 (widened to float32 on load, so activations and accumulation stay float32).
// The bf16-dot kernels instead take A in bfloat16 too and B as k-pairs interleaved per column,
// for AVX512-BF16's vdpbf16ps (two multiply-adds per lane per instruction).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <type_traits>
#include <utility>

#include "remapdp/core/bf16.hpp"
#include "remapdp/core/isa.hpp"

namespace remapdp::nn::kernels {

// The register tile of each ISA: MR rows of A broadcast against NR columns of B.
struct TileShape {
  int mr;
  int nr;
};
constexpr TileShape tile_shape(Isa isa) {
  return isa == Isa::kAvx512 ? TileShape{14, 32} : isa == Isa::kAvx2 ? TileShape{6, 16} : TileShape{4, 16};
}

struct MicroTile {
  const void* a;           // m rows of A (float, or std::uint16_t bf16 for bf16-dot), stride lda
  std::size_t lda;
  const void* b;           // packed panel (float or std::uint16_t bf16), offset to this K block
  float* c;                // stride ldc
  std::size_t ldc;
  std::size_t kc;
  int m;
  int n;
  const float* bias;       // n values, or nullptr; added once (by the first K block)
  bool accumulate;         // C += product instead of C = product
};
using Microkernel = void (*)(const MicroTile&);

// Where column j of a packed B row nr wide is stored. bfloat16 rows 16 wide (the AVX2 and scalar
// kernels) hold columns j and j + 8 as the low and high half of 32-bit lane j, so AVX2 widens a
// row with one load, a shift and an AND; float32 rows and AVX-512's 32-wide rows keep column order.
template <typename BType>
constexpr std::size_t packed_column(std::size_t j, std::size_t nr) {
  if constexpr (std::is_same_v<BType, std::uint16_t>) return nr == 16 ? (j % 8) * 2 + j / 8 : j;
  else return j;
}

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

#ifdef REMAPDP_X86
REMAPDP_X86_KERNELS_BEGIN

REMAPDP_TARGET_AVX512 inline __m512 load16_avx512(const float* p) { return _mm512_loadu_ps(p); }
REMAPDP_TARGET_AVX512 inline __m512 load16_avx512(const std::uint16_t* p) {
  const __m256i h = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p));
  // maskz forms: the plain ones trip GCC 12's -Wmaybe-uninitialized on _mm512_undefined_epi32.
  const __m512i wide = _mm512_maskz_cvtepu16_epi32(__mmask16(0xffff), h);
  return _mm512_castsi512_ps(_mm512_maskz_slli_epi32(__mmask16(0xffff), wide, 16));
}

// Column masks of a 32-wide tile n columns wide: columns [0, 16) and [16, 32).
REMAPDP_TARGET_AVX512 inline __mmask16 column_mask_avx512(int n, int base) {
  const int width = n - base;
  return width >= 16 ? __mmask16(0xffff) : width > 0 ? __mmask16((1u << width) - 1u) : __mmask16(0);
}

// C (+)= the 2M accumulators (+ bias), columns past n masked.
template <int M>
REMAPDP_TARGET_AVX512 inline void store_tile_avx512(const MicroTile& t, const __m512* acc0, const __m512* acc1,
                                                    __mmask16 mask0, __mmask16 mask1) {
  __m512 bias0 = _mm512_setzero_ps();
  __m512 bias1 = _mm512_setzero_ps();
  if (t.bias != nullptr) {
    bias0 = _mm512_maskz_loadu_ps(mask0, t.bias);
    bias1 = _mm512_maskz_loadu_ps(mask1, t.bias + 16);
  }
#pragma GCC unroll 14
  for (int i = 0; i < M; ++i) {
    float* c = t.c + static_cast<std::size_t>(i) * t.ldc;
    __m512 r0 = acc0[i];
    __m512 r1 = acc1[i];
    if (t.accumulate) {
      r0 = _mm512_add_ps(_mm512_maskz_loadu_ps(mask0, c), r0);
      r1 = _mm512_add_ps(_mm512_maskz_loadu_ps(mask1, c + 16), r1);
    }
    if (t.bias != nullptr) {
      r0 = _mm512_add_ps(r0, bias0);
      r1 = _mm512_add_ps(r1, bias1);
    }
    _mm512_mask_storeu_ps(c, mask0, r0);
    _mm512_mask_storeu_ps(c + 16, mask1, r1);
  }
}

// AVX-512: M (<= 14) rows x 32 columns in 2M zmm accumulators; columns past n are masked.
template <int M, typename BType>
REMAPDP_TARGET_AVX512 void microkernel_avx512(const MicroTile& t) {
  constexpr int kNr = 32;
  const __mmask16 mask0 = column_mask_avx512(t.n, 0);
  const __mmask16 mask1 = column_mask_avx512(t.n, 16);
  __m512 acc0[M];
  __m512 acc1[M];
#pragma GCC unroll 14
  for (int i = 0; i < M; ++i) {
    acc0[i] = _mm512_setzero_ps();
    acc1[i] = _mm512_setzero_ps();
  }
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
  store_tile_avx512<M>(t, acc0, acc1, mask0, mask1);
}

// AVX512-BF16: M (<= 14) rows x 32 columns; per k-pair one 32-bit broadcast of A's two bf16 values
// and two vdpbf16ps per row. kc is even (A rows and B panels are zero-padded to even K).
template <int M>
REMAPDP_TARGET_AVX512_BF16 void microkernel_avx512_bf16_dot(const MicroTile& t) {
  const __mmask16 mask0 = column_mask_avx512(t.n, 0);
  const __mmask16 mask1 = column_mask_avx512(t.n, 16);
  __m512 acc0[M];
  __m512 acc1[M];
#pragma GCC unroll 14
  for (int i = 0; i < M; ++i) {
    acc0[i] = _mm512_setzero_ps();
    acc1[i] = _mm512_setzero_ps();
  }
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
  store_tile_avx512<M>(t, acc0, acc1, mask0, mask1);
}

// Lane masks of the first `count` (< 32) of 32 values, as two halves of 16.
struct HalfMasks {
  __mmask16 low, high;
};
inline HalfMasks first_lanes_of_32(std::size_t count) {
  const auto first = [](std::size_t n) { return n >= 16 ? __mmask16(0xffff) : __mmask16((1u << n) - 1); };
  return {first(count), first(count > 16 ? count - 16 : 0)};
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
  const __mmask16 mask0 = column_mask_avx512(static_cast<int>(width), 0);
  const __mmask16 mask1 = column_mask_avx512(static_cast<int>(width), 16);
  for (std::size_t q = 0; q < pairs; ++q) {
    const void* base = src + 2 * q;
    _mm512_storeu_si512(out + q * 64, _mm512_mask_i32gather_epi32(_mm512_setzero_si512(), mask0, rows, base, 1));
    _mm512_storeu_si512(out + q * 64 + 32,
                        _mm512_mask_i32gather_epi32(_mm512_setzero_si512(), mask1, second, base, 1));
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
constexpr std::array<Microkernel, sizeof...(Rows)> avx512_table(std::index_sequence<Rows...>) {
  return {&microkernel_avx512<static_cast<int>(Rows) + 1, BType>...};
}
template <std::size_t... Rows>
constexpr std::array<Microkernel, sizeof...(Rows)> avx512_bf16_dot_table(std::index_sequence<Rows...>) {
  return {&microkernel_avx512_bf16_dot<static_cast<int>(Rows) + 1>...};
}
template <typename BType, std::size_t... Rows>
constexpr std::array<Microkernel, sizeof...(Rows)> avx2_table(std::index_sequence<Rows...>) {
  return {&microkernel_avx2<static_cast<int>(Rows) + 1, BType>...};
}
REMAPDP_X86_KERNELS_END
#endif  // REMAPDP_X86

// dst[0:n] = src[0:n] rounded to bfloat16 (to nearest even), then a zero if n is odd (even pairs).
inline void round_row_to_bf16_scalar(const float* src, std::size_t n, std::uint16_t* dst) {
  for (std::size_t i = 0; i < n; ++i) dst[i] = float_to_bf16(src[i]);
  if (n % 2 != 0) dst[n] = 0;
}

template <typename BType, std::size_t... Rows>
constexpr std::array<Microkernel, sizeof...(Rows)> scalar_table(std::index_sequence<Rows...>) {
  return {(static_cast<void>(Rows), Microkernel{&microkernel_scalar<BType>})...};
}

// The GEMM kernels of one ISA, picked once from it: the microkernel of each B format by tile rows
// (index m - 1, 1 <= m <= tile.mr), and the rounding of A's rows for bf16-dot B.
struct GemmKernels {
  TileShape tile;
  const Microkernel* f32;
  const Microkernel* bf16;
  const Microkernel* bf16_dot;  // nullptr where AVX512-BF16 does not run
  void (*round_row_to_bf16)(const float* src, std::size_t n, std::uint16_t* dst);

  template <typename BType>
  Microkernel microkernel(int m) const {
    return (std::is_same_v<BType, float> ? f32 : bf16)[m - 1];
  }
};

inline const GemmKernels& gemm_kernels(Isa isa) {
  static constexpr auto scalar_f32 = scalar_table<float>(std::make_index_sequence<tile_shape(Isa::kScalar).mr>());
  static constexpr auto scalar_bf16 =
      scalar_table<std::uint16_t>(std::make_index_sequence<tile_shape(Isa::kScalar).mr>());
  static const GemmKernels scalar{tile_shape(Isa::kScalar), scalar_f32.data(), scalar_bf16.data(), nullptr,
                                  &round_row_to_bf16_scalar};
#ifdef REMAPDP_X86
  static constexpr auto avx2_f32 = avx2_table<float>(std::make_index_sequence<tile_shape(Isa::kAvx2).mr>());
  static constexpr auto avx2_bf16 = avx2_table<std::uint16_t>(std::make_index_sequence<tile_shape(Isa::kAvx2).mr>());
  static const GemmKernels avx2{tile_shape(Isa::kAvx2), avx2_f32.data(), avx2_bf16.data(), nullptr,
                                &round_row_to_bf16_scalar};
  constexpr std::size_t kAvx512Rows = tile_shape(Isa::kAvx512).mr;
  static constexpr auto avx512_f32 = avx512_table<float>(std::make_index_sequence<kAvx512Rows>());
  static constexpr auto avx512_bf16 = avx512_table<std::uint16_t>(std::make_index_sequence<kAvx512Rows>());
  static constexpr auto avx512_dot = avx512_bf16_dot_table(std::make_index_sequence<kAvx512Rows>());
  static const bool dot = runs_avx512_bf16(Isa::kAvx512);
  static const GemmKernels avx512{tile_shape(Isa::kAvx512), avx512_f32.data(), avx512_bf16.data(),
                                  dot ? avx512_dot.data() : nullptr,
                                  dot ? &round_row_to_bf16_avx512 : &round_row_to_bf16_scalar};
  if (isa == Isa::kAvx512) return avx512;
  if (isa == Isa::kAvx2) return avx2;
#endif
  (void)isa;
  return scalar;
}

// The microkernel of `isa` for tiles of m rows (1 <= m <= MR); B packed as BType.
template <typename BType>
Microkernel select_microkernel(Isa isa, int m) {
  return gemm_kernels(isa).microkernel<BType>(m);
}

// The bf16-dot microkernel for tiles of m rows (1 <= m <= 14); AVX512-BF16 only (else nullptr).
inline Microkernel select_bf16_dot_microkernel(int m) {
  const Microkernel* dot = gemm_kernels(Isa::kAvx512).bf16_dot;
  return dot != nullptr ? dot[m - 1] : nullptr;
}

// round_row_to_bf16_scalar by `isa`'s kernel (AVX512-BF16's where it runs: denormals flush to zero).
inline void round_row_to_bf16(const float* src, std::size_t n, std::uint16_t* dst,
                              Isa isa = cpu_features().best_isa()) {
  gemm_kernels(isa).round_row_to_bf16(src, n, dst);
}

}  // namespace remapdp::nn::kernels
