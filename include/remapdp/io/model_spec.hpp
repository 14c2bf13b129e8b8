// The tensors a model configuration implies (docs/model-config.md), and the load-time check of a
// Weights file against them: every name present, every shape right, nothing unknown, before any compute.
#pragma once

#include <cmath>
#include <cstdint>
#include <string>
#include <unordered_set>
#include <vector>

#include <nlohmann/json.hpp>

#include "remapdp/core/error.hpp"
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

// Reads model-config fields by dotted path, with errors that name the field.
class ConfigReader {
 public:
  explicit ConfigReader(const nlohmann::json& model) : model_(model) {}

  const nlohmann::json& at(const std::string& dotted) const {
    const nlohmann::json* node = &model_;
    std::size_t begin = 0;
    while (begin <= dotted.size()) {
      const std::size_t end = std::min(dotted.find('.', begin), dotted.size());
      const std::string key = dotted.substr(begin, end - begin);
      require(node->is_object() && node->contains(key), "model config: missing \"", dotted, "\"");
      node = &(*node)[key];
      begin = end + 1;
    }
    return *node;
  }
  std::int64_t positive(const std::string& dotted) const {
    const nlohmann::json& v = at(dotted);
    require(v.is_number_integer() && v.get<std::int64_t>() >= 1, "model config: \"", dotted,
            "\" must be a positive integer, got ", v.dump());
    return v.get<std::int64_t>();
  }
  std::vector<std::int64_t> positive_list(const std::string& dotted) const {
    const nlohmann::json& v = at(dotted);
    require(v.is_array() && !v.empty(), "model config: \"", dotted, "\" must be a non-empty list");
    std::vector<std::int64_t> out;
    for (const auto& item : v) {
      require(item.is_number_integer() && item.get<std::int64_t>() >= 1, "model config: \"", dotted,
              "\" must hold positive integers, got ", v.dump());
      out.push_back(item.get<std::int64_t>());
    }
    return out;
  }
  std::vector<std::string> strings(const std::string& dotted) const {
    const nlohmann::json& v = at(dotted);
    require(v.is_array(), "model config: \"", dotted, "\" must be a list of names");
    std::vector<std::string> out;
    for (const auto& item : v) {
      require(item.is_string() && !item.get<std::string>().empty(), "model config: \"", dotted,
              "\" must hold non-empty names, got ", v.dump());
      out.push_back(item.get<std::string>());
    }
    return out;
  }
  std::string string(const std::string& dotted) const {
    const nlohmann::json& v = at(dotted);
    require(v.is_string(), "model config: \"", dotted, "\" must be a string, got ", v.dump());
    return v.get<std::string>();
  }

 private:
  const nlohmann::json& model_;
};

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
  // nn.TransformerEncoderLayer (batch_first, post-norm), as PyTorch names its parameters.
  void torch_encoder_layer(const std::string& prefix, std::int64_t d, std::int64_t ff) {
    add(prefix + ".self_attn.in_proj_weight", {3 * d, d});
    add(prefix + ".self_attn.in_proj_bias", {3 * d});
    linear(prefix + ".self_attn.out_proj", d, d);
    linear(prefix + ".linear1", d, ff);
    linear(prefix + ".linear2", ff, d);
    norm(prefix + ".norm1", d);
    norm(prefix + ".norm2", d);
  }
  // Diffusion Policy's ConditionalResidualBlock1D with FiLM (scale and bias) or additive conditioning.
  void residual_block(const std::string& prefix, std::int64_t in, std::int64_t out, std::int64_t cond_dim,
                      std::int64_t kernel, bool predict_scale) {
    conv1d(prefix + ".blocks.0.block.0", in, out, kernel);
    norm(prefix + ".blocks.0.block.1", out);
    conv1d(prefix + ".blocks.1.block.0", out, out, kernel);
    norm(prefix + ".blocks.1.block.1", out);
    linear(prefix + ".cond_encoder.1", cond_dim, predict_scale ? 2 * out : out);
    if (in != out) conv1d(prefix + ".residual_conv", in, out, 1);
  }

  std::vector<TensorSpec> specs;
};

