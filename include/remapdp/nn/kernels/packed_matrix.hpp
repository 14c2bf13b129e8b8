// PackedMatrix: the B operand of a GEMM (K x N) in the layout its microkernel streams.
//
// Layout: N is cut into panels of NR columns (the ISA's tile width, zero-padded at the right);
// panel p holds K rows of NR values contiguously, so a K block of a panel is one linear read.
// Weights are packed once at load time, float32 or bfloat16; attention packs its K and V per head
// into storage reserved at load time.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "remapdp/core/aligned_buffer.hpp"
#include "remapdp/core/bf16.hpp"
#include "remapdp/core/cpu_features.hpp"
#include "remapdp/core/error.hpp"
#include "remapdp/nn/kernels/microkernels.hpp"
#include "remapdp/nn/tensor.hpp"

namespace remapdp::nn {

enum class WeightFormat { kF32, kBF16 };

inline const char* weight_format_name(WeightFormat f) { return f == WeightFormat::kBF16 ? "bf16" : "f32"; }

class PackedMatrix {
 public:
  PackedMatrix() : PackedMatrix(cpu_features().best_isa(), WeightFormat::kF32) {}
  PackedMatrix(Isa isa, WeightFormat format)
      : isa_(isa), format_(format), nr_(static_cast<std::size_t>(kernels::tile_shape(isa).nr)) {}

  // B = W^T for a PyTorch Linear weight W of n x k (row-major): B(kk, j) = W(j, kk).
  static PackedMatrix from_weight(ConstMatrixRef w, Isa isa = cpu_features().best_isa(),
                                  WeightFormat format = WeightFormat::kF32) {
    PackedMatrix packed(isa, format);
    packed.pack_transposed(w);
    return packed;
  }

  // Storage for up to k x n without later allocation.
  void reserve(std::size_t k, std::size_t n) { resize(k, n); }

  // B = src^T, src of n x k.
  void pack_transposed(ConstMatrixRef src) {
    resize(src.cols, src.rows);
    for (std::size_t p = 0; p < panels(); ++p) {
      const std::size_t j0 = p * nr_;
      const std::size_t width = std::min(nr_, n_ - j0);
      if (format_ == WeightFormat::kF32) {
        float* out = f32_.data() + p * k_ * nr_;
        for (std::size_t j = 0; j < width; ++j) {
          const float* row = src.row(j0 + j);
          for (std::size_t kk = 0; kk < k_; ++kk) out[kk * nr_ + j] = row[kk];
        }
        for (std::size_t j = width; j < nr_; ++j)
          for (std::size_t kk = 0; kk < k_; ++kk) out[kk * nr_ + j] = 0.0f;
      } else {
        std::uint16_t* out = bf16_.data() + p * k_ * nr_;
        for (std::size_t j = 0; j < nr_; ++j) {
          const float* row = j < width ? src.row(j0 + j) : nullptr;
          for (std::size_t kk = 0; kk < k_; ++kk) out[kk * nr_ + j] = row ? float_to_bf16(row[kk]) : 0;
        }
      }
    }
  }

  // B = src, src of k x n.
  void pack(ConstMatrixRef src) {
    resize(src.rows, src.cols);
    for (std::size_t p = 0; p < panels(); ++p) {
      const std::size_t j0 = p * nr_;
      const std::size_t width = std::min(nr_, n_ - j0);
      for (std::size_t kk = 0; kk < k_; ++kk) {
        const float* row = src.row(kk) + j0;
        if (format_ == WeightFormat::kF32) {
          float* out = f32_.data() + (p * k_ + kk) * nr_;
          std::memcpy(out, row, width * sizeof(float));
          for (std::size_t j = width; j < nr_; ++j) out[j] = 0.0f;
        } else {
          std::uint16_t* out = bf16_.data() + (p * k_ + kk) * nr_;
          for (std::size_t j = 0; j < nr_; ++j) out[j] = j < width ? float_to_bf16(row[j]) : 0;
        }
      }
    }
  }

  std::size_t k() const { return k_; }
  std::size_t n() const { return n_; }
  std::size_t nr() const { return nr_; }
  std::size_t panels() const { return (n_ + nr_ - 1) / nr_; }
  Isa isa() const { return isa_; }
  WeightFormat format() const { return format_; }
  // Panel p from row kk on: float* or std::uint16_t* by format().
  const void* panel(std::size_t p, std::size_t kk) const {
    const std::size_t offset = (p * k_ + kk) * nr_;
    if (format_ == WeightFormat::kF32) return f32_.data() + offset;
    return bf16_.data() + offset;
  }
  std::size_t bytes() const { return format_ == WeightFormat::kF32 ? f32_.size() * 4 : bf16_.size() * 2; }

 private:
  void resize(std::size_t k, std::size_t n) {
    k_ = k;
    n_ = n;
    const std::size_t count = panels() * k_ * nr_;
    if (format_ == WeightFormat::kF32) f32_.resize(count);
    else bf16_.resize(count);
  }

  Isa isa_;
  WeightFormat format_;
  std::size_t nr_;
  std::size_t k_ = 0;
  std::size_t n_ = 0;
  AlignedBuffer<float> f32_;
  AlignedBuffer<std::uint16_t> bf16_;
};

}  // namespace remapdp::nn
