// WeightFormat: how a policy's matrices are stored and multiplied (published float32, or bf16).
#pragma once

namespace remapdp::nn {

// kF32: float32 weights. kBF16: bfloat16 weights widened in the microkernel (activations and
// accumulation float32, exact products of the stored weights). kBF16Dot: bfloat16 weights and
// activations rounded to bfloat16 per GEMM, multiplied by AVX512-BF16's vdpbf16ps at about twice
// the float32 rate; results differ from float32 by about 1e-2 relative. AVX512-BF16 machines only.
enum class WeightFormat { kF32, kBF16, kBF16Dot };

inline const char* weight_format_name(WeightFormat f) {
  return f == WeightFormat::kBF16Dot ? "bf16-dot" : f == WeightFormat::kBF16 ? "bf16" : "f32";
}

}  // namespace remapdp::nn
