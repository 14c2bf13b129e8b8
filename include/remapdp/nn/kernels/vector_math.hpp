// Row kernels of the transformer: softmax, exact (erf) GELU, LayerNorm, scaled residual add.
//
// Each has an AVX-512 version (16 lanes, exp and erf by polynomials accurate to a few ulp), an AVX2
// version of the same algorithms (a 16-lane block as two 8-lane halves, its sums added in the same
// lanes and reduction tree) and a scalar version using <cmath>; `isa` picks one. On AVX2 machines
// the scalar rows (std::exp, std::erf) had taken a fifth of a DINOv2 view (docs/benchmarks.md).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "remapdp/core/bf16.hpp"
#include "remapdp/core/isa.hpp"
#include "remapdp/nn/kernels/microkernels.hpp"

namespace remapdp::nn::kernels {

// The vector rows' polynomials, highest degree first, evaluated by Horner's rule on every ISA:
// Cephes expf (x = n ln2 + r with ln2 in two parts, e^r = 1 + r + r^2 p(r)) and Eigen's erf
// (erf(x) = x P(x^2) / Q(x^2) on [-4, 4]).
inline constexpr float kLog2e = 1.44269504088896341f;
inline constexpr float kLn2High = 0.693359375f;
inline constexpr float kLn2Low = -2.12194440e-4f;
inline constexpr float kExpPolynomial[] = {1.9875691500e-4f, 1.3981999507e-3f, 8.3334519073e-3f,
                                           4.1665795894e-2f, 1.6666665459e-1f, 5.0000001201e-1f};
inline constexpr float kErfNumerator[] = {-2.72614225801306e-10f, 2.77068142495902e-08f, -2.10102402082508e-06f,
                                          -5.69250639462346e-05f, -7.34990630326855e-04f, -2.95459980854025e-03f,
                                          -1.60960333262415e-02f};
inline constexpr float kErfDenominator[] = {-1.45660718464996e-05f, -2.13374055278905e-04f, -1.68282697438203e-03f,
                                            -7.37332916720468e-03f, -1.42647390514189e-02f};

// ---- scalar rows ---------------------------------------------------------------------------

// x = softmax(scale * x) over n values (scale > 0).
inline void softmax_row_scalar(float* x, std::size_t n, float scale) {
  float max = x[0];
  for (std::size_t i = 1; i < n; ++i) max = std::fmax(max, x[i]);
  float sum = 0.0f;
  for (std::size_t i = 0; i < n; ++i) {
    x[i] = std::exp((x[i] - max) * scale);
    sum += x[i];
  }
  const float inv = 1.0f / sum;
  for (std::size_t i = 0; i < n; ++i) x[i] *= inv;
}

// x = x / 2 * (1 + erf(x / sqrt 2)), PyTorch's GELU(approximate='none').
inline void gelu_row_scalar(float* x, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) x[i] = x[i] * 0.5f * (1.0f + std::erf(x[i] * static_cast<float>(M_SQRT1_2)));
}

// y = (x - mean) / sqrt(var + eps) * gamma + beta, biased variance over n values.
inline void layer_norm_row_scalar(const float* x, float* y, std::size_t n, const float* gamma, const float* beta,
                                  float eps) {
  float sum = 0.0f;
  for (std::size_t i = 0; i < n; ++i) sum += x[i];
  const float mean = sum / static_cast<float>(n);
  float sq = 0.0f;
  for (std::size_t i = 0; i < n; ++i) sq += (x[i] - mean) * (x[i] - mean);
  const float rstd = 1.0f / std::sqrt(sq / static_cast<float>(n) + eps);
  for (std::size_t i = 0; i < n; ++i) y[i] = (x[i] - mean) * rstd * gamma[i] + beta[i];
}

// x += scale * y (scale nullptr: x += y); scale * y is rounded before the add, as PyTorch does.
inline void residual_add_row_scalar(float* x, const float* y, const float* scale, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) {
    const float term = scale != nullptr ? scale[i] * y[i] : y[i];
    x[i] += term;
  }
}

