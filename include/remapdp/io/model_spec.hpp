// The tensors a model configuration implies (docs/model-config.md), and the load-time check of a
// Weights file against them: every name present, every shape right, nothing unknown, before any compute.
#pragma once

#include <cstdint>
#include <string>
#include <unordered_set>
#include <vector>

#include <nlohmann/json.hpp>

#include "remapdp/core/error.hpp"
#include "remapdp/io/model_config.hpp"
#include "remapdp/io/published_names.hpp"
#include "remapdp/io/weights.hpp"

namespace remapdp::io {

struct TensorSpec {
  std::string name;  // the published state-dict name
  std::vector<std::int64_t> shape;
};

// Linear and Conv weights, the tensors a file may store in bf16 or f16; every other tensor is f32.
inline bool is_matrix(const std::string& name, const std::vector<std::int64_t>& shape) {
  const std::string suffix = "weight";
  return shape.size() >= 2 && name.size() >= suffix.size() &&
         name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0;
}

namespace detail {

class SpecList {
 public:
  void add(std::string name, std::vector<std::int64_t> shape) { specs.push_back({std::move(name), std::move(shape)}); }
  void linear(const std::string& prefix, std::int64_t in, std::int64_t out) {
    add(prefix + ".weight", {out, in});
    add(prefix + ".bias", {out});
  }
  void norm(const std::string& prefix, std::int64_t dim) {
    add(prefix + ".weight", {dim});
    add(prefix + ".bias", {dim});
  }
  void conv1d(const std::string& prefix, std::int64_t in, std::int64_t out, std::int64_t kernel) {
    add(prefix + ".weight", {out, in, kernel});
    add(prefix + ".bias", {out});
  }
  // nn.TransformerEncoderLayer (batch_first, post-norm).
  void torch_encoder_layer(const TorchEncoderLayerNames& names, std::int64_t d, std::int64_t ff) {
    add(names.in_proj_weight(), {3 * d, d});
    add(names.in_proj_bias(), {3 * d});
    linear(names.out_proj(), d, d);
    linear(names.linear1(), d, ff);
    linear(names.linear2(), ff, d);
    norm(names.norm1(), d);
    norm(names.norm2(), d);
  }
  // Diffusion Policy's ConditionalResidualBlock1D with FiLM (scale and bias) or additive conditioning.
  void residual_block(const std::string& block, std::int64_t in, std::int64_t out, std::int64_t cond_dim,
                      std::int64_t kernel, bool predict_scale) {
    const ResidualBlockNames names{block};
    conv1d(names.conv(0), in, out, kernel);
    norm(names.norm(0), out);
    conv1d(names.conv(1), out, out, kernel);
    norm(names.norm(1), out);
    linear(names.cond_encoder(), cond_dim, predict_scale ? 2 * out : out);
    if (in != out) conv1d(names.residual_conv(), in, out, 1);
  }