inline void check_normalizer(const ConfigReader& cfg, const std::string& key, std::int64_t dim) {
  for (const char* field : {"scale", "offset"}) {
    const std::string dotted = "normalizer." + key + "." + field;
    const nlohmann::json& v = cfg.at(dotted);
    require(v.is_array() && static_cast<std::int64_t>(v.size()) == dim, "model config: \"", dotted, "\" must hold ",
            dim, " numbers, got ", v.is_array() ? std::to_string(v.size()) : v.dump());
    for (const auto& x : v) {
      require(x.is_number() && std::isfinite(x.get<double>()), "model config: \"", dotted,
              "\" must hold finite numbers, got ", x.dump());
      require(std::string(field) != "scale" || x.get<double>() != 0.0, "model config: \"", dotted,
              "\" holds a zero scale, which un-normalising would divide by");
    }
  }
}

}  // namespace detail

// Checks the configuration's sizes against each other; throws naming the first inconsistent field.
inline void check_model_config(const nlohmann::json& model) {
  const detail::ConfigReader cfg(model);
  const auto rgb = cfg.strings("rgb_keys");
  const auto pmp = cfg.strings("pointmap_keys");
  const auto lowdim = cfg.strings("lowdim_keys");
  const auto lowdim_dims = cfg.positive_list("lowdim_dims");
  require(!rgb.empty() && rgb.size() == pmp.size(), "model config: ", rgb.size(), " rgb_keys and ", pmp.size(),
          " pointmap_keys; each view needs one of each");
  require(lowdim.size() == lowdim_dims.size(), "model config: ", lowdim.size(), " lowdim_keys but ",
          lowdim_dims.size(), " lowdim_dims");
  const auto image = cfg.positive_list("image_size");
  require(image.size() == 2, "model config: \"image_size\" must be [height, width]");
  for (const char* net : {"dino", "pointmap_vit"}) {
    const std::int64_t patch = cfg.positive(std::string(net) + ".patch_size");
    require(image[0] % patch == 0 && image[1] % patch == 0, "model config: image_size ", shape_string(image),
            " is not a multiple of ", net, ".patch_size ", patch);
  }
  for (const char* width : {"dino.embed_dim", "pointmap_vit.embed_dim", "fusion.d_model"}) {
    const std::string net = std::string(width).substr(0, std::string(width).find('.'));
    const std::int64_t heads = cfg.positive(net + ".num_heads");
    require(cfg.positive(width) % heads == 0, "model config: \"", width, "\" ", cfg.positive(width),
            " is not divisible by ", net, ".num_heads ", heads);
  }
  const std::int64_t action_dim = cfg.positive("action_dim");
  require(cfg.positive("unet.input_dim") == action_dim, "model config: unet.input_dim ", cfg.positive("unet.input_dim"),
          " differs from action_dim ", action_dim);
  std::int64_t frame_width = static_cast<std::int64_t>(rgb.size()) * cfg.positive("fusion.d_model");
  for (std::int64_t d : lowdim_dims) frame_width += d;
  const std::int64_t n_obs = cfg.positive("n_obs_steps");
  require(cfg.positive("unet.global_cond_dim") == n_obs * frame_width, "model config: unet.global_cond_dim ",
          cfg.positive("unet.global_cond_dim"), " must be n_obs_steps x frame feature = ", n_obs, " x ", frame_width);
  const std::int64_t horizon = cfg.positive("horizon");
  require(n_obs - 1 + cfg.positive("n_action_steps") <= horizon, "model config: n_obs_steps - 1 + n_action_steps ",
          "must fit in horizon ", horizon);
  const auto down = cfg.positive_list("unet.down_dims");
  require(horizon % (std::int64_t{1} << (down.size() - 1)) == 0, "model config: horizon ", horizon,
          " must halve evenly through ", down.size() - 1, " downsamplings");
  const std::int64_t groups = cfg.positive("unet.n_groups");
  for (std::int64_t d : down) {
    require(d % groups == 0, "model config: unet.down_dims entry ", d, " is not divisible by n_groups ", groups);
  }
  require(cfg.positive("unet.kernel_size") % 2 == 1, "model config: unet.kernel_size must be odd");
  require(cfg.at("unet.cond_predict_scale").is_boolean(), "model config: unet.cond_predict_scale must be a boolean");
  const std::int64_t train_steps = cfg.positive("scheduler.num_train_timesteps");
  require(cfg.positive("scheduler.num_inference_steps") <= train_steps,
          "model config: scheduler.num_inference_steps exceeds num_train_timesteps");
  const std::string order = cfg.string("preprocess.channel_order");
  require(order == "rgb" || order == "bgr", "model config: preprocess.channel_order must be \"rgb\" or \"bgr\", got \"",
          order, "\"");
  // Files converted before the SDK fed raw 0..255 values to the rgb normaliser carry this field.
  require(!model.at("preprocess").contains("rgb_input"), "model config: preprocess.rgb_input is no longer read: ",
          "the published rgb normaliser takes raw 0..255 values; convert the checkpoint again");
  for (const auto& key : rgb) detail::check_normalizer(cfg, key, 3);
  for (const auto& key : pmp) detail::check_normalizer(cfg, key, 3);
  for (std::size_t i = 0; i < lowdim.size(); ++i) detail::check_normalizer(cfg, lowdim[i], lowdim_dims[i]);
  detail::check_normalizer(cfg, "action", action_dim);
}

