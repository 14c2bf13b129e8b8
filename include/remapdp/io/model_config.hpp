// ModelConfig: a .rmap file's model configuration (docs/model-config.md), parsed and checked once.
// Each network's block has a parser of its own, so a file holding one block (the U-Net's test
// models) is read by the same code; ModelConfig::parse reads them all and checks them against
// each other, naming the first inconsistent field.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "remapdp/core/error.hpp"
#include "remapdp/diffusion/scheduler.hpp"
#include "remapdp/io/config_reader.hpp"

namespace remapdp::io {

// A "dino" or "pointmap_vit" block: a ViT over patch_size patches, hidden_dim wide MLPs; out_dim
// the width of its head over the class token, 0 where its patch tokens are read instead.
struct VitConfig {
  std::size_t patch_size = 0, embed_dim = 0, depth = 0, num_heads = 0, hidden_dim = 0, out_dim = 0;
  float ln_eps = 0;

  static VitConfig parse(const ConfigReader& cfg, const std::string& block, const std::string& hidden_key) {
    VitConfig c;
    c.patch_size = std::size_t(cfg.positive(block + ".patch_size"));
    c.embed_dim = std::size_t(cfg.positive(block + ".embed_dim"));
    c.depth = std::size_t(cfg.positive(block + ".depth"));
    c.num_heads = std::size_t(cfg.positive(block + ".num_heads"));
    c.hidden_dim = std::size_t(cfg.positive(block + "." + hidden_key));
    c.ln_eps = float(cfg.number(block + ".ln_eps"));
    require(c.embed_dim % c.num_heads == 0, "model config: \"", block, ".embed_dim\" ", c.embed_dim,
            " is not divisible by ", block, ".num_heads ", c.num_heads);
    return c;
  }
};

// The "fusion" block: the modality fusion transformer.
struct FusionConfig {
  std::size_t d_model = 0, depth = 0, num_heads = 0, ff_dim = 0;
  float ln_eps = 0;

  static FusionConfig parse(const ConfigReader& cfg) {
    FusionConfig c;
    c.d_model = std::size_t(cfg.positive("fusion.d_model"));
    c.depth = std::size_t(cfg.positive("fusion.depth"));
    c.num_heads = std::size_t(cfg.positive("fusion.num_heads"));
    c.ff_dim = std::size_t(cfg.positive("fusion.ff_dim"));
    c.ln_eps = float(cfg.number("fusion.ln_eps"));
    require(c.d_model % c.num_heads == 0, "model config: \"fusion.d_model\" ", c.d_model,
            " is not divisible by fusion.num_heads ", c.num_heads);
    return c;
  }
};

// The "unet" block with the horizon it runs over and the timesteps whose FiLM it tabulates.
struct UnetConfig {
  int horizon = 0, input_dim = 0, global_cond_dim = 0, step_embed_dim = 0;
  std::vector<int> down_dims;
  int kernel_size = 0, n_groups = 0;
  bool cond_predict_scale = true;
  int num_train_timesteps = 0;  // scheduler.num_train_timesteps

  static UnetConfig parse(const ConfigReader& cfg) {
    UnetConfig c;
    c.horizon = cfg.positive_int("horizon");
    c.input_dim = cfg.positive_int("unet.input_dim");
    c.global_cond_dim = cfg.positive_int("unet.global_cond_dim");
    c.step_embed_dim = cfg.positive_int("unet.step_embed_dim");
    c.down_dims = cfg.positive_ints("unet.down_dims");
    c.kernel_size = cfg.positive_int("unet.kernel_size");
    c.n_groups = cfg.positive_int("unet.n_groups");
    c.cond_predict_scale = cfg.boolean("unet.cond_predict_scale");
    c.num_train_timesteps = cfg.positive_int("scheduler.num_train_timesteps");
    c.validate();
    return c;
  }

