// Row kernels of the transformer: softmax, exact (erf) GELU, LayerNorm, scaled residual add.
//
// Each has an AVX-512 version (16 lanes, exp and erf by polynomials accurate to a few ulp) and a
// scalar version using <cmath>; `isa` picks one (AVX2 machines use the scalar rows: these kernels
// are a few percent of the encoder's time, the GEMMs are the rest).
#pragma once

#include <cmath>
#include <cstddef>

#include "remapdp/core/cpu_features.hpp"
#include "remapdp/nn/kernels/microkernels.hpp"

namespace remapdp::nn::kernels {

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
// GCC 12's intrinsics headers initialise _mm512_undefined_* from themselves, which -Wall reports.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
// ---- AVX-512 rows --------------------------------------------------------------------------

// Cephes' expf before its last step: x = n ln2 + r (|r| <= ln2 / 2, ln2 in two parts) and
// e^r = 1 + r + r^2 p with p the degree-5 polynomial in r. Shared with the U-Net's Mish.
struct ExpParts {
  __m512 n, r, p;
};
REMAPDP_TARGET_AVX512 inline ExpParts exp_parts_avx512(__m512 x) {
  const __m512 n = _mm512_roundscale_ps(_mm512_mul_ps(x, _mm512_set1_ps(1.44269504088896341f)),
                                        _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  __m512 r = _mm512_fnmadd_ps(n, _mm512_set1_ps(0.693359375f), x);
  r = _mm512_fnmadd_ps(n, _mm512_set1_ps(-2.12194440e-4f), r);
  __m512 p = _mm512_set1_ps(1.9875691500e-4f);
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.3981999507e-3f));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(8.3334519073e-3f));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(4.1665795894e-2f));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.6666665459e-1f));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(5.0000001201e-1f));
  return {n, r, p};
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
  __m512 p = _mm512_fmadd_ps(x2, _mm512_set1_ps(-2.72614225801306e-10f), _mm512_set1_ps(2.77068142495902e-08f));
  p = _mm512_fmadd_ps(x2, p, _mm512_set1_ps(-2.10102402082508e-06f));
  p = _mm512_fmadd_ps(x2, p, _mm512_set1_ps(-5.69250639462346e-05f));
  p = _mm512_fmadd_ps(x2, p, _mm512_set1_ps(-7.34990630326855e-04f));
  p = _mm512_fmadd_ps(x2, p, _mm512_set1_ps(-2.95459980854025e-03f));
  p = _mm512_fmadd_ps(x2, p, _mm512_set1_ps(-1.60960333262415e-02f));
  p = _mm512_mul_ps(x, p);
  __m512 q = _mm512_fmadd_ps(x2, _mm512_set1_ps(-1.45660718464996e-05f), _mm512_set1_ps(-2.13374055278905e-04f));
  q = _mm512_fmadd_ps(x2, q, _mm512_set1_ps(-1.68282697438203e-03f));
  q = _mm512_fmadd_ps(x2, q, _mm512_set1_ps(-7.37332916720468e-03f));
  q = _mm512_fmadd_ps(x2, q, _mm512_set1_ps(-1.42647390514189e-02f));
  return _mm512_div_ps(p, q);
}

REMAPDP_TARGET_AVX512 inline __mmask16 tail_mask(std::size_t remaining) {
  return remaining >= 16 ? __mmask16(0xffff) : __mmask16((1u << remaining) - 1u);
}

REMAPDP_TARGET_AVX512 inline void softmax_row_avx512(float* x, std::size_t n, float scale) {
  __m512 vmax = _mm512_set1_ps(-INFINITY);
  for (std::size_t i = 0; i < n; i += 16) {
    const __mmask16 m = tail_mask(n - i);
    vmax = _mm512_mask_max_ps(vmax, m, vmax, _mm512_maskz_loadu_ps(m, x + i));
  }
  const __m512 max = _mm512_set1_ps(_mm512_reduce_max_ps(vmax));
  const __m512 vscale = _mm512_set1_ps(scale);
  __m512 vsum = _mm512_setzero_ps();
  for (std::size_t i = 0; i < n; i += 16) {
    const __mmask16 m = tail_mask(n - i);
    const __m512 e = exp_avx512(_mm512_mul_ps(_mm512_sub_ps(_mm512_maskz_loadu_ps(m, x + i), max), vscale));
    vsum = _mm512_mask_add_ps(vsum, m, vsum, e);
    _mm512_mask_storeu_ps(x + i, m, e);
  }
  const __m512 inv = _mm512_set1_ps(1.0f / _mm512_reduce_add_ps(vsum));
  for (std::size_t i = 0; i < n; i += 16) {
    const __mmask16 m = tail_mask(n - i);
    _mm512_mask_storeu_ps(x + i, m, _mm512_mul_ps(_mm512_maskz_loadu_ps(m, x + i), inv));
  }
}

