// Transformer layers on token matrices (tokens x channels): Linear, LayerNorm, exact GELU, softmax,
// multi-head attention, patch embedding, residual adds.
//
// Weights are packed at construction; forward calls write into caller-provided matrices and
// workspaces sized at load time, so they never touch the heap. Row kernels split rows across the
// pool and GEMMs split output tiles, so every result is bit-identical for any thread count.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "remapdp/core/aligned_buffer.hpp"
#include "remapdp/core/error.hpp"
#include "remapdp/core/isa.hpp"
#include "remapdp/core/thread_pool.hpp"
#include "remapdp/nn/kernels/gemm.hpp"
#include "remapdp/nn/kernels/packed_matrix.hpp"
#include "remapdp/nn/kernels/vector_math.hpp"
#include "remapdp/nn/tensor.hpp"

namespace remapdp::nn {

// Where a forward call runs: the pool (nullptr: the calling thread), the row kernels' ISA, and
// the buffer that bf16-dot GEMMs round their activations into (needed only with kBF16Dot weights).
struct Context {
  ThreadPool* pool = nullptr;
  Isa isa = cpu_features().best_isa();
  AlignedBuffer<std::uint16_t>* bf16_activations = nullptr;
};

// How weights are packed at load: the GEMM's ISA and the stored precision.
struct PackingOptions {
  Isa isa = cpu_features().best_isa();
  WeightFormat format = WeightFormat::kF32;
};

// body(r) for every row r, rows split statically across the pool.
template <typename Body>
void for_each_row(const Context& ctx, std::size_t rows, Body&& body) {
  auto range = [&](std::size_t begin, std::size_t end) {
    for (std::size_t r = begin; r < end; ++r) body(r);
  };
  if (ctx.pool != nullptr && ctx.pool->size() > 1) ctx.pool->parallel_for(rows, range);
  else range(0, rows);
}

// Where an activation's bf16 copy goes, for the bf16-dot GEMM that reads it next (Linear::
// rounded_input); data nullptr: no copy wanted.
struct RoundedRows {
  std::uint16_t* data = nullptr;
  std::size_t stride = 0;  // the GEMM's padded depth: whole bf16 pairs
};

// Row r of an activation, rounded to bf16, into row r of `rounded` if it is wanted: the row kernels
// below write it while their output row is in L1, so the GEMM skips its own rounding pass.
inline void round_row_into(const kernels::VectorKernels& k, const float* row, std::size_t cols, RoundedRows rounded,
                           std::size_t r) {
  if (rounded.data != nullptr) k.round_row_to_bf16(row, cols, rounded.data + r * rounded.stride);
}

// y = x W^T + b, PyTorch's nn.Linear with W of out x in.
class Linear {
 public:
  Linear() = default;
  Linear(ConstMatrixRef weight, std::vector<float> bias, const PackingOptions& packing = {})
      : weight_(PackedMatrix::from_weight(weight, packing.isa, packing.format)), bias_(std::move(bias)) {
    require(bias_.empty() || bias_.size() == weight.rows, "Linear: bias has ", bias_.size(), " values, weight has ",
            weight.rows, " rows");
  }
  std::size_t in_features() const { return weight_.k(); }
  std::size_t out_features() const { return weight_.n(); }
  const PackedMatrix& weight() const { return weight_; }
  // Packed weight bytes, what a forward streams.
  std::size_t weight_bytes() const { return weight_.bytes(); }

  void forward(ConstMatrixRef x, MatrixRef y, const Context& ctx) const {
    gemm(x, weight_, bias_.empty() ? nullptr : bias_.data(), y, ctx.pool, false, ctx.bf16_activations);
  }

  // Where the producer of x (`rows` rows) should write x rounded to bf16 for forward_rounded():
  // ctx's bf16 buffer (sized for them, as gemm() would) when these weights are bf16-dot, else no
  // copy (forward_rounded() then runs forward()).
  RoundedRows rounded_input(std::size_t rows, const Context& ctx) const {
    if (weight_.format() != WeightFormat::kBF16Dot || ctx.bf16_activations == nullptr) return {};
    ctx.bf16_activations->resize(rows * weight_.padded_k());
    return {ctx.bf16_activations->data(), weight_.padded_k()};
  }
  // forward(x, y) where `rounded` holds x as rounded_input() asked.
  void forward_rounded(ConstMatrixRef x, RoundedRows rounded, MatrixRef y, const Context& ctx) const {
    if (rounded.data == nullptr) return forward(x, y, ctx);
    require(x.cols == in_features(), "Linear: input has ", x.cols, " columns, weight has ", in_features());
    gemm_bf16_dot(rounded.data, rounded.stride, x.rows, weight_, bias_.empty() ? nullptr : bias_.data(), y, ctx.pool);
  }