// Every tensor the model reads, with its shape, in a fixed order (encoder per key, fusion, U-Net).
inline std::vector<TensorSpec> model_tensor_specs(const nlohmann::json& model) {
  check_model_config(model);
  const detail::ConfigReader cfg(model);
  detail::SpecList s;
  const auto image = cfg.positive_list("image_size");

  const std::int64_t D = cfg.positive("dino.embed_dim");
  const std::int64_t dino_patch = cfg.positive("dino.patch_size");
  const std::int64_t dino_tokens = 1 + (image[0] / dino_patch) * (image[1] / dino_patch);
  for (const auto& key : cfg.strings("rgb_keys")) {
    const std::string p = "obs_encoder.key_model_map." + key + ".";
    s.add(p + "mean", {1, 3, 1, 1});
    s.add(p + "std", {1, 3, 1, 1});
    s.add(p + "backbone.cls_token", {1, 1, D});
    s.add(p + "backbone.pos_embed", {1, dino_tokens, D});  // already resized by the converter
    s.add(p + "backbone.patch_embed.proj.weight", {D, 3, dino_patch, dino_patch});
    s.add(p + "backbone.patch_embed.proj.bias", {D});
    for (std::int64_t i = 0; i < cfg.positive("dino.depth"); ++i) {
      const std::string b = p + "backbone.blocks." + std::to_string(i);
      s.norm(b + ".norm1", D);
      s.linear(b + ".attn.qkv", D, 3 * D);
      s.linear(b + ".attn.proj", D, D);
      s.add(b + ".ls1.gamma", {D});
      s.norm(b + ".norm2", D);
      s.linear(b + ".mlp.fc1", D, cfg.positive("dino.mlp_dim"));
      s.linear(b + ".mlp.fc2", cfg.positive("dino.mlp_dim"), D);
      s.add(b + ".ls2.gamma", {D});
    }
    s.norm(p + "backbone.norm", D);
  }

  const std::int64_t E = cfg.positive("pointmap_vit.embed_dim");
  const std::int64_t pm_patch = cfg.positive("pointmap_vit.patch_size");
  const std::int64_t pm_tokens = 1 + (image[0] / pm_patch) * (image[1] / pm_patch);
  for (const auto& key : cfg.strings("pointmap_keys")) {
    const std::string p = "obs_encoder.key_model_map." + key + ".";
    s.add(p + "patch_embed.weight", {E, 3, pm_patch, pm_patch});
    s.add(p + "patch_embed.bias", {E});
    s.add(p + "cls_token", {1, 1, E});
    s.add(p + "pos_embed", {1, pm_tokens, E});
    for (std::int64_t i = 0; i < cfg.positive("pointmap_vit.depth"); ++i) {
      s.torch_encoder_layer(p + "blocks.layers." + std::to_string(i), E, cfg.positive("pointmap_vit.ff_dim"));
    }
    s.norm(p + "norm", E);
  }

  const std::int64_t F = cfg.positive("fusion.d_model");
  s.linear("obs_encoder.rgb_proj", D, F);
  s.linear("obs_encoder.pmp_proj", E, F);
  s.add("obs_encoder.modality_embed", {1, 2, F});
  for (std::int64_t i = 0; i < cfg.positive("fusion.depth"); ++i) {
    s.torch_encoder_layer("obs_encoder.fusion_transformer.layers." + std::to_string(i), F,
                          cfg.positive("fusion.ff_dim"));
  }

  const std::int64_t step = cfg.positive("unet.step_embed_dim");
  const std::int64_t cond = step + cfg.positive("unet.global_cond_dim");
  const std::int64_t k = cfg.positive("unet.kernel_size");
  const bool scale = cfg.at("unet.cond_predict_scale").get<bool>();
  const auto down = cfg.positive_list("unet.down_dims");
  s.linear("model.diffusion_step_encoder.1", step, 4 * step);
  s.linear("model.diffusion_step_encoder.3", 4 * step, step);
  std::vector<std::int64_t> dims = {cfg.positive("unet.input_dim")};
  dims.insert(dims.end(), down.begin(), down.end());
  for (std::size_t i = 0; i + 1 < dims.size(); ++i) {
    const std::string p = "model.down_modules." + std::to_string(i);
    s.residual_block(p + ".0", dims[i], dims[i + 1], cond, k, scale);
    s.residual_block(p + ".1", dims[i + 1], dims[i + 1], cond, k, scale);
    if (i + 2 < dims.size()) s.conv1d(p + ".2.conv", dims[i + 1], dims[i + 1], 3);
  }
  for (int i = 0; i < 2; ++i) {
    s.residual_block("model.mid_modules." + std::to_string(i), down.back(), down.back(), cond, k, scale);
  }
  for (std::size_t i = 0; i + 1 < down.size(); ++i) {
    const std::int64_t out = down[down.size() - 2 - i];
    const std::int64_t in = down[down.size() - 1 - i];
    const std::string p = "model.up_modules." + std::to_string(i);
    s.residual_block(p + ".0", 2 * in, out, cond, k, scale);
    s.residual_block(p + ".1", out, out, cond, k, scale);
    s.add(p + ".2.conv.weight", {out, out, 4});  // ConvTranspose1d: (in, out, kernel)
    s.add(p + ".2.conv.bias", {out});
  }
  s.conv1d("model.final_conv.0.block.0", down.front(), down.front(), k);
  s.norm("model.final_conv.0.block.1", down.front());
  s.conv1d("model.final_conv.1", down.front(), cfg.positive("unet.input_dim"), 1);
  return s.specs;
}

// Checks a file against its own configuration: every tensor present with the right shape, matrices
// in f32/bf16/f16 and everything else in f32, no tensor the model does not use.
inline void check_model_tensors(const Weights& weights) {
  const std::string& path = weights.path();
  std::vector<TensorSpec> specs;
  try {
    specs = model_tensor_specs(weights.model_config());
  } catch (const Error& e) {
    throw Error(path + ": " + e.what());
  }
  std::unordered_set<std::string> expected;
  for (const TensorSpec& spec : specs) {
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

}  // namespace remapdp::io
