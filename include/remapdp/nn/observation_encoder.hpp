// ObservationEncoder: one frame's observations -> its feature (REFERENCE.md 2), from a .rmap file.
//
//   feature = [fused view 0 | ... | fused view V-1 | normalised low-dim keys in order]
//   fused view i = Fusion(DINOv2_i(RgbChain_i(rgb_i)), PointMapViT_i(normaliser(pointmap_i)))
//
// Inputs are raw: the encoder applies the normaliser of every key itself (model config
// "normalizer"). rgb: (3, H, W) float32 = uint8 image / 255, channels in the checkpoint's order;
// pointmaps: (3, H, W) world coordinates; low-dim: the raw vector. Keys are taken in sorted order,
// rgb key i paired with pointmap key i.
//
// The RGB chain's two "max > 1" decisions are taken over all frames of a batch, so a caller that
// encodes each frame once (and caches its feature) combines statistics() over its history, passes
// the resulting decisions to encode_frame(), and re-encodes a cached frame only if they change.
// encode_batch() does exactly what the published batched code does for a list of frames.
//
// Weights are packed at construction and every workspace is allocated there: encode calls do not
// touch the heap. One encoder runs one call at a time (its workspaces are its own).
//
// With a pool of T threads, encode_frame() runs the views in rounds of T, one whole view per
// thread (one workspace lane each), and splits each operation of the views left over across the
// pool. A whole view per thread has no dispatch or join inside it and reads nothing another core
// wrote; the features are the same bits either way, since every kernel's results are
// independent of the thread count.
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "remapdp/core/aligned_buffer.hpp"
#include "remapdp/io/weights.hpp"
#include "remapdp/nn/fusion.hpp"
#include "remapdp/nn/layers.hpp"
#include "remapdp/nn/rgb_chain.hpp"
#include "remapdp/nn/tensor.hpp"
#include "remapdp/nn/vit.hpp"
#include "remapdp/nn/weight_loader.hpp"

namespace remapdp::nn {

// One frame's inputs, pointers per key in sorted key order (low-dim keys in config order).
struct FrameObservation {
  std::vector<const float*> rgb;
  std::vector<const float*> pointmaps;
  std::vector<const float*> lowdim;
};

class ObservationEncoder {
 public:
  explicit ObservationEncoder(const io::Weights& weights, const PackingOptions& packing = {}) {
    const WeightLoader w(weights, packing);
    const nlohmann::json& model = weights.model_config();
    rgb_keys_ = sorted(model.at("rgb_keys").get<std::vector<std::string>>());
    pointmap_keys_ = sorted(model.at("pointmap_keys").get<std::vector<std::string>>());
    lowdim_keys_ = model.at("lowdim_keys").get<std::vector<std::string>>();
    lowdim_dims_ = model.at("lowdim_dims").get<std::vector<std::size_t>>();
    require(!rgb_keys_.empty() && rgb_keys_.size() == pointmap_keys_.size(), weights.path(), ": ", rgb_keys_.size(),
            " rgb keys and ", pointmap_keys_.size(), " pointmap keys; each view needs one of each");
    require(lowdim_keys_.size() == lowdim_dims_.size(), weights.path(), ": ", lowdim_keys_.size(),
            " low-dim keys but ", lowdim_dims_.size(), " low-dim dims");
    for (const std::string& key : rgb_keys_) {
      const std::string prefix = "obs_encoder.key_model_map." + key + ".";
      chains_.emplace_back(Normalizer::from_config(model, key, 3), buffer3(w, prefix + "mean"),
                           buffer3(w, prefix + "std"));
      dino_.push_back(load_dinov2(w, key));
    }
    for (const std::string& key : pointmap_keys_) {
      pointmap_normalizers_.push_back(Normalizer::from_config(model, key, 3));
      pointmap_vit_.push_back(load_pointmap_vit(w, key));
    }
    for (std::size_t i = 0; i < lowdim_keys_.size(); ++i)
      lowdim_normalizers_.push_back(Normalizer::from_config(model, lowdim_keys_[i], lowdim_dims_[i]));
    const VitShape& rgb = dino_[0].shape();
    const VitShape& pmp = pointmap_vit_[0].shape();
    fusion_ = Fusion(w, Fusion::shape_from_config(model.at("fusion"), rgb.patches(), rgb.width, pmp.patches(),
                                                  pmp.width));
    pixels_ = rgb.image_height * rgb.image_width;
    // One lane per view: a pool of any size finds a lane for each thread of a round.
    lanes_.resize(views());
    for (ViewLane& lane : lanes_) lane.allocate(rgb, pmp, fusion_.shape(), packing);
    frame_statistics_.resize(views());
    batch_statistics_.resize(views());
    batch_decisions_.resize(views());
  }