 private:
  PackedMatrix weight_;
  std::vector<float> bias_;
};

// x += y needs y to be x's shape.
inline void require_residual_shape(ConstMatrixRef x, ConstMatrixRef y) {
  require(x.rows == y.rows && x.cols == y.cols, "residual_add: ", x.rows, "x", x.cols, " += ", y.rows, "x", y.cols);
}

// y = (x - mean) / sqrt(var + eps) * gamma + beta over each row (x and y may alias).
class LayerNorm {
 public:
  LayerNorm() = default;
  LayerNorm(std::vector<float> gamma, std::vector<float> beta, float eps)
      : gamma_(std::move(gamma)), beta_(std::move(beta)), eps_(eps) {
    require(gamma_.size() == beta_.size(), "LayerNorm: weight has ", gamma_.size(), " values, bias has ",
            beta_.size());
  }
  std::size_t width() const { return gamma_.size(); }

  // `rounded` (optional): y's bf16 copy for a bf16-dot GEMM (Linear::rounded_input).
  void forward(ConstMatrixRef x, MatrixRef y, const Context& ctx, RoundedRows rounded = {}) const {
    check(x, y);
    const kernels::VectorKernels& k = kernels::vector_kernels(ctx.isa);
    for_each_row(ctx, x.rows, [&](std::size_t r) { normalise_row(k, x.row(r), y.row(r), rounded, r); });
  }

  // x += add (times `scale` per column, as residual_add), then y = norm(x), in one pass over the
  // rows: each row of x is still in L1 when it is normalised. y may alias `add`: a row is added
  // before it is overwritten.
  void forward_after_residual_add(MatrixRef x, ConstMatrixRef add, const float* scale, MatrixRef y,
                                  const Context& ctx, RoundedRows rounded = {}) const {
    require_residual_shape(x, add);
    check(x, y);
    const kernels::VectorKernels& k = kernels::vector_kernels(ctx.isa);
    for_each_row(ctx, x.rows, [&](std::size_t r) {
      k.residual_add_row(x.row(r), add.row(r), scale, x.cols);
      normalise_row(k, x.row(r), y.row(r), rounded, r);
    });
  }

 private:
  void check(ConstMatrixRef x, ConstMatrixRef y) const {
    require(x.cols == width() && y.cols == width() && y.rows == x.rows, "LayerNorm: input is ", x.rows, "x", x.cols,
            ", output ", y.rows, "x", y.cols, ", width ", width());
  }
  void normalise_row(const kernels::VectorKernels& k, const float* in, float* out, RoundedRows rounded,
                     std::size_t r) const {
    k.layer_norm_row(in, out, width(), gamma_.data(), beta_.data(), eps_);
    round_row_into(k, out, width(), rounded, r);
  }

  std::vector<float> gamma_;
  std::vector<float> beta_;
  float eps_ = 1e-5f;
};

// x = GELU(x), the exact (erf) form; `rounded` (optional): its bf16 copy (Linear::rounded_input).
inline void gelu(MatrixRef x, const Context& ctx, RoundedRows rounded = {}) {
  const kernels::VectorKernels& k = kernels::vector_kernels(ctx.isa);
  for_each_row(ctx, x.rows, [&](std::size_t r) {
    k.gelu_row(x.row(r), x.cols);
    round_row_into(k, x.row(r), x.cols, rounded, r);
  });
}

// Each row of x = softmax(scale * row).
inline void softmax_rows(MatrixRef x, float scale, const Context& ctx) {
  const kernels::VectorKernels& k = kernels::vector_kernels(ctx.isa);
  for_each_row(ctx, x.rows, [&](std::size_t r) { k.softmax_row(x.row(r), x.cols, scale); });
}

// x += y, or x += scale * y with one scale per column (LayerScale) when scale is not nullptr.
inline void residual_add(MatrixRef x, ConstMatrixRef y, const float* scale, const Context& ctx) {
  require_residual_shape(x, y);
  const kernels::VectorKernels& k = kernels::vector_kernels(ctx.isa);
  for_each_row(ctx, x.rows, [&](std::size_t r) { k.residual_add_row(x.row(r), y.row(r), scale, x.cols); });
}

// Query rows per attention block, in microkernel tiles: one block's scores stay in L2 however
// many tokens there are (512 in the fusion stage: a whole head's scores would be 1 MiB).
inline std::size_t attention_row_block(Isa isa) { return 4 * static_cast<std::size_t>(kernels::tile_shape(isa).mr); }

// Per-head scratch of attention: a block of one head's scores, its packed keys and values, and
// for bf16-dot weights the bf16 copies the products read (qkv rounded once, the probabilities).
struct AttentionWorkspace {
  AttentionWorkspace() = default;
  AttentionWorkspace(std::size_t max_tokens, std::size_t heads, std::size_t head_dim, const PackingOptions& packing)
      : max_tokens(max_tokens),
        row_block(attention_row_block(packing.isa)),
        // bf16 pairs must not straddle two heads.
        bf16_products(packing.format == WeightFormat::kBF16Dot && head_dim % 2 == 0) {
    const WeightFormat format = bf16_products ? WeightFormat::kBF16Dot : WeightFormat::kF32;
    const std::size_t block = std::min(row_block, max_tokens);
    for (std::size_t h = 0; h < heads; ++h) {
      scores.emplace_back(std::vector<std::size_t>{block, score_stride(max_tokens)});
      keys.emplace_back(packing.isa, format);
      keys.back().reserve(head_dim, max_tokens);
      values.emplace_back(packing.isa, format);
      values.back().reserve(max_tokens, head_dim);
      if (bf16_products) probabilities.emplace_back(block * (max_tokens + 1));
    }
    if (bf16_products) qkv_bf16.resize(max_tokens * 3 * heads * head_dim);
  }
  // Rows of scores start 64-byte aligned: softmax on DINOv2's 257-token rows is markedly slower
  // on rows 257 floats apart, whose vectors straddle cache lines (docs/design/encoder-threads.md,
  // "Attention").
  static std::size_t score_stride(std::size_t tokens) { return (tokens + 15) / 16 * 16; }
  MatrixRef score_block(std::size_t h, std::size_t rows, std::size_t tokens) {
    return MatrixRef(scores[h].data(), rows, tokens, score_stride(tokens));
  }