 private:
  void validate() const {
    const int levels = int(down_dims.size());
    require(levels <= 16 && horizon % (1 << (levels - 1)) == 0, "model config: horizon ", horizon,
            " must halve evenly through ", levels - 1, " downsamplings");
    require(step_embed_dim >= 4 && step_embed_dim % 2 == 0, "model config: unet.step_embed_dim must be even, >= 4");
    for (int d : down_dims) {
      require(d % n_groups == 0, "model config: unet.down_dims entry ", d, " is not divisible by n_groups ", n_groups);
    }
    require(down_dims.front() % 8 == 0, "model config: unet.down_dims[0] ", down_dims.front(),
            " must be a multiple of 8: the published final_conv GroupNorm always has 8 groups");
    require(kernel_size % 2 == 1, "model config: unet.kernel_size must be odd");
  }
};

// One key's affine normaliser, "normalizer.<key>": x * scale + offset per index.
struct NormalizerConfig {
  std::vector<float> scale, offset;

  static NormalizerConfig parse(const ConfigReader& cfg, const std::string& key, std::size_t width) {
    NormalizerConfig c;
    for (const char* field : {"scale", "offset"}) {
      const std::string dotted = "normalizer." + key + "." + field;
      const nlohmann::json& v = cfg.at(dotted);
      require(v.is_array() && v.size() == width, "model config: \"", dotted, "\" must hold ", width,
              " numbers, got ", v.is_array() ? std::to_string(v.size()) : v.dump());
      std::vector<float>& values = std::string(field) == "scale" ? c.scale : c.offset;
      for (const nlohmann::json& x : v) {
        require(x.is_number() && std::isfinite(x.get<double>()), "model config: \"", dotted,
                "\" must hold finite numbers, got ", x.dump());
        values.push_back(x.get<float>());
      }
    }
    for (float s : c.scale) {
      require(s != 0.0f, "model config: \"normalizer.", key, ".scale\" holds a zero scale, which un-normalising ",
              "would divide by");
    }
    return c;
  }
};

// Two encoders (published-semantics.md §2): with rgb keys, each view's DINOv2 and PointMap ViT
// tokens fused (dp.yaml); without, each view's PointMap ViT class token through its head
// (dp_pmp.yaml), and the file has no "dino" or "fusion" block.
struct ModelConfig {
  std::vector<std::string> rgb_keys, pointmap_keys, lowdim_keys;  // as the file lists them
  std::vector<std::size_t> lowdim_dims;
  int image_height = 0, image_width = 0;
  int horizon = 0, n_obs_steps = 0, n_action_steps = 0, action_dim = 0;
  std::string channel_order;  // "rgb" or "bgr": of the images the network reads
  VitConfig dino, pointmap_vit;
  FusionConfig fusion;
  UnetConfig unet;
  diffusion::SchedulerConfig scheduler;
  std::map<std::string, NormalizerConfig> normalizers;  // every observation key, and "action"

  const NormalizerConfig& normalizer(const std::string& key) const {
    const auto found = normalizers.find(key);
    require(found != normalizers.end(), "model config: no normaliser for key '", key, "'");
    return found->second;
  }
  bool fuses_rgb() const { return !rgb_keys.empty(); }
  // The width of one view's feature: its fused token, or its PointMap ViT's head.
  std::size_t view_feature_dim() const { return fuses_rgb() ? fusion.d_model : pointmap_vit.out_dim; }
  // The width of one frame's feature: each view's, then the low-dim keys.
  std::size_t frame_feature_dim() const {
    std::size_t width = pointmap_keys.size() * view_feature_dim();
    for (std::size_t d : lowdim_dims) width += d;
    return width;
  }

  static ModelConfig parse(const nlohmann::json& model) {
    const ConfigReader cfg(model);
    ModelConfig c;
    c.read_keys(cfg);
    c.read_sizes(cfg);
    c.pointmap_vit = VitConfig::parse(cfg, "pointmap_vit", "ff_dim");
    if (c.fuses_rgb()) {
      c.dino = VitConfig::parse(cfg, "dino", "mlp_dim");
      c.fusion = FusionConfig::parse(cfg);
    } else {
      c.pointmap_vit.out_dim = std::size_t(cfg.positive("pointmap_vit.out_dim"));
    }
    c.unet = UnetConfig::parse(cfg);
    c.scheduler = diffusion::SchedulerConfig::parse(cfg);
    c.read_preprocess(cfg);
    c.read_normalizers(cfg);
    c.check_against_each_other();
    return c;
  }

