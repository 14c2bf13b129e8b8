// Per-function ISA targets, so the SDK is built without -march and picks its kernels at run time.
// REMAPDP_X86 marks the builds that have them (and the intrinsics).
#pragma once

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define REMAPDP_X86 1
#define REMAPDP_TARGET_AVX2 __attribute__((target("avx2,fma")))
#define REMAPDP_TARGET_AVX512 __attribute__((target("avx512f,avx512bw,avx512dq,avx512vl,fma")))
#define REMAPDP_TARGET_AVX512_BF16 __attribute__((target("avx512f,avx512bw,avx512dq,avx512vl,avx512bf16,fma")))
#define REMAPDP_TARGET_AVX512_BF16_VBMI \
  __attribute__((target("avx512f,avx512bw,avx512dq,avx512vl,avx512bf16,avx512vbmi,avx512vbmi2,popcnt,fma")))
#endif