  std::size_t max_tokens = 0;
  std::size_t row_block = 0;
  bool bf16_products = false;  // the two products in bf16-dot (with bf16-dot weights)
  std::vector<Tensor> scores;
  std::vector<PackedMatrix> keys;
  std::vector<PackedMatrix> values;
  std::vector<AlignedBuffer<std::uint16_t>> probabilities;
  AlignedBuffer<std::uint16_t> qkv_bf16;
};

namespace detail {
// Where head h's queries, keys and values start in a qkv row, and the head's width.
struct HeadColumns {
  std::size_t q, k, v, width;
  HeadColumns(std::size_t h, std::size_t model_width, std::size_t head_dim)
      : q(h * head_dim), k(model_width + q), v(2 * model_width + q), width(head_dim) {}
};

// fn(first, rows) for each block of query rows.
template <typename Fn>
void for_each_query_block(std::size_t tokens, std::size_t row_block, Fn&& fn) {
  for (std::size_t first = 0; first < tokens; first += row_block) fn(first, std::min(row_block, tokens - first));
}

// One head in float32: out[:, head] = softmax(scale * Q K^T) V.
inline void attention_head(ConstMatrixRef qkv, std::size_t h, const HeadColumns& c, float scale, MatrixRef out,
                           AttentionWorkspace& ws, const kernels::VectorKernels& k) {
  const std::size_t tokens = qkv.rows;
  ws.keys[h].pack_transposed(qkv.block(0, tokens, c.k, c.width));
  ws.values[h].pack(qkv.block(0, tokens, c.v, c.width));
  for_each_query_block(tokens, ws.row_block, [&](std::size_t first, std::size_t rows) {
    const MatrixRef scores = ws.score_block(h, rows, tokens);
    gemm(qkv.block(first, rows, c.q, c.width), ws.keys[h], nullptr, scores);
    for (std::size_t r = 0; r < rows; ++r) k.softmax_row(scores.row(r), tokens, scale);
    gemm(scores, ws.values[h], nullptr, out.block(first, rows, c.q, c.width));
  });
}

// The same in bf16-dot, from qkv rounded once (tokens rows of ld values); each block's
// probabilities are rounded for the second product.
inline void attention_head_bf16(const std::uint16_t* qkv, std::size_t ld, std::size_t tokens, std::size_t h,
                                const HeadColumns& c, float scale, MatrixRef out, AttentionWorkspace& ws,
                                const kernels::VectorKernels& k) {
  ws.keys[h].pack_transposed_bf16(qkv + c.k, ld, tokens, c.width);
  ws.values[h].pack_bf16(qkv + c.v, ld, tokens, c.width);
  const std::size_t p_stride = tokens + tokens % 2;
  std::uint16_t* p = ws.probabilities[h].data();
  for_each_query_block(tokens, ws.row_block, [&](std::size_t first, std::size_t rows) {
    const MatrixRef scores = ws.score_block(h, rows, tokens);
    gemm_bf16_dot(qkv + first * ld + c.q, ld, rows, ws.keys[h], nullptr, scores);
    for (std::size_t r = 0; r < rows; ++r)
      k.softmax_row_to_bf16(scores.row(r), tokens, scale, p + r * p_stride);
    gemm_bf16_dot(p, p_stride, rows, ws.values[h], nullptr, out.block(first, rows, c.q, c.width));
  });
}
}  // namespace detail

// out[:, head h] = softmax(scale * Q_h K_h^T) V_h, with Q, K, V the three column blocks of qkv
// (tokens x 3D, heads contiguous in each block, as PyTorch's fused projections lay them out).
// Heads run in parallel, each on its own scratch, a block of query rows at a time. A block's
// rows are whole microkernel tiles, so every value is computed exactly as one unblocked product.
inline void multi_head_attention(ConstMatrixRef qkv, std::size_t heads, float scale, MatrixRef out,
                                 AttentionWorkspace& ws, const Context& ctx) {
  const std::size_t tokens = qkv.rows;
  const std::size_t width = qkv.cols / 3;
  const std::size_t head_dim = width / heads;
  require(qkv.cols == 3 * width && width == heads * head_dim, "attention: qkv has ", qkv.cols,
          " columns, not 3 x ", heads, " heads");
  require(out.rows == tokens && out.cols == width, "attention: output is ", out.rows, "x", out.cols, ", expected ",
          tokens, "x", width);
  require(ws.scores.size() >= heads && ws.max_tokens >= tokens, "attention: workspace holds ", ws.scores.size(),
          " heads of up to ", ws.max_tokens, " tokens, needs ", heads, " of ", tokens);
  const kernels::VectorKernels& k = kernels::vector_kernels(ctx.isa);
  if (!ws.bf16_products) {
    return for_each_row(ctx, heads, [&](std::size_t h) {
      detail::attention_head(qkv, h, detail::HeadColumns(h, width, head_dim), scale, out, ws, k);
    });
  }
  const std::size_t ld = qkv.cols;
  require(ws.qkv_bf16.size() >= tokens * ld, "attention: workspace holds no bf16 copy of ", tokens, " tokens");
  std::uint16_t* qkv_bf16 = ws.qkv_bf16.data();
  for_each_row(ctx, tokens, [&](std::size_t r) { k.round_row_to_bf16(qkv.row(r), ld, qkv_bf16 + r * ld); });
  for_each_row(ctx, heads, [&](std::size_t h) {
    detail::attention_head_bf16(qkv_bf16, ld, tokens, h, detail::HeadColumns(h, width, head_dim), scale, out, ws, k);
  });
}

// Conv2d with kernel = stride = patch (no padding) as im2col + GEMM: (C, H, W) image ->
// (H/p * W/p) x out tokens, patches row-major; weight is PyTorch's (out, C, p, p).
class PatchEmbedding {
 public:
  PatchEmbedding() = default;
  PatchEmbedding(ConstMatrixRef weight, std::vector<float> bias, std::size_t channels, std::size_t patch,
                 const PackingOptions& packing = {})
      : proj_(weight, std::move(bias), packing), channels_(channels), patch_(patch) {
    require(weight.cols == channels * patch * patch, "PatchEmbedding: weight has ", weight.cols,
            " inputs per output, expected ", channels, "x", patch, "x", patch);
  }
  std::size_t patch() const { return patch_; }
  std::size_t out_features() const { return proj_.out_features(); }
  std::size_t weight_bytes() const { return proj_.weight_bytes(); }
  std::size_t patches(std::size_t height, std::size_t width) const { return (height / patch_) * (width / patch_); }