 private:
  void read_keys(const ConfigReader& cfg) {
    rgb_keys = cfg.strings("rgb_keys");
    pointmap_keys = cfg.strings("pointmap_keys");
    lowdim_keys = cfg.strings("lowdim_keys");
    for (std::int64_t d : cfg.positive_list("lowdim_dims")) lowdim_dims.push_back(std::size_t(d));
    require(!pointmap_keys.empty() && (rgb_keys.empty() || rgb_keys.size() == pointmap_keys.size()),
            "model config: ", rgb_keys.size(), " rgb_keys and ", pointmap_keys.size(),
            " pointmap_keys; each view needs a pointmap key, and an rgb key each or none");
    require(lowdim_keys.size() == lowdim_dims.size(), "model config: ", lowdim_keys.size(), " lowdim_keys but ",
            lowdim_dims.size(), " lowdim_dims");
  }
  void read_sizes(const ConfigReader& cfg) {
    const std::vector<int> image = cfg.positive_ints("image_size");
    require(image.size() == 2, "model config: \"image_size\" must be [height, width]");
    image_height = image[0], image_width = image[1];
    horizon = cfg.positive_int("horizon");
    n_obs_steps = cfg.positive_int("n_obs_steps");
    n_action_steps = cfg.positive_int("n_action_steps");
    action_dim = cfg.positive_int("action_dim");
  }
  void read_preprocess(const ConfigReader& cfg) {
    channel_order = cfg.string("preprocess.channel_order");
    require(channel_order == "rgb" || channel_order == "bgr",
            "model config: preprocess.channel_order must be \"rgb\" or \"bgr\", got \"", channel_order, "\"");
    // Files converted before the SDK fed raw 0..255 values to the rgb normaliser carry this field.
    require(!cfg.contains("preprocess.rgb_input"), "model config: preprocess.rgb_input is no longer read: ",
            "the published rgb normaliser takes raw 0..255 values; convert the checkpoint again");
  }
  void read_normalizers(const ConfigReader& cfg) {
    for (const std::string& key : rgb_keys) normalizers[key] = NormalizerConfig::parse(cfg, key, 3);
    for (const std::string& key : pointmap_keys) normalizers[key] = NormalizerConfig::parse(cfg, key, 3);
    for (std::size_t i = 0; i < lowdim_keys.size(); ++i) {
      normalizers[lowdim_keys[i]] = NormalizerConfig::parse(cfg, lowdim_keys[i], lowdim_dims[i]);
    }
    normalizers["action"] = NormalizerConfig::parse(cfg, "action", std::size_t(action_dim));
  }
  void check_against_each_other() const {
    for (const VitConfig* vit : {&dino, &pointmap_vit}) {
      if (vit == &dino && !fuses_rgb()) continue;
      const char* net = vit == &dino ? "dino" : "pointmap_vit";
      require(image_height % int(vit->patch_size) == 0 && image_width % int(vit->patch_size) == 0,
              "model config: image_size [", image_height, ", ", image_width, "] is not a multiple of ", net,
              ".patch_size ", vit->patch_size);
    }
    require(unet.input_dim == action_dim, "model config: unet.input_dim ", unet.input_dim, " differs from action_dim ",
            action_dim);
    require(std::size_t(unet.global_cond_dim) == std::size_t(n_obs_steps) * frame_feature_dim(),
            "model config: unet.global_cond_dim ", unet.global_cond_dim,
            " must be n_obs_steps x frame feature = ", n_obs_steps, " x ", frame_feature_dim());
    require(n_obs_steps - 1 + n_action_steps <= horizon, "model config: n_obs_steps - 1 + n_action_steps ",
            "must fit in horizon ", horizon);
  }
};

}  // namespace remapdp::io
