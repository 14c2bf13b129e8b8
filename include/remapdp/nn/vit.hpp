// The two vision transformers of the observation encoder (published-semantics.md §2):
//
//   DINOv2 ViT-S/14 (rgb keys, prefix ...key_model_map.<key>.backbone.): pre-norm blocks with
//     LayerScale, LayerNorm eps from the config (1e-6); pos_embed as the converter stored it,
//     already resized to the image's patch grid.
//   PointMap ViT (pointmap keys, prefix ...key_model_map.<key>.): PyTorch's post-norm
//     nn.TransformerEncoderLayer blocks, eps 1e-5.
//
// Both: tokens = norm(blocks([cls | patch_embed(image)] + pos_embed))[1:], image (3, H, W). The
// PointMap ViT of a model without rgb keys gives head(norm(...)[0]) instead, its class token.
// Sizes come from the model config ("dino" and "pointmap_vit" of docs/model-config.md).
#pragma once

#include <cstddef>
#include <cstring>
#include <string>
#include <vector>

#include "remapdp/io/model_config.hpp"
#include "remapdp/io/published_names.hpp"
#include "remapdp/nn/layers.hpp"
#include "remapdp/nn/tensor.hpp"
#include "remapdp/nn/transformer_block.hpp"
#include "remapdp/nn/weight_loader.hpp"

namespace remapdp::nn {

struct VitShape {
  std::size_t image_height;
  std::size_t image_width;
  std::size_t patch;
  std::size_t width;
  std::size_t depth;
  std::size_t heads;
  std::size_t hidden;
  float eps;
  std::size_t out_dim = 0;  // the head's width; 0: no head

  std::size_t patches() const { return (image_height / patch) * (image_width / patch); }
  BlockShape block() const { return BlockShape{patches() + 1, width, heads, hidden}; }
  // Multiply-adds in FLOPs: the patch embedding, and the whole forward.
  double embed_flops() const { return 2.0 * double(patches()) * double(3 * patch * patch) * double(width); }
  double flops() const { return embed_flops() + double(depth) * block().flops() + 2.0 * double(width * out_dim); }

  // A "dino" or "pointmap_vit" config block over images of height x width.
  static VitShape of(const io::VitConfig& c, std::size_t height, std::size_t width) {
    return VitShape{height, width, c.patch_size, c.embed_dim, c.depth, c.num_heads, c.hidden_dim, c.ln_eps, c.out_dim};
  }
};

// Scratch of one transformer forward: the residual stream, im2col columns and block scratch.
struct VitWorkspace {
  VitWorkspace() = default;
  VitWorkspace(const VitShape& s, const PackingOptions& packing)
      : x{s.patches() + 1, s.width},
        columns{s.patches(), 3 * s.patch * s.patch},
        class_token{1, s.width},
        blocks(s.block(), packing) {}
  Tensor x;
  Tensor columns;
  Tensor class_token;  // normalised, the head's input
  TransformerWorkspace blocks;
};

template <typename Block>
class VisionTransformer {
 public:
  VisionTransformer() = default;
  VisionTransformer(const WeightLoader& w, const io::VitNames& names, const VitShape& s)
      : shape_(s),
        patch_embed_(w.patch_embedding(names.patch_embed(), s.width, s.patch)),
        cls_token_(w.values(names.cls_token(), {1, 1, std::int64_t(s.width)})),
        pos_embed_(w.values(names.pos_embed(), {1, std::int64_t(s.patches() + 1), std::int64_t(s.width)})),
        norm_(w.layer_norm(names.norm(), s.width, s.eps)) {
    if (s.out_dim > 0) head_ = w.linear(names.head(), s.out_dim, s.width);
    for (std::size_t i = 0; i < s.depth; ++i)
      blocks_.emplace_back(w, typename Block::Names{names.block(i)}, s.block(), s.eps);
  }

  const VitShape& shape() const { return shape_; }
  // Packed matrix bytes (the patch embedding's and the blocks'), what a forward streams.
  std::size_t weight_bytes() const {
    std::size_t bytes = patch_embed_.weight_bytes() + head_.weight_bytes();
    for (const Block& b : blocks_) bytes += b.weight_bytes();
    return bytes;
  }

  // image: (3, H, W) float32 as the model sees it; tokens: patches x width.
  void forward(const float* image, MatrixRef tokens, VitWorkspace& ws, const Context& ctx) const {
    embed(image, ws, ctx);
    run_blocks(0, shape_.depth, ws, ctx);
    finish(tokens, ws, ctx);
  }

  // forward() in three parts, for callers that run a forward's blocks on more than one thread in
  // turn: the embedding into ws, blocks [first, end) on ws, and the final norm into tokens.
  void embed(const float* image, VitWorkspace& ws, const Context& ctx) const {
    MatrixRef x = ws.x.matrix();
    std::memcpy(x.row(0), cls_token_.data(), shape_.width * sizeof(float));
    patch_embed_.forward(image, shape_.image_height, shape_.image_width, x.middle_rows(1, shape_.patches()),
                         ws.columns, ctx);
    residual_add(x, ConstMatrixRef(pos_embed_.data(), x.rows, x.cols), nullptr, ctx);
  }
  void run_blocks(std::size_t first, std::size_t end, VitWorkspace& ws, const Context& ctx) const {
    require(first <= end && end <= blocks_.size(), "vit: blocks [", first, ", ", end, ") of ", blocks_.size());
    for (std::size_t b = first; b < end; ++b) blocks_[b].forward(ws.x.matrix(), ws.blocks, ctx);
  }
  void finish(MatrixRef tokens, VitWorkspace& ws, const Context& ctx) const {
    require(tokens.rows == shape_.patches() && tokens.cols == shape_.width, "vit: output is ", tokens.rows, "x",
            tokens.cols, ", expected ", shape_.patches(), "x", shape_.width);
    norm_.forward(ws.x.matrix().middle_rows(1, shape_.patches()), tokens, ctx);  // row-wise: the class row is skipped
  }
  // finish()'s alternative for a ViT with a head: out_dim values from the class token alone.
  void finish_with_head(float* out, VitWorkspace& ws, const Context& ctx) const {
    require(shape_.out_dim > 0, "vit: finish_with_head on a ViT without a head");
    norm_.forward(ws.x.matrix().middle_rows(0, 1), ws.class_token.matrix(), ctx);
    head_.forward(ws.class_token.matrix(), MatrixRef(out, 1, shape_.out_dim), ctx);
  }

 private:
  VitShape shape_{};
  PatchEmbedding patch_embed_;
  std::vector<float> cls_token_;
  std::vector<float> pos_embed_;
  std::vector<Block> blocks_;
  LayerNorm norm_;
  Linear head_;
};

using DinoV2 = VisionTransformer<PreNormBlock>;
using PointMapViT = VisionTransformer<PostNormBlock>;

// DINOv2 of rgb key `key`.
inline DinoV2 load_dinov2(const WeightLoader& w, const std::string& key, const io::ModelConfig& config) {
  return DinoV2(w, io::VitNames::dinov2(key),
                VitShape::of(config.dino, std::size_t(config.image_height), std::size_t(config.image_width)));
}

// PointMap ViT of pointmap key `key`.
inline PointMapViT load_pointmap_vit(const WeightLoader& w, const std::string& key, const io::ModelConfig& config) {
  return PointMapViT(w, io::VitNames::pointmap_vit(key),
                     VitShape::of(config.pointmap_vit, std::size_t(config.image_height),
                                  std::size_t(config.image_width)));
}

}  // namespace remapdp::nn
