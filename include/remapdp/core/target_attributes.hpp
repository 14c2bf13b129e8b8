// Per-function ISA targets, so the SDK is built without -march and picks its kernels at run time.
#pragma once

#if defined(__x86_64__) || defined(__i386__)
#define REMAPDP_TARGET_AVX2 __attribute__((target("avx2,fma")))
#define REMAPDP_TARGET_AVX512 __attribute__((target("avx512f,avx512bw,avx512dq,avx512vl,fma")))
#define REMAPDP_TARGET_AVX512_BF16 __attribute__((target("avx512f,avx512bw,avx512dq,avx512vl,avx512bf16,fma")))
#endif