  const std::vector<std::string>& rgb_keys() const { return rgb_keys_; }
  const std::vector<std::string>& pointmap_keys() const { return pointmap_keys_; }
  const std::vector<std::string>& lowdim_keys() const { return lowdim_keys_; }
  std::size_t views() const { return rgb_keys_.size(); }
  std::size_t image_pixels() const { return pixels_; }
  std::size_t feature_dim() const {
    std::size_t d = views() * fusion_.width();
    for (std::size_t dim : lowdim_dims_) d += dim;
    return d;
  }

  // One frame's RGB-chain maxima, one entry per rgb key (cheap: no network).
  void statistics(const FrameObservation& frame, RgbStatistics* out) const {
    check(frame);
    for (std::size_t i = 0; i < views(); ++i) out[i] = chains_[i].statistics(frame.rgb[i], pixels_);
  }

  // feature (feature_dim() values) of one frame, with the RGB chain's decisions given per rgb key.
  void encode_frame(const FrameObservation& frame, const RgbDecisions* decisions, float* feature,
                    const Context& ctx) {
    check(frame);
    const std::size_t threads = ctx.pool != nullptr ? std::size_t(ctx.pool->size()) : 1;
    std::size_t view = 0;
    if (threads > 1) {
      for (; view + threads <= views(); view += threads) {
        ctx.pool->for_each_thread([&](int t, int) {
          const std::size_t lane = std::size_t(t);
          encode_view(frame, decisions, view + lane, feature, lanes_[lane], Context{nullptr, ctx.isa});
        });
      }
    }
    for (; view < views(); ++view) encode_view(frame, decisions, view, feature, lanes_[0], ctx);
    float* lowdim = feature + views() * fusion_.width();
    for (std::size_t k = 0; k < lowdim_keys_.size(); ++k) {
      lowdim_normalizers_[k].apply(frame.lowdim[k], lowdim);
      lowdim += lowdim_dims_[k];
    }
  }

  // features (frames x feature_dim()) as the published code computes a batch: each rgb key's
  // decisions taken on the maxima over all frames.
  void encode_batch(const std::vector<FrameObservation>& frames, MatrixRef features, const Context& ctx) {
    require(features.rows == frames.size() && features.cols == feature_dim(), "encode_batch: features are ",
            features.rows, "x", features.cols, ", expected ", frames.size(), "x", feature_dim());
    std::fill(batch_statistics_.begin(), batch_statistics_.end(), RgbStatistics{});
    for (const FrameObservation& f : frames) {
      statistics(f, frame_statistics_.data());
      for (std::size_t i = 0; i < views(); ++i)
        batch_statistics_[i] = batch_statistics_[i].merged(frame_statistics_[i]);
    }
    for (std::size_t i = 0; i < views(); ++i) batch_decisions_[i] = batch_statistics_[i].decisions();
    for (std::size_t f = 0; f < frames.size(); ++f)
      encode_frame(frames[f], batch_decisions_.data(), features.row(f), ctx);
  }