REMAPDP_TARGET_AVX512 inline void gelu_row_avx512(float* x, std::size_t n) {
  const __m512 half = _mm512_set1_ps(0.5f);
  const __m512 one = _mm512_set1_ps(1.0f);
  const __m512 alpha = _mm512_set1_ps(static_cast<float>(M_SQRT1_2));
  for (std::size_t i = 0; i < n; i += 16) {
    const __mmask16 m = tail_mask(n - i);
    const __m512 v = _mm512_maskz_loadu_ps(m, x + i);
    const __m512 g = _mm512_mul_ps(_mm512_mul_ps(v, half), _mm512_add_ps(one, erf_avx512(_mm512_mul_ps(v, alpha))));
    _mm512_mask_storeu_ps(x + i, m, g);
  }
}

REMAPDP_TARGET_AVX512 inline void layer_norm_row_avx512(const float* x, float* y, std::size_t n,
                                                        const float* gamma, const float* beta, float eps) {
  __m512 vsum = _mm512_setzero_ps();
  for (std::size_t i = 0; i < n; i += 16) vsum = _mm512_add_ps(vsum, _mm512_maskz_loadu_ps(tail_mask(n - i), x + i));
  const float mean = _mm512_reduce_add_ps(vsum) / static_cast<float>(n);
  const __m512 vmean = _mm512_set1_ps(mean);
  __m512 vsq = _mm512_setzero_ps();
  for (std::size_t i = 0; i < n; i += 16) {
    const __mmask16 m = tail_mask(n - i);
    const __m512 d = _mm512_maskz_sub_ps(m, _mm512_maskz_loadu_ps(m, x + i), vmean);
    vsq = _mm512_fmadd_ps(d, d, vsq);
  }
  const float rstd = 1.0f / std::sqrt(_mm512_reduce_add_ps(vsq) / static_cast<float>(n) + eps);
  const __m512 vrstd = _mm512_set1_ps(rstd);
  for (std::size_t i = 0; i < n; i += 16) {
    const __mmask16 m = tail_mask(n - i);
    const __m512 d = _mm512_mul_ps(_mm512_sub_ps(_mm512_maskz_loadu_ps(m, x + i), vmean), vrstd);
    const __m512 out = _mm512_fmadd_ps(d, _mm512_maskz_loadu_ps(m, gamma + i), _mm512_maskz_loadu_ps(m, beta + i));
    _mm512_mask_storeu_ps(y + i, m, out);
  }
}

REMAPDP_TARGET_AVX512 inline void residual_add_row_avx512(float* x, const float* y, const float* scale,
                                                          std::size_t n) {
  for (std::size_t i = 0; i < n; i += 16) {
    const __mmask16 m = tail_mask(n - i);
    __m512 term = _mm512_maskz_loadu_ps(m, y + i);
    if (scale != nullptr) term = _mm512_mul_ps(term, _mm512_maskz_loadu_ps(m, scale + i));
    _mm512_mask_storeu_ps(x + i, m, _mm512_add_ps(_mm512_maskz_loadu_ps(m, x + i), term));
  }
}
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif
#endif  // REMAPDP_X86

// ---- dispatch ------------------------------------------------------------------------------

inline void softmax_row(Isa isa, float* x, std::size_t n, float scale) {
#ifdef REMAPDP_X86
  if (isa == Isa::kAvx512) return softmax_row_avx512(x, n, scale);
#endif
  (void)isa;
  softmax_row_scalar(x, n, scale);
}

inline void gelu_row(Isa isa, float* x, std::size_t n) {
#ifdef REMAPDP_X86
  if (isa == Isa::kAvx512) return gelu_row_avx512(x, n);
#endif
  (void)isa;
  gelu_row_scalar(x, n);
}

inline void layer_norm_row(Isa isa, const float* x, float* y, std::size_t n, const float* gamma, const float* beta,
                           float eps) {
#ifdef REMAPDP_X86
  if (isa == Isa::kAvx512) return layer_norm_row_avx512(x, y, n, gamma, beta, eps);
#endif
  (void)isa;
  layer_norm_row_scalar(x, y, n, gamma, beta, eps);
}

inline void residual_add_row(Isa isa, float* x, const float* y, const float* scale, std::size_t n) {
#ifdef REMAPDP_X86
  if (isa == Isa::kAvx512) return residual_add_row_avx512(x, y, scale, n);
#endif
  (void)isa;
  residual_add_row_scalar(x, y, scale, n);
}

}  // namespace remapdp::nn::kernels
