// Fusion: the modality fusion stage shared by all views (published-semantics.md §2, prefix obs_encoder.):
//   x = [rgb_proj(rgb tokens) + modality_embed[0, 0] | pmp_proj(pmp tokens) + modality_embed[0, 1]]
//   x = fusion_transformer(x)   (post-norm nn.TransformerEncoderLayer blocks)
//   feature = mean of x over its tokens.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "remapdp/core/aligned_buffer.hpp"
#include "remapdp/io/model_config.hpp"
#include "remapdp/io/published_names.hpp"
#include "remapdp/nn/layers.hpp"
#include "remapdp/nn/tensor.hpp"
#include "remapdp/nn/transformer_block.hpp"
#include "remapdp/nn/weight_loader.hpp"

namespace remapdp::nn {

struct FusionShape {
  std::size_t rgb_tokens;
  std::size_t rgb_width;
  std::size_t pmp_tokens;
  std::size_t pmp_width;
  BlockShape block;  // tokens = rgb_tokens + pmp_tokens
  std::size_t depth;
  float eps;

  // Multiply-adds in FLOPs: both token projections and the blocks.
  double flops() const {
    const double d = double(block.width);
    return 2.0 * d * double(rgb_tokens * rgb_width + pmp_tokens * pmp_width) + double(depth) * block.flops();
  }
};

struct FusionWorkspace {
  FusionWorkspace() = default;
  FusionWorkspace(const FusionShape& s, const PackingOptions& packing)
      : x{s.block.tokens, s.block.width}, column_sums(s.block.width), blocks(s.block, packing) {}
  Tensor x;
  AlignedBuffer<double> column_sums;
  TransformerWorkspace blocks;
};

class Fusion {
 public:
  Fusion() = default;
  Fusion(const WeightLoader& w, const FusionShape& s)
      : shape_(s),
        rgb_proj_(w.linear(io::EncoderNames::rgb_proj(), s.block.width, s.rgb_width)),
        pmp_proj_(w.linear(io::EncoderNames::pmp_proj(), s.block.width, s.pmp_width)),
        modality_embed_(w.values(io::EncoderNames::modality_embed(), {1, 2, std::int64_t(s.block.width)})) {
    require(s.block.tokens == s.rgb_tokens + s.pmp_tokens, "fusion: token count mismatch");
    for (std::size_t i = 0; i < s.depth; ++i)
      blocks_.emplace_back(w, PostNormBlock::Names{io::EncoderNames::fusion_layer(i)}, s.block, s.eps);
  }

  // The "fusion" config block with the two token matrices' sizes.
  static FusionShape shape_of(const io::FusionConfig& c, std::size_t rgb_tokens, std::size_t rgb_width,
                              std::size_t pmp_tokens, std::size_t pmp_width) {
    return FusionShape{rgb_tokens, rgb_width, pmp_tokens, pmp_width,
                       BlockShape{rgb_tokens + pmp_tokens, c.d_model, c.num_heads, c.ff_dim}, c.depth, c.ln_eps};
  }

  const FusionShape& shape() const { return shape_; }
  std::size_t width() const { return shape_.block.width; }
  // Packed matrix bytes, what a forward streams.
  std::size_t weight_bytes() const {
    std::size_t bytes = rgb_proj_.weight_bytes() + pmp_proj_.weight_bytes();
    for (const PostNormBlock& b : blocks_) bytes += b.weight_bytes();
    return bytes;
  }

  // feature (width() values) from one view's rgb tokens and pointmap tokens.
  void forward(ConstMatrixRef rgb, ConstMatrixRef pmp, float* feature, FusionWorkspace& ws, const Context& ctx) const {
    const std::size_t d = width();
    MatrixRef x = ws.x.matrix();
    MatrixRef top = x.middle_rows(0, shape_.rgb_tokens);
    MatrixRef bottom = x.middle_rows(shape_.rgb_tokens, shape_.pmp_tokens);
    rgb_proj_.forward(rgb, top, ctx);
    pmp_proj_.forward(pmp, bottom, ctx);
    add_to_rows(top, modality_embed_.data(), ctx);
    add_to_rows(bottom, modality_embed_.data() + d, ctx);
    for (const PostNormBlock& block : blocks_) block.forward(x, ws.blocks, ctx);
    // Column means accumulated in double: one rounding, independent of the thread count.
    double* sums = ws.column_sums.data();
    for (std::size_t c = 0; c < d; ++c) sums[c] = 0.0;
    for (std::size_t r = 0; r < x.rows; ++r)
      for (std::size_t c = 0; c < d; ++c) sums[c] += x(r, c);
    for (std::size_t c = 0; c < d; ++c) feature[c] = static_cast<float>(sums[c] / static_cast<double>(x.rows));
  }

 private:
  static void add_to_rows(MatrixRef m, const float* row, const Context& ctx) {
    for_each_row(ctx, m.rows,
                 [&](std::size_t r) { kernels::residual_add_row(ctx.isa, m.row(r), row, nullptr, m.cols); });
  }

  FusionShape shape_{};
  Linear rgb_proj_;
  Linear pmp_proj_;
  std::vector<float> modality_embed_;
  std::vector<PostNormBlock> blocks_;
};

}  // namespace remapdp::nn
