// The published state-dict names of ReMAP-DP's networks, spelled once: model_spec.hpp lists them to
// check a file, the nn loaders read by them. Each function names a module; its tensors are
// "<module>.weight" and "<module>.bias" unless said otherwise.
#pragma once

#include <cstddef>
#include <string>

namespace remapdp::io {

// The observation encoder, obs_encoder: one model per image key, then the modality fusion. An rgb
// key's model wraps DINOv2 (its "backbone") between mean and std buffers; a pointmap key's model
// is the PointMap ViT itself.
struct EncoderNames {
  static std::string key_model(const std::string& key) { return "obs_encoder.key_model_map." + key; }
  // Tensors (1, 3, 1, 1): the mean and std an rgb key's model normalises its image with.
  static std::string rgb_mean(const std::string& key) { return key_model(key) + ".mean"; }
  static std::string rgb_std(const std::string& key) { return key_model(key) + ".std"; }

  static std::string rgb_proj() { return "obs_encoder.rgb_proj"; }
  static std::string pmp_proj() { return "obs_encoder.pmp_proj"; }
  // A tensor (1, 2, d_model): the rgb and pointmap tokens' modality embeddings.
  static std::string modality_embed() { return "obs_encoder.modality_embed"; }
  // An nn.TransformerEncoderLayer (TorchEncoderLayerNames).
  static std::string fusion_layer(std::size_t i) {
    return "obs_encoder.fusion_transformer.layers." + std::to_string(i);
  }
};

// A vision transformer named `model`: cls_token and pos_embed tensors, a patch embedding
// (Conv2d), numbered blocks and a final LayerNorm.
struct VitNames {
  std::string model;
  std::string patch_embed_path;  // under `model`
  std::string blocks_path;       // under `model`

  // DINOv2 of rgb key `key` (DinoBlockNames blocks) and the PointMap ViT of pointmap key `key`
  // (TorchEncoderLayerNames blocks).
  static VitNames dinov2(const std::string& key) {
    return {EncoderNames::key_model(key) + ".backbone", "patch_embed.proj", "blocks"};
  }
  static VitNames pointmap_vit(const std::string& key) {
    return {EncoderNames::key_model(key), "patch_embed", "blocks.layers"};
  }

  std::string cls_token() const { return model + ".cls_token"; }
  std::string pos_embed() const { return model + ".pos_embed"; }
  std::string patch_embed() const { return model + "." + patch_embed_path; }
  std::string block(std::size_t i) const { return model + "." + blocks_path + "." + std::to_string(i); }
  std::string norm() const { return model + ".norm"; }
  std::string head() const { return model + ".head"; }  // the PointMap ViT's, over its class token
};

// A DINOv2 block named `block`: pre-norm attention and MLP, each followed by a LayerScale whose
// one tensor is its gamma (width).
struct DinoBlockNames {
  std::string block;

  std::string norm1() const { return block + ".norm1"; }
  std::string attn_qkv() const { return block + ".attn.qkv"; }
  std::string attn_proj() const { return block + ".attn.proj"; }
  std::string ls1_gamma() const { return block + ".ls1.gamma"; }
  std::string norm2() const { return block + ".norm2"; }
  std::string mlp_fc1() const { return block + ".mlp.fc1"; }
  std::string mlp_fc2() const { return block + ".mlp.fc2"; }
  std::string ls2_gamma() const { return block + ".ls2.gamma"; }
};

// PyTorch's nn.TransformerEncoderLayer named `layer`, whose attention stores its input projection
// as two tensors rather than a module.
struct TorchEncoderLayerNames {
  std::string layer;

  std::string in_proj_weight() const { return layer + ".self_attn.in_proj_weight"; }
  std::string in_proj_bias() const { return layer + ".self_attn.in_proj_bias"; }
  std::string out_proj() const { return layer + ".self_attn.out_proj"; }
  std::string linear1() const { return layer + ".linear1"; }
  std::string linear2() const { return layer + ".linear2"; }
  std::string norm1() const { return layer + ".norm1"; }
  std::string norm2() const { return layer + ".norm2"; }
};

// Diffusion Policy's ConditionalUnet1D, under `prefix` ("model." in a policy checkpoint).
struct UnetNames {
  std::string prefix = "model.";

  // diffusion_step_encoder = Sequential(SinusoidalPosEmb, Linear, Mish, Linear): its two Linear.
  std::string step_encoder_first_linear() const { return prefix + "diffusion_step_encoder.1"; }
  std::string step_encoder_second_linear() const { return prefix + "diffusion_step_encoder.3"; }

  // Each level is ModuleList(residual block 0, residual block 1, Downsample1d / Upsample1d).
  std::string down_block(std::size_t level, int block) const { return down_level(level) + "." + std::to_string(block); }
  std::string downsample(std::size_t level) const { return down_level(level) + ".2.conv"; }
  std::string mid_block(int block) const { return prefix + "mid_modules." + std::to_string(block); }
  std::string up_block(std::size_t level, int block) const { return up_level(level) + "." + std::to_string(block); }
  // A ConvTranspose1d: its weight is (in, out, kernel).
  std::string upsample(std::size_t level) const { return up_level(level) + ".2.conv"; }

  // final_conv = Sequential(Conv1dBlock(Conv1d, GroupNorm, Mish), Conv1d 1x1).
  std::string final_block_conv() const { return prefix + "final_conv.0.block.0"; }
  std::string final_block_norm() const { return prefix + "final_conv.0.block.1"; }
  std::string final_projection() const { return prefix + "final_conv.1"; }

 private:
  std::string down_level(std::size_t level) const { return prefix + "down_modules." + std::to_string(level); }
  std::string up_level(std::size_t level) const { return prefix + "up_modules." + std::to_string(level); }
};

// Inside the ConditionalResidualBlock1D named `block` (a UnetNames block): two Conv1dBlock
// (Conv1d, GroupNorm, Mish), cond_encoder = Sequential(Mish, Linear), and a 1x1 residual_conv when
// the block changes the width.
struct ResidualBlockNames {
  std::string block;

  std::string conv(int i) const { return block + ".blocks." + std::to_string(i) + ".block.0"; }
  std::string norm(int i) const { return block + ".blocks." + std::to_string(i) + ".block.1"; }
  std::string cond_encoder() const { return block + ".cond_encoder.1"; }
  std::string residual_conv() const { return block + ".residual_conv"; }
};

}  // namespace remapdp::io