  std::vector<TensorSpec> specs;
};

}  // namespace detail

// Checks the configuration's sizes against each other; throws naming the first inconsistent field.
inline void check_model_config(const nlohmann::json& model) { ModelConfig::parse(model); }

// Every tensor the model reads, with its shape, in a fixed order (encoder per key, fusion, U-Net).
inline std::vector<TensorSpec> model_tensor_specs(const ModelConfig& cfg) {
  detail::SpecList s;
  const auto n = [](std::size_t v) { return static_cast<std::int64_t>(v); };

  const std::int64_t D = n(cfg.dino.embed_dim);
  for (const auto& key : cfg.rgb_keys) {
    const std::int64_t dino_patch = n(cfg.dino.patch_size);
    const std::int64_t dino_tokens = 1 + (cfg.image_height / dino_patch) * (cfg.image_width / dino_patch);
    const VitNames vit = VitNames::dinov2(key);
    s.add(EncoderNames::rgb_mean(key), {1, 3, 1, 1});
    s.add(EncoderNames::rgb_std(key), {1, 3, 1, 1});
    s.add(vit.cls_token(), {1, 1, D});
    s.add(vit.pos_embed(), {1, dino_tokens, D});  // already resized by the converter
    s.add(vit.patch_embed() + ".weight", {D, 3, dino_patch, dino_patch});
    s.add(vit.patch_embed() + ".bias", {D});
    for (std::size_t i = 0; i < cfg.dino.depth; ++i) {
      const DinoBlockNames b{vit.block(i)};
      s.norm(b.norm1(), D);
      s.linear(b.attn_qkv(), D, 3 * D);
      s.linear(b.attn_proj(), D, D);
      s.add(b.ls1_gamma(), {D});
      s.norm(b.norm2(), D);
      s.linear(b.mlp_fc1(), D, n(cfg.dino.hidden_dim));
      s.linear(b.mlp_fc2(), n(cfg.dino.hidden_dim), D);
      s.add(b.ls2_gamma(), {D});
    }
    s.norm(vit.norm(), D);
  }

  const std::int64_t E = n(cfg.pointmap_vit.embed_dim);
  const std::int64_t pm_patch = n(cfg.pointmap_vit.patch_size);
  const std::int64_t pm_tokens = 1 + (cfg.image_height / pm_patch) * (cfg.image_width / pm_patch);
  for (const auto& key : cfg.pointmap_keys) {
    const VitNames vit = VitNames::pointmap_vit(key);
    s.add(vit.patch_embed() + ".weight", {E, 3, pm_patch, pm_patch});
    s.add(vit.patch_embed() + ".bias", {E});
    s.add(vit.cls_token(), {1, 1, E});
    s.add(vit.pos_embed(), {1, pm_tokens, E});
    for (std::size_t i = 0; i < cfg.pointmap_vit.depth; ++i) {
      s.torch_encoder_layer({vit.block(i)}, E, n(cfg.pointmap_vit.hidden_dim));
    }
    s.norm(vit.norm(), E);
    if (!cfg.fuses_rgb()) s.linear(vit.head(), E, n(cfg.pointmap_vit.out_dim));
  }

  if (cfg.fuses_rgb()) {
    const std::int64_t F = n(cfg.fusion.d_model);
    s.linear(EncoderNames::rgb_proj(), D, F);
    s.linear(EncoderNames::pmp_proj(), E, F);
    s.add(EncoderNames::modality_embed(), {1, 2, F});
    for (std::size_t i = 0; i < cfg.fusion.depth; ++i) {
      s.torch_encoder_layer({EncoderNames::fusion_layer(i)}, F, n(cfg.fusion.ff_dim));
    }
  }

  const UnetConfig& u = cfg.unet;
  const std::int64_t step = u.step_embed_dim;
  const std::int64_t cond = step + u.global_cond_dim;
  const std::int64_t k = u.kernel_size;
  const bool scale = u.cond_predict_scale;
  const std::vector<std::int64_t> down(u.down_dims.begin(), u.down_dims.end());
  const UnetNames names;
  s.linear(names.step_encoder_first_linear(), step, 4 * step);
  s.linear(names.step_encoder_second_linear(), 4 * step, step);
  std::vector<std::int64_t> dims = {u.input_dim};
  dims.insert(dims.end(), down.begin(), down.end());
  for (std::size_t i = 0; i + 1 < dims.size(); ++i) {
    s.residual_block(names.down_block(i, 0), dims[i], dims[i + 1], cond, k, scale);
    s.residual_block(names.down_block(i, 1), dims[i + 1], dims[i + 1], cond, k, scale);
    if (i + 2 < dims.size()) s.conv1d(names.downsample(i), dims[i + 1], dims[i + 1], 3);
  }
  for (int i = 0; i < 2; ++i) s.residual_block(names.mid_block(i), down.back(), down.back(), cond, k, scale);
  for (std::size_t i = 0; i + 1 < down.size(); ++i) {
    const std::int64_t out = down[down.size() - 2 - i];
    const std::int64_t in = down[down.size() - 1 - i];
    s.residual_block(names.up_block(i, 0), 2 * in, out, cond, k, scale);
    s.residual_block(names.up_block(i, 1), out, out, cond, k, scale);
    s.add(names.upsample(i) + ".weight", {out, out, 4});  // ConvTranspose1d: (in, out, kernel)
    s.add(names.upsample(i) + ".bias", {out});
  }
  s.conv1d(names.final_block_conv(), down.front(), down.front(), k);
  s.norm(names.final_block_norm(), down.front());
  s.conv1d(names.final_projection(), down.front(), u.input_dim, 1);
  return s.specs;
}

inline std::vector<TensorSpec> model_tensor_specs(const nlohmann::json& model) {
  return model_tensor_specs(ModelConfig::parse(model));
}

// Checks a file against its configuration: every tensor present with the right shape, matrices
// in f32/bf16/f16 and everything else in f32, no tensor the model does not use.
inline void check_model_tensors(const Weights& weights, const ModelConfig& config) {
  const std::string& path = weights.path();
  std::unordered_set<std::string> expected;
  for (const TensorSpec& spec : model_tensor_specs(config)) {
    require(weights.contains(spec.name), path, ": the model needs tensor '", spec.name, "' ",
            shape_string(spec.shape), ", which the file lacks");
    const TensorView& t = weights.tensor(spec.name);
    require(t.shape == spec.shape, path, ": tensor '", spec.name, "' has shape ", shape_string(t.shape),
            ", the configuration needs ", shape_string(spec.shape));
    require(t.dtype == DType::kF32 || is_matrix(spec.name, spec.shape), path, ": tensor '", spec.name,
            "' is stored as ", dtype_name(t.dtype), "; only matrices may be narrower than f32");
    expected.insert(spec.name);
  }
  for (const TensorView& t : weights.tensors()) {
    require(expected.count(t.name) != 0, path, ": tensor '", t.name, "' is not used by the model configuration");
  }
}

// The file's own configuration, parsed (errors name the file), and the file checked against it.
inline ModelConfig checked_model_config(const Weights& weights) {
  ModelConfig config;
  try {
    config = ModelConfig::parse(weights.model_config());
  } catch (const Error& e) {
    throw Error(weights.path() + ": " + e.what());
  }
  check_model_tensors(weights, config);
  return config;
}

inline void check_model_tensors(const Weights& weights) { checked_model_config(weights); }

}  // namespace remapdp::io
