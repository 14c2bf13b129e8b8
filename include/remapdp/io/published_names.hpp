// The published state-dict names of ReMAP-DP's networks, spelled once: model_spec.hpp lists them to
// check a file, the nn loaders read by them. Each function names a module; its tensors are
// "<module>.weight" and "<module>.bias" unless said otherwise.
#pragma once

#include <cstddef>
#include <string>

namespace remapdp::io {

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
