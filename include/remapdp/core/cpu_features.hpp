// CpuFeatures: what the running processor can execute, for run-time kernel dispatch.
#pragma once

#include <cstdlib>
#include <cstring>
#include <string>

namespace remapdp {

enum class Isa { kScalar, kAvx2, kAvx512 };

inline const char* isa_name(Isa isa) {
  switch (isa) {
    case Isa::kAvx512: return "avx512";
    case Isa::kAvx2: return "avx2";
    default: return "scalar";
  }
}

struct CpuFeatures {
  bool avx2_fma = false;
  bool avx512f = false;   // with BW, DQ and VL, which our AVX-512 kernels also use
  bool avx512_bf16 = false;
  bool avx512_vbmi2 = false;  // with VBMI: byte permutes and expands

  static CpuFeatures detect() {
    CpuFeatures f;
#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
    __builtin_cpu_init();
    f.avx2_fma = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
    f.avx512f = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
                __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl");
    f.avx512_bf16 = f.avx512f && __builtin_cpu_supports("avx512bf16");
    f.avx512_vbmi2 =
        f.avx512f && __builtin_cpu_supports("avx512vbmi") && __builtin_cpu_supports("avx512vbmi2");
#endif
    return f;
  }

  // The best ISA this CPU runs, capped by REMAPDP_ISA=scalar|avx2|avx512 (for tests and comparisons).
  Isa best_isa() const {
    Isa best = avx512f ? Isa::kAvx512 : (avx2_fma ? Isa::kAvx2 : Isa::kScalar);
    if (const char* cap = std::getenv("REMAPDP_ISA")) {
      if (std::strcmp(cap, "scalar") == 0) best = Isa::kScalar;
      if (std::strcmp(cap, "avx2") == 0 && best == Isa::kAvx512) best = Isa::kAvx2;
    }
    return best;
  }
};

inline const CpuFeatures& cpu_features() {
  static const CpuFeatures features = CpuFeatures::detect();
  return features;
}

}  // namespace remapdp