#ifdef REMAPDP_X86
REMAPDP_X86_KERNELS_BEGIN
// ---- AVX-512 rows --------------------------------------------------------------------------

// Cephes' expf before its last step: x = n ln2 + r (|r| <= ln2 / 2) and e^r = 1 + r + r^2 p with
// p = kExpPolynomial(r). Shared with the U-Net's Mish.
struct ExpParts {
  __m512 n, r, p;
};

template <std::size_t N>
REMAPDP_TARGET_AVX512 inline __m512 horner_avx512(__m512 x, const float (&c)[N]) {
  __m512 p = _mm512_set1_ps(c[0]);
#pragma GCC unroll 8
  for (std::size_t i = 1; i < N; ++i) p = _mm512_fmadd_ps(p, x, _mm512_set1_ps(c[i]));
  return p;
}

REMAPDP_TARGET_AVX512 inline ExpParts exp_parts_avx512(__m512 x) {
  const __m512 n = _mm512_roundscale_ps(_mm512_mul_ps(x, _mm512_set1_ps(kLog2e)),
                                        _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  __m512 r = _mm512_fnmadd_ps(n, _mm512_set1_ps(kLn2High), x);
  r = _mm512_fnmadd_ps(n, _mm512_set1_ps(kLn2Low), r);
  return {n, r, horner_avx512(r, kExpPolynomial)};
}

// exp(x) for x clamped to [-87.5, 88.5]: (r + r^2 p) + 1, then 2^n by scalef.
REMAPDP_TARGET_AVX512 inline __m512 exp_avx512(__m512 x) {
  const ExpParts e = exp_parts_avx512(_mm512_min_ps(_mm512_max_ps(x, _mm512_set1_ps(-87.5f)), _mm512_set1_ps(88.5f)));
  const __m512 y = _mm512_add_ps(_mm512_fmadd_ps(_mm512_mul_ps(e.p, e.r), e.r, e.r), _mm512_set1_ps(1.0f));
  return _mm512_scalef_ps(y, e.n);
}

// erf(x): Eigen's rational approximation on [-4, 4] (beyond, erf is +-1 in float32).
REMAPDP_TARGET_AVX512 inline __m512 erf_avx512(__m512 x) {
  x = _mm512_min_ps(_mm512_max_ps(x, _mm512_set1_ps(-4.0f)), _mm512_set1_ps(4.0f));
  const __m512 x2 = _mm512_mul_ps(x, x);
  return _mm512_div_ps(_mm512_mul_ps(x, horner_avx512(x2, kErfNumerator)), horner_avx512(x2, kErfDenominator));
}

REMAPDP_TARGET_AVX512 inline __mmask16 tail_mask(std::size_t remaining) {
  return remaining >= 16 ? __mmask16(0xffff) : __mmask16((1u << remaining) - 1u);
}

// The lanes of x[i, i + 16) below n, as a mask and as a load that reads zeros past n. Only a
// row's tail is masked: masked loads and stores on every vector made softmax about a quarter
// slower on Zen 5 (docs/benchmarks.md, "AVX-512 tails, aligned attention scores and views cut by
// steps"), as vmaskmovps stores are on AVX2 (below).
struct Lanes {
  __mmask16 mask;
  __m512 values;
};
REMAPDP_TARGET_AVX512 inline Lanes load_lanes(const float* x, std::size_t i, std::size_t n) {
  if (i + 16 <= n) return {__mmask16(0xffff), _mm512_loadu_ps(x + i)};
  const __mmask16 m = tail_mask(n - i);
  return {m, _mm512_maskz_loadu_ps(m, x + i)};
}
REMAPDP_TARGET_AVX512 inline void store_lanes(float* x, std::size_t i, std::size_t n, __mmask16 m, __m512 v) {
  if (i + 16 <= n) _mm512_storeu_ps(x + i, v);
  else _mm512_mask_storeu_ps(x + i, m, v);
}

// x = exp(scale * (x - max x)) over n values; returns 1 / their sum.
REMAPDP_TARGET_AVX512 inline float softmax_exponentials_avx512(float* x, std::size_t n, float scale) {
  __m512 vmax = _mm512_set1_ps(-INFINITY);
  for (std::size_t i = 0; i < n; i += 16) {
    const Lanes l = load_lanes(x, i, n);
    vmax = _mm512_mask_max_ps(vmax, l.mask, vmax, l.values);
  }
  const __m512 max = _mm512_set1_ps(_mm512_reduce_max_ps(vmax));
  const __m512 vscale = _mm512_set1_ps(scale);
  __m512 vsum = _mm512_setzero_ps();
  for (std::size_t i = 0; i < n; i += 16) {
    const Lanes l = load_lanes(x, i, n);
    const __m512 e = exp_avx512(_mm512_mul_ps(_mm512_sub_ps(l.values, max), vscale));
    vsum = _mm512_mask_add_ps(vsum, l.mask, vsum, e);
    store_lanes(x, i, n, l.mask, e);
  }
  return 1.0f / _mm512_reduce_add_ps(vsum);
}

REMAPDP_TARGET_AVX512 inline void softmax_row_avx512(float* x, std::size_t n, float scale) {
  const __m512 inv = _mm512_set1_ps(softmax_exponentials_avx512(x, n, scale));
  for (std::size_t i = 0; i < n; i += 16) {
    const Lanes l = load_lanes(x, i, n);
    store_lanes(x, i, n, l.mask, _mm512_mul_ps(l.values, inv));
  }
}

// softmax_row_avx512 with its last pass writing the probabilities rounded to bf16 into dst
// instead of x: the bits of softmax_row then round_row_to_bf16, one pass over the row fewer.
REMAPDP_TARGET_AVX512_BF16 inline void softmax_row_to_bf16_avx512(float* x, std::size_t n, float scale,
                                                                   std::uint16_t* dst) {
  const float inv = softmax_exponentials_avx512(x, n, scale);
  const __m512 vinv = _mm512_set1_ps(inv);
  std::size_t i = 0;
  for (; i + 32 <= n; i += 32) {
    const __m512 lo = _mm512_mul_ps(_mm512_loadu_ps(x + i), vinv);
    const __m512 hi = _mm512_mul_ps(_mm512_loadu_ps(x + i + 16), vinv);
    _mm512_storeu_si512(dst + i, reinterpret_cast<__m512i>(_mm512_cvtne2ps_pbh(hi, lo)));
  }
  if (i == n) return;
  const HalfMasks m = first_lanes_of_32(n - i);
  store_bf16_head_avx512(_mm512_mul_ps(_mm512_maskz_loadu_ps(m.low, x + i), vinv),
                         _mm512_mul_ps(_mm512_maskz_loadu_ps(m.high, x + i + 16), vinv), n - i, dst + i);
}

REMAPDP_TARGET_AVX512 inline void gelu_row_avx512(float* x, std::size_t n) {
  const __m512 half = _mm512_set1_ps(0.5f);
  const __m512 one = _mm512_set1_ps(1.0f);
  const __m512 alpha = _mm512_set1_ps(static_cast<float>(M_SQRT1_2));
  for (std::size_t i = 0; i < n; i += 16) {
    const Lanes l = load_lanes(x, i, n);
    const __m512 v = l.values;
    const __m512 g = _mm512_mul_ps(_mm512_mul_ps(v, half), _mm512_add_ps(one, erf_avx512(_mm512_mul_ps(v, alpha))));
    store_lanes(x, i, n, l.mask, g);
  }
}

REMAPDP_TARGET_AVX512 inline void layer_norm_row_avx512(const float* x, float* y, std::size_t n,
                                                        const float* gamma, const float* beta, float eps) {
  __m512 vsum = _mm512_setzero_ps();
  for (std::size_t i = 0; i < n; i += 16) vsum = _mm512_add_ps(vsum, load_lanes(x, i, n).values);
  const float mean = _mm512_reduce_add_ps(vsum) / static_cast<float>(n);
  const __m512 vmean = _mm512_set1_ps(mean);
  __m512 vsq = _mm512_setzero_ps();
  for (std::size_t i = 0; i < n; i += 16) {
    const Lanes l = load_lanes(x, i, n);
    const __m512 d = _mm512_maskz_sub_ps(l.mask, l.values, vmean);
    vsq = _mm512_fmadd_ps(d, d, vsq);
  }
  const float rstd = 1.0f / std::sqrt(_mm512_reduce_add_ps(vsq) / static_cast<float>(n) + eps);
  const __m512 vrstd = _mm512_set1_ps(rstd);
  for (std::size_t i = 0; i < n; i += 16) {
    const Lanes l = load_lanes(x, i, n);
    const __m512 d = _mm512_mul_ps(_mm512_sub_ps(l.values, vmean), vrstd);
    const __m512 out = _mm512_fmadd_ps(d, load_lanes(gamma, i, n).values, load_lanes(beta, i, n).values);
    store_lanes(y, i, n, l.mask, out);
  }
}

REMAPDP_TARGET_AVX512 inline void residual_add_row_avx512(float* x, const float* y, const float* scale,
                                                          std::size_t n) {
  for (std::size_t i = 0; i < n; i += 16) {
    const Lanes l = load_lanes(x, i, n);
    __m512 term = load_lanes(y, i, n).values;
    if (scale != nullptr) term = _mm512_mul_ps(term, load_lanes(scale, i, n).values);
    store_lanes(x, i, n, l.mask, _mm512_add_ps(l.values, term));
  }
}

// ---- AVX2 rows -----------------------------------------------------------------------------

REMAPDP_TARGET_AVX2 inline __m256 broadcast8(float v) { return _mm256_set1_ps(v); }

// exp_parts_avx512 in 8 lanes.
struct ExpParts8 {
  __m256 n, r, p;
};

template <std::size_t N>
REMAPDP_TARGET_AVX2 inline __m256 horner_avx2(__m256 x, const float (&c)[N]) {
  __m256 p = broadcast8(c[0]);
#pragma GCC unroll 8
  for (std::size_t i = 1; i < N; ++i) p = _mm256_fmadd_ps(p, x, broadcast8(c[i]));
  return p;
}

REMAPDP_TARGET_AVX2 inline ExpParts8 exp_parts_avx2(__m256 x) {
  const __m256 n = _mm256_round_ps(_mm256_mul_ps(x, broadcast8(kLog2e)), _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  __m256 r = _mm256_fnmadd_ps(n, broadcast8(kLn2High), x);
  r = _mm256_fnmadd_ps(n, broadcast8(kLn2Low), r);
  return {n, r, horner_avx2(r, kExpPolynomial)};
}

// y * 2^n for integral n in [-126, 127], through the exponent field of 2^n: what scalef computes
// there (one rounding, only where y * 2^n is subnormal).
REMAPDP_TARGET_AVX2 inline __m256 scale_by_pow2_avx2(__m256 y, __m256 n) {
  const __m256i bits = _mm256_slli_epi32(_mm256_add_epi32(_mm256_cvtps_epi32(n), _mm256_set1_epi32(127)), 23);
  return _mm256_mul_ps(y, _mm256_castsi256_ps(bits));
}

// exp(x) for x clamped to [-87.5, 88]: exp_avx512's rounding, with n <= 127 (88.5 would give 128,
// which the exponent field cannot hold; softmax's arguments are never positive).
REMAPDP_TARGET_AVX2 inline __m256 exp_avx2(__m256 x) {
  const ExpParts8 e = exp_parts_avx2(_mm256_min_ps(_mm256_max_ps(x, broadcast8(-87.5f)), broadcast8(88.0f)));
  const __m256 y = _mm256_add_ps(_mm256_fmadd_ps(_mm256_mul_ps(e.p, e.r), e.r, e.r), broadcast8(1.0f));
  return scale_by_pow2_avx2(y, e.n);
}

// erf_avx512 in 8 lanes.
REMAPDP_TARGET_AVX2 inline __m256 erf_avx2(__m256 x) {
  x = _mm256_min_ps(_mm256_max_ps(x, broadcast8(-4.0f)), broadcast8(4.0f));
  const __m256 x2 = _mm256_mul_ps(x, x);
  return _mm256_div_ps(_mm256_mul_ps(x, horner_avx2(x2, kErfNumerator)), horner_avx2(x2, kErfDenominator));
}

// The lanes of x[i, i + 8) below n, as a mask and as a load that reads zeros past n. Only a
// row's tail is masked: AMD's Zen cores take about 5 times as long for vmaskmovps stores as for
// plain ones (docs/benchmarks.md, "AVX2 tails").
struct Half {
  __m256 mask;
  __m256 values;
};
REMAPDP_TARGET_AVX2 inline Half load_half(const float* x, std::size_t i, std::size_t n) {
  if (i + 8 <= n) return {_mm256_castsi256_ps(_mm256_set1_epi32(-1)), _mm256_loadu_ps(x + i)};
  const __m256i mask = lane_mask_avx2(int(n - std::min(i, n)), 0);
  return {_mm256_castsi256_ps(mask), _mm256_maskload_ps(x + std::min(i, n), mask)};
}
REMAPDP_TARGET_AVX2 inline void store_half(float* x, std::size_t i, std::size_t n, const Half& h, __m256 v) {
  if (i + 8 <= n) _mm256_storeu_ps(x + i, v);
  else if (i < n) _mm256_maskstore_ps(x + i, _mm256_castps_si256(h.mask), v);
}

// _mm512_reduce_add_ps of the 16 lanes (lo, hi): the same tree, so the same sum.
REMAPDP_TARGET_AVX2 inline float reduce_add_avx2(__m256 lo, __m256 hi) {
  const __m256 s8 = _mm256_add_ps(hi, lo);
  const __m128 s4 = _mm_add_ps(_mm256_extractf128_ps(s8, 1), _mm256_castps256_ps128(s8));
  const __m128 s2 = _mm_add_ps(s4, _mm_shuffle_ps(s4, s4, _MM_SHUFFLE(1, 0, 3, 2)));
  return _mm_cvtss_f32(s2) + _mm_cvtss_f32(_mm_shuffle_ps(s2, s2, _MM_SHUFFLE(1, 1, 1, 1)));
}
REMAPDP_TARGET_AVX2 inline float reduce_max_avx2(__m256 v) {
  const __m128 m4 = _mm_max_ps(_mm256_extractf128_ps(v, 1), _mm256_castps256_ps128(v));
  const __m128 m2 = _mm_max_ps(m4, _mm_shuffle_ps(m4, m4, _MM_SHUFFLE(1, 0, 3, 2)));
  return std::fmax(_mm_cvtss_f32(m2), _mm_cvtss_f32(_mm_shuffle_ps(m2, m2, _MM_SHUFFLE(1, 1, 1, 1))));
}

REMAPDP_TARGET_AVX2 inline void softmax_row_avx2(float* x, std::size_t n, float scale) {
  const __m256 lowest = broadcast8(-INFINITY);
  __m256 vmax = lowest;
  for (std::size_t i = 0; i < n; i += 8) {
    const Half h = load_half(x, i, n);
    vmax = _mm256_max_ps(vmax, _mm256_blendv_ps(lowest, h.values, h.mask));
  }
  const __m256 max = broadcast8(reduce_max_avx2(vmax));
  const __m256 vscale = broadcast8(scale);
  __m256 sum_lo = _mm256_setzero_ps(), sum_hi = _mm256_setzero_ps();
  for (std::size_t i = 0; i < n; i += 16) {
    for (std::size_t half = 0; half < 2; ++half) {
      const Half h = load_half(x, i + 8 * half, n);
      const __m256 e = _mm256_and_ps(exp_avx2(_mm256_mul_ps(_mm256_sub_ps(h.values, max), vscale)), h.mask);
      __m256& sum = half == 0 ? sum_lo : sum_hi;
      sum = _mm256_add_ps(sum, e);
      store_half(x, i + 8 * half, n, h, e);
    }
  }
  const __m256 inv = broadcast8(1.0f / reduce_add_avx2(sum_lo, sum_hi));
  for (std::size_t i = 0; i < n; i += 8) {
    const Half h = load_half(x, i, n);
    store_half(x, i, n, h, _mm256_mul_ps(h.values, inv));
  }
}

REMAPDP_TARGET_AVX2 inline void gelu_row_avx2(float* x, std::size_t n) {
  const __m256 half = broadcast8(0.5f);
  const __m256 one = broadcast8(1.0f);
  const __m256 alpha = broadcast8(static_cast<float>(M_SQRT1_2));
  for (std::size_t i = 0; i < n; i += 8) {
    const Half h = load_half(x, i, n);
    const __m256 v = h.values;
    const __m256 g = _mm256_mul_ps(_mm256_mul_ps(v, half), _mm256_add_ps(one, erf_avx2(_mm256_mul_ps(v, alpha))));
    store_half(x, i, n, h, g);
  }
}

REMAPDP_TARGET_AVX2 inline void layer_norm_row_avx2(const float* x, float* y, std::size_t n, const float* gamma,
                                                     const float* beta, float eps) {
  __m256 sum_lo = _mm256_setzero_ps(), sum_hi = _mm256_setzero_ps();
  for (std::size_t i = 0; i < n; i += 16) {
    sum_lo = _mm256_add_ps(sum_lo, load_half(x, i, n).values);
    sum_hi = _mm256_add_ps(sum_hi, load_half(x, i + 8, n).values);
  }
  const float mean = reduce_add_avx2(sum_lo, sum_hi) / static_cast<float>(n);
  const __m256 vmean = broadcast8(mean);
  __m256 sq_lo = _mm256_setzero_ps(), sq_hi = _mm256_setzero_ps();
  for (std::size_t i = 0; i < n; i += 16) {
    const Half lo = load_half(x, i, n), hi = load_half(x, i + 8, n);
    const __m256 d_lo = _mm256_and_ps(_mm256_sub_ps(lo.values, vmean), lo.mask);
    const __m256 d_hi = _mm256_and_ps(_mm256_sub_ps(hi.values, vmean), hi.mask);
    sq_lo = _mm256_fmadd_ps(d_lo, d_lo, sq_lo);
    sq_hi = _mm256_fmadd_ps(d_hi, d_hi, sq_hi);
  }
  const float rstd = 1.0f / std::sqrt(reduce_add_avx2(sq_lo, sq_hi) / static_cast<float>(n) + eps);
  const __m256 vrstd = broadcast8(rstd);
  for (std::size_t i = 0; i < n; i += 8) {
    const Half h = load_half(x, i, n);
    const __m256 d = _mm256_mul_ps(_mm256_sub_ps(h.values, vmean), vrstd);
    const __m256 out = _mm256_fmadd_ps(d, load_half(gamma, i, n).values, load_half(beta, i, n).values);
    store_half(y, i, n, h, out);
  }
}

REMAPDP_TARGET_AVX2 inline void residual_add_row_avx2(float* x, const float* y, const float* scale, std::size_t n) {
  for (std::size_t i = 0; i < n; i += 8) {
    const Half h = load_half(x, i, n);
    __m256 term = load_half(y, i, n).values;
    if (scale != nullptr) term = _mm256_mul_ps(term, load_half(scale, i, n).values);
    store_half(x, i, n, h, _mm256_add_ps(h.values, term));
  }
}
REMAPDP_X86_KERNELS_END
#endif  // REMAPDP_X86

// ---- dispatch ------------------------------------------------------------------------------

// softmax_row then round_row_to_bf16, for the ISAs without a fused kernel.
template <void (*Softmax)(float*, std::size_t, float), void (*Round)(const float*, std::size_t, std::uint16_t*)>
void softmax_then_round(float* x, std::size_t n, float scale, std::uint16_t* dst) {
  Softmax(x, n, scale);
  Round(x, n, dst);
}

// The row kernels of one ISA, picked once from it.
struct VectorKernels {
  void (*softmax_row)(float* x, std::size_t n, float scale);
  void (*softmax_row_to_bf16)(float* x, std::size_t n, float scale, std::uint16_t* dst);
  void (*gelu_row)(float* x, std::size_t n);
  void (*layer_norm_row)(const float* x, float* y, std::size_t n, const float* gamma, const float* beta, float eps);
  void (*residual_add_row)(float* x, const float* y, const float* scale, std::size_t n);
  void (*round_row_to_bf16)(const float* src, std::size_t n, std::uint16_t* dst);
};

inline const VectorKernels& vector_kernels(Isa isa) {
  static const VectorKernels scalar{&softmax_row_scalar,        &softmax_then_round<&softmax_row_scalar,
                                                                                    &round_row_to_bf16_scalar>,
                                    &gelu_row_scalar,           &layer_norm_row_scalar,
                                    &residual_add_row_scalar,   &round_row_to_bf16_scalar};
#ifdef REMAPDP_X86
  static const VectorKernels avx2{&softmax_row_avx2,      &softmax_then_round<&softmax_row_avx2, &round_row_to_bf16_scalar>,
                                  &gelu_row_avx2,         &layer_norm_row_avx2,
                                  &residual_add_row_avx2, &round_row_to_bf16_scalar};
  static const bool bf16 = runs_avx512_bf16(Isa::kAvx512);
  static const VectorKernels avx512{
      &softmax_row_avx512,
      bf16 ? &softmax_row_to_bf16_avx512 : &softmax_then_round<&softmax_row_avx512, &round_row_to_bf16_scalar>,
      &gelu_row_avx512,
      &layer_norm_row_avx512,
      &residual_add_row_avx512,
      bf16 ? &round_row_to_bf16_avx512 : &round_row_to_bf16_scalar};
  if (isa == Isa::kAvx512) return avx512;
  if (isa == Isa::kAvx2) return avx2;
#endif
  (void)isa;
  return scalar;
}

inline void softmax_row(Isa isa, float* x, std::size_t n, float scale) { vector_kernels(isa).softmax_row(x, n, scale); }

// softmax_row, then the probabilities rounded to bf16 into dst (round_row_to_bf16's layout: a
// zero completes an odd last pair). x is scratch: what it holds afterwards is unspecified.
inline void softmax_row_to_bf16(Isa isa, float* x, std::size_t n, float scale, std::uint16_t* dst) {
  vector_kernels(isa).softmax_row_to_bf16(x, n, scale, dst);
}

inline void gelu_row(Isa isa, float* x, std::size_t n) { vector_kernels(isa).gelu_row(x, n); }

inline void layer_norm_row(Isa isa, const float* x, float* y, std::size_t n, const float* gamma, const float* beta,
                           float eps) {
  vector_kernels(isa).layer_norm_row(x, y, n, gamma, beta, eps);
}

inline void residual_add_row(Isa isa, float* x, const float* y, const float* scale, std::size_t n) {
  vector_kernels(isa).residual_add_row(x, y, scale, n);
}

}  // namespace remapdp::nn::kernels
