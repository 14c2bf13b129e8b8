// REMAPDP_EXACT_FLOAT: keeps a*b+c as two roundings inside a function, whatever the user's flags.
//
// The published views are bit-exact functions of numpy's float32/float64 arithmetic; a fused
// multiply-add (GCC contracts by default, -std=c++17 included, wherever FMA is enabled) changes
// a last bit, which moves a point across a voxel or pixel boundary.
#pragma once

#if defined(__clang__)
// Clang: no such attribute; REMAPDP_EXACT_FLOAT_BODY (first in each such body) does it.
// GCC never inlines a function with the attribute into one without it: put it on whole loops.
#define REMAPDP_EXACT_FLOAT
#define REMAPDP_EXACT_FLOAT_BODY _Pragma("clang fp contract(off)")
#elif defined(__GNUC__)
#define REMAPDP_EXACT_FLOAT __attribute__((optimize("fp-contract=off")))
#define REMAPDP_EXACT_FLOAT_BODY
#else
#define REMAPDP_EXACT_FLOAT
#define REMAPDP_EXACT_FLOAT_BODY
#endif

// The same, for the AVX2 and AVX-512 kernels (chosen at run time from remapdp::cpu_features());
// Clang's still need REMAPDP_EXACT_FLOAT_BODY.
#if defined(__clang__)
#define REMAPDP_AVX2_EXACT_FLOAT __attribute__((target("avx2")))
#define REMAPDP_AVX512_EXACT_FLOAT __attribute__((target("avx512f,avx512bw,avx512dq,avx512vl")))
#elif defined(__GNUC__)
#define REMAPDP_AVX2_EXACT_FLOAT __attribute__((target("avx2"), optimize("fp-contract=off")))
#define REMAPDP_AVX512_EXACT_FLOAT \
  __attribute__((target("avx512f,avx512bw,avx512dq,avx512vl"), optimize("fp-contract=off")))
#endif

// Whether this compiler can build the AVX2 and AVX-512 kernels (x86-64 GCC or Clang).
#if (defined(__GNUC__) || defined(__clang__)) && defined(__x86_64__)
#define REMAPDP_HAVE_X86_KERNELS 1
#else
#define REMAPDP_HAVE_X86_KERNELS 0
#endif

// Around SIMD kernel definitions: GCC 12's own intrinsic headers trip -Wmaybe-uninitialized
// (_mm512_undefined_*, GCC bug 105593) in every function that inlines them.
#if defined(__GNUC__) && !defined(__clang__)
#define REMAPDP_X86_KERNELS_BEGIN \
  _Pragma("GCC diagnostic push") _Pragma("GCC diagnostic ignored \"-Wmaybe-uninitialized\"") \
      _Pragma("GCC diagnostic ignored \"-Wuninitialized\"")
#define REMAPDP_X86_KERNELS_END _Pragma("GCC diagnostic pop")
#else
#define REMAPDP_X86_KERNELS_BEGIN
#define REMAPDP_X86_KERNELS_END
#endif