 private:
  // The scratch one view's encoding writes.
  struct ViewLane {
    void allocate(const VitShape& rgb, const VitShape& pmp, const FusionShape& fusion, const PackingOptions& packing) {
      image.reshape({3 * rgb.image_height * rgb.image_width});
      rgb_tokens.reshape({rgb.patches(), rgb.width});
      pointmap_tokens.reshape({pmp.patches(), pmp.width});
      dino = VitWorkspace(rgb, packing);
      pointmap = VitWorkspace(pmp, packing);
      fusion_ws = FusionWorkspace(fusion, packing);
      if (packing.format == WeightFormat::kBF16Dot) {
        const std::size_t tokens = std::max({rgb.patches() + 1, pmp.patches() + 1, fusion.block.tokens});
        const std::size_t depth = std::max({rgb.width, rgb.hidden, 3 * rgb.patch * rgb.patch, pmp.width, pmp.hidden,
                                            3 * pmp.patch * pmp.patch, fusion.block.width, fusion.block.hidden});
        bf16_activations.resize(tokens * (depth + 1));
      }
    }
    Tensor image;
    Tensor rgb_tokens;
    Tensor pointmap_tokens;
    VitWorkspace dino;
    VitWorkspace pointmap;
    FusionWorkspace fusion_ws;
    AlignedBuffer<std::uint16_t> bf16_activations;
  };

  // View i's fused feature into its columns of `feature`, on `lane` and the caller's context.
  void encode_view(const FrameObservation& frame, const RgbDecisions* decisions, std::size_t i, float* feature,
                   ViewLane& lane, const Context& caller) const {
    Context ctx = caller;
    ctx.bf16_activations = &lane.bf16_activations;
    chains_[i].apply(frame.rgb[i], pixels_, decisions[i], lane.image.data());
    dino_[i].forward(lane.image.data(), lane.rgb_tokens.matrix(), lane.dino, ctx);
    pointmap_normalizers_[i].apply_planes(frame.pointmaps[i], pixels_, lane.image.data());
    pointmap_vit_[i].forward(lane.image.data(), lane.pointmap_tokens.matrix(), lane.pointmap, ctx);
    fusion_.forward(lane.rgb_tokens.matrix(), lane.pointmap_tokens.matrix(), feature + i * fusion_.width(),
                    lane.fusion_ws, ctx);
  }

  static std::vector<std::string> sorted(std::vector<std::string> keys) {
    std::sort(keys.begin(), keys.end());
    return keys;
  }
  static std::array<float, 3> buffer3(const WeightLoader& w, const std::string& name) {
    const std::vector<float> v = w.values(name, {1, 3, 1, 1});
    return {v[0], v[1], v[2]};
  }
  void check(const FrameObservation& frame) const {
    require(frame.rgb.size() == views() && frame.pointmaps.size() == views() &&
                frame.lowdim.size() == lowdim_keys_.size(),
            "frame: ", frame.rgb.size(), " rgb, ", frame.pointmaps.size(), " pointmap and ", frame.lowdim.size(),
            " low-dim inputs, expected ", views(), ", ", views(), " and ", lowdim_keys_.size());
  }

  std::vector<std::string> rgb_keys_;
  std::vector<std::string> pointmap_keys_;
  std::vector<std::string> lowdim_keys_;
  std::vector<std::size_t> lowdim_dims_;
  std::vector<RgbChain> chains_;
  std::vector<DinoV2> dino_;
  std::vector<Normalizer> pointmap_normalizers_;
  std::vector<PointMapViT> pointmap_vit_;
  std::vector<Normalizer> lowdim_normalizers_;
  Fusion fusion_;
  std::size_t pixels_ = 0;
  std::vector<ViewLane> lanes_;
  std::vector<RgbStatistics> frame_statistics_;
  std::vector<RgbStatistics> batch_statistics_;
  std::vector<RgbDecisions> batch_decisions_;
};

}  // namespace remapdp::nn