  // columns: scratch of at least patches(height, width) x C p^2 floats.
  void forward(const float* image, std::size_t height, std::size_t width, MatrixRef tokens, Tensor& columns,
               const Context& ctx) const {
    require(height % patch_ == 0 && width % patch_ == 0, "PatchEmbedding: image ", height, "x", width,
            " is not a multiple of the patch size ", patch_);
    const std::size_t grid_w = width / patch_;
    const std::size_t count = patches(height, width);
    const std::size_t depth = channels_ * patch_ * patch_;
    require(columns.numel() >= count * depth, "PatchEmbedding: column scratch too small");
    MatrixRef cols(columns.data(), count, depth);
    for_each_row(ctx, count, [&](std::size_t p) {
      const std::size_t y0 = (p / grid_w) * patch_;
      const std::size_t x0 = (p % grid_w) * patch_;
      float* out = cols.row(p);
      for (std::size_t c = 0; c < channels_; ++c)
        for (std::size_t ky = 0; ky < patch_; ++ky) {
          const float* src = image + (c * height + y0 + ky) * width + x0;
          for (std::size_t kx = 0; kx < patch_; ++kx) *out++ = src[kx];
        }
    });
    proj_.forward(cols, tokens, ctx);
  }

 private:
  Linear proj_;
  std::size_t channels_ = 0;
  std::size_t patch_ = 0;
};

}  // namespace remapdp::nn
