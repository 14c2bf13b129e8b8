// Transformer encoder blocks on a residual stream x (tokens x d), in the two published forms:
//
//   PreNormBlock  (DINOv2):  x += ls1 * attn(norm1(x));  x += ls2 * mlp(norm2(x))
//   PostNormBlock (PyTorch's nn.TransformerEncoderLayer, norm_first=False):
//                            x = norm1(x + attn(x));     x = norm2(x + ff(x))
//
// attention is fused-qkv multi-head self-attention with an output projection; mlp / ff is
// Linear, exact GELU, Linear. Both write only into a TransformerWorkspace sized at load time.
#pragma once

#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

#include "remapdp/io/published_names.hpp"
#include "remapdp/nn/layers.hpp"
#include "remapdp/nn/tensor.hpp"
#include "remapdp/nn/weight_loader.hpp"

namespace remapdp::nn {

struct BlockShape {
  std::size_t tokens;
  std::size_t width;
  std::size_t heads;
  std::size_t hidden;  // feed-forward width

  // Multiply-adds of one block, in FLOPs: qkv, output projection, feed-forward, both attention products.
  double flops() const {
    const double t = double(tokens), d = double(width);
    return 2.0 * t * d * (3 * d + d + 2 * double(hidden)) + 4.0 * t * t * d;
  }
};

// Scratch of one block at a time; a model's blocks run in sequence and share it.
struct TransformerWorkspace {
  TransformerWorkspace() = default;
  TransformerWorkspace(const BlockShape& s, const PackingOptions& packing)
      : h{s.tokens, s.width}, qkv{s.tokens, 3 * s.width}, mixed{s.tokens, s.width}, hidden{s.tokens, s.hidden},
        attention(s.tokens, s.heads, s.width / s.heads, packing) {}
  Tensor h;
  Tensor qkv;
  Tensor mixed;
  Tensor hidden;
  AttentionWorkspace attention;
};

namespace detail {
inline MatrixRef rows_of(Tensor& t, std::size_t rows) { return t.matrix().middle_rows(0, rows); }

// ws.h = proj(attention(qkv(in))) for the first in.rows tokens; `rounded_in`: in's bf16 copy
// (qkv.rounded_input), or none.
inline void self_attention(ConstMatrixRef in, RoundedRows rounded_in, const Linear& qkv, const Linear& proj,
                           std::size_t heads, TransformerWorkspace& ws, const Context& ctx) {
  const std::size_t t = in.rows;
  const float scale = 1.0f / std::sqrt(static_cast<float>(in.cols / heads));
  qkv.forward_rounded(in, rounded_in, rows_of(ws.qkv, t), ctx);
  multi_head_attention(rows_of(ws.qkv, t), heads, scale, rows_of(ws.mixed, t), ws.attention, ctx);
  proj.forward(rows_of(ws.mixed, t), rows_of(ws.h, t), ctx);
}

// ws.h = fc2(gelu(fc1(in))); `rounded_in`: in's bf16 copy (fc1.rounded_input), or none. GELU
// rounds its output for fc2 in the same pass.
inline void feed_forward(ConstMatrixRef in, RoundedRows rounded_in, const Linear& fc1, const Linear& fc2,
                         TransformerWorkspace& ws, const Context& ctx) {
  const std::size_t t = in.rows;
  MatrixRef hidden = rows_of(ws.hidden, t);
  fc1.forward_rounded(in, rounded_in, hidden, ctx);
  const RoundedRows rounded_hidden = fc2.rounded_input(t, ctx);
  gelu(hidden, ctx, rounded_hidden);
  fc2.forward_rounded(hidden, rounded_hidden, rows_of(ws.h, t), ctx);
}
}  // namespace detail

class PreNormBlock {
 public:
  PreNormBlock() = default;
  using Names = io::DinoBlockNames;
  PreNormBlock(const WeightLoader& w, const Names& names, const BlockShape& s, float eps)
      : norm1_(w.layer_norm(names.norm1(), s.width, eps)),
        qkv_(w.linear(names.attn_qkv(), 3 * s.width, s.width)),
        proj_(w.linear(names.attn_proj(), s.width, s.width)),
        ls1_(w.values(names.ls1_gamma(), {std::int64_t(s.width)})),
        norm2_(w.layer_norm(names.norm2(), s.width, eps)),
        fc1_(w.linear(names.mlp_fc1(), s.hidden, s.width)),
        fc2_(w.linear(names.mlp_fc2(), s.width, s.hidden)),
        ls2_(w.values(names.ls2_gamma(), {std::int64_t(s.width)})),
        heads_(s.heads) {}

  std::size_t weight_bytes() const {
    return qkv_.weight_bytes() + proj_.weight_bytes() + fc1_.weight_bytes() + fc2_.weight_bytes();
  }

  void forward(MatrixRef x, TransformerWorkspace& ws, const Context& ctx) const {
    const std::size_t t = x.rows;
    MatrixRef h = detail::rows_of(ws.h, t);
    RoundedRows rounded = qkv_.rounded_input(t, ctx);  // each norm rounds for the GEMM after it
    norm1_.forward(x, h, ctx, rounded);
    detail::self_attention(h, rounded, qkv_, proj_, heads_, ws, ctx);
    rounded = fc1_.rounded_input(t, ctx);
    norm2_.forward_after_residual_add(x, h, ls1_.data(), h, ctx, rounded);
    detail::feed_forward(h, rounded, fc1_, fc2_, ws, ctx);
    residual_add(x, h, ls2_.data(), ctx);
  }

 private:
  LayerNorm norm1_;
  Linear qkv_;
  Linear proj_;
  std::vector<float> ls1_;
  LayerNorm norm2_;
  Linear fc1_;
  Linear fc2_;
  std::vector<float> ls2_;
  std::size_t heads_ = 1;
};

class PostNormBlock {
 public:
  PostNormBlock() = default;
  using Names = io::TorchEncoderLayerNames;
  PostNormBlock(const WeightLoader& w, const Names& names, const BlockShape& s, float eps)
      : in_proj_(w.linear(names.in_proj_weight(), names.in_proj_bias(), 3 * s.width, s.width)),
        out_proj_(w.linear(names.out_proj(), s.width, s.width)),
        linear1_(w.linear(names.linear1(), s.hidden, s.width)),
        linear2_(w.linear(names.linear2(), s.width, s.hidden)),
        norm1_(w.layer_norm(names.norm1(), s.width, eps)),
        norm2_(w.layer_norm(names.norm2(), s.width, eps)),
        heads_(s.heads) {}

  std::size_t weight_bytes() const {
    return in_proj_.weight_bytes() + out_proj_.weight_bytes() + linear1_.weight_bytes() + linear2_.weight_bytes();
  }

  void forward(MatrixRef x, TransformerWorkspace& ws, const Context& ctx) const {
    const std::size_t t = x.rows;
    MatrixRef h = detail::rows_of(ws.h, t);
    detail::self_attention(x, RoundedRows{}, in_proj_, out_proj_, heads_, ws, ctx);
    const RoundedRows rounded = linear1_.rounded_input(t, ctx);
    norm1_.forward_after_residual_add(h, x, nullptr, x, ctx, rounded);  // h = x + attn(x); x = norm1(h)
    detail::feed_forward(x, rounded, linear1_, linear2_, ws, ctx);
    norm2_.forward_after_residual_add(h, x, nullptr, x, ctx);
  }

 private:
  Linear in_proj_;
  Linear out_proj_;
  Linear linear1_;
  Linear linear2_;
  LayerNorm norm1_;
  LayerNorm norm2_;
  std::size_t heads_ = 1;
};

}  // namespace remapdp::nn
