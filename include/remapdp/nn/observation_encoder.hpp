// ObservationEncoder: one frame's observations -> its feature (published-semantics.md §2), from a .rmap file.
//
//   feature = [view 0 | ... | view V-1 | normalised low-dim keys in order]
//   view i = Fusion(DINOv2_i(RgbChain_i(rgb_i)), PointMapViT_i(normaliser(pointmap_i)))    with rgb keys
//   view i = head_i(PointMapViT_i's class token of normaliser(pointmap_i))              without (dp_pmp)
//
// Inputs are raw: the encoder applies the normaliser of every key itself (model config
// "normalizer"). rgb: (3, H, W) float32 = the uint8 image's raw values, channels in the checkpoint's order;
// pointmaps: (3, H, W) world coordinates; low-dim: the raw vector. Keys are taken in sorted order,
// rgb key i paired with pointmap key i. A view is a pointmap key (and its rgb key, if the model has any).
//
// The RGB chain's two "max > 1" decisions are taken over all frames of a batch, so a caller that
// encodes each frame once (and caches its feature) combines statistics() over its history, passes
// the resulting decisions to encode_frame(), and re-encodes a cached frame only if they change.
// encode_batch() does exactly what the published batched code does for a list of frames.
//
// Weights are packed at construction and every workspace is allocated there: encode calls do not
// touch the heap. One encoder runs one call at a time (its workspaces are its own).
//
// With a pool of T <= V threads (V views), encode_frame() gives each thread an equal share of the
// views' work, in steps that run on one thread with no dispatch or join inside them: a view is
// the RGB chain and DINOv2's embedding, DINOv2's blocks one by one, then the rest (DINOv2's norm,
// the PointMap ViT, the fusion), each step weighed by its FLOPs; without rgb keys, the PointMap
// ViT's embedding, its blocks, then its norm and head. The steps of all views, in view
// order, are cut into T consecutive shares (McNaughton's wrap-around rule), so a view cut in two
// starts at the front of one thread's share and ends at the back of the previous thread's, after
// that thread's whole views: 3 views on 2 threads run as 1.5 views per thread where rounds of
// whole views left the third split op by op (docs/design/encoder-threads.md, "Views cut by
// steps, one thread each").
// With more threads than views, each operation is split across the pool instead. Every view has
// its own workspace lane, and the features are the same bits on any schedule, since every
// kernel's results are independent of the thread count.
#pragma once

#include <algorithm>
#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "remapdp/core/aligned_buffer.hpp"
#include "remapdp/io/model_config.hpp"
#include "remapdp/io/published_names.hpp"
#include "remapdp/io/weights.hpp"
#include "remapdp/nn/modality_fusion.hpp"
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
  // The encoder of a whole .rmap file, its configuration parsed here.
  explicit ObservationEncoder(const io::Weights& weights, const PackingOptions& packing = {})
      : ObservationEncoder(weights, io::ModelConfig::parse(weights.model_config()), packing) {}

  ObservationEncoder(const io::Weights& weights, const io::ModelConfig& config, const PackingOptions& packing = {}) {
    const WeightLoader w(weights, packing);
    rgb_keys_ = sorted(config.rgb_keys);
    pointmap_keys_ = sorted(config.pointmap_keys);
    lowdim_keys_ = config.lowdim_keys;
    lowdim_dims_ = config.lowdim_dims;
    for (const std::string& key : rgb_keys_) {
      chains_.emplace_back(Normalizer::of(config.normalizer(key)), buffer3(w, io::EncoderNames::rgb_mean(key)),
                           buffer3(w, io::EncoderNames::rgb_std(key)));
      dino_.push_back(dinov2_of(weights, w, key, config));
    }
    for (const std::string& key : pointmap_keys_) {
      pointmap_normalizers_.push_back(Normalizer::of(config.normalizer(key)));
      pointmap_vit_.push_back(load_pointmap_vit(w, key, config));
    }
    for (const std::string& key : lowdim_keys_) lowdim_normalizers_.push_back(Normalizer::of(config.normalizer(key)));
    const VitShape& pmp = pointmap_vit_[0].shape();
    pixels_ = pmp.image_height * pmp.image_width;
    lanes_.resize(views());
    if (fuses_rgb()) {
      const VitShape& rgb = dino_[0]->shape();
      fusion_ = Fusion(w, Fusion::shape_of(config.fusion, rgb.patches(), rgb.width, pmp.patches(), pmp.width));
      view_width_ = fusion_.width();
      plan_steps(rgb, pmp.flops() + fusion_.shape().flops());
      for (ViewLane& lane : lanes_) lane.allocate(&rgb, pmp, &fusion_.shape(), packing);
    } else {
      view_width_ = pmp.out_dim;
      plan_steps(pmp, pmp.flops() - pmp.embed_flops() - double(pmp.depth) * pmp.block().flops());
      for (ViewLane& lane : lanes_) lane.allocate(nullptr, pmp, nullptr, packing);
    }
    frame_statistics_.resize(rgb_keys_.size());
    batch_statistics_.resize(rgb_keys_.size());
    batch_decisions_.resize(rgb_keys_.size());
  }

  const std::vector<std::string>& rgb_keys() const { return rgb_keys_; }
  const std::vector<std::string>& pointmap_keys() const { return pointmap_keys_; }
  const std::vector<std::string>& lowdim_keys() const { return lowdim_keys_; }
  std::size_t views() const { return pointmap_keys_.size(); }
  bool fuses_rgb() const { return !rgb_keys_.empty(); }
  // Packed matrix bytes held, each shared DINOv2 once: what encoding a frame streams.
  std::size_t weight_bytes() const {
    std::size_t bytes = fusion_.weight_bytes();
    for (auto it = dino_.begin(); it != dino_.end(); ++it) {
      if (std::find(dino_.begin(), it, *it) == it) bytes += (*it)->weight_bytes();
    }
    for (const PointMapViT& vit : pointmap_vit_) bytes += vit.weight_bytes();
    return bytes;
  }
  std::size_t image_pixels() const { return pixels_; }
  std::size_t feature_dim() const {
    std::size_t d = views() * view_width_;
    for (std::size_t dim : lowdim_dims_) d += dim;
    return d;
  }

  // One frame's RGB-chain maxima, one entry per rgb key (cheap: no network).
  void statistics(const FrameObservation& frame, RgbStatistics* out) const {
    check(frame);
    for (std::size_t i = 0; i < chains_.size(); ++i) out[i] = chains_[i].statistics(frame.rgb[i], pixels_);
  }

  // feature (feature_dim() values) of one frame, with the RGB chain's decisions given per rgb key.
  void encode_frame(const FrameObservation& frame, const RgbDecisions* decisions, float* feature,
                    const Context& ctx) {
    check(frame);
    const std::size_t threads = ctx.pool != nullptr ? std::size_t(ctx.pool->size()) : 1;
    if (threads == 1 || threads > views()) {
      for (std::size_t view = 0; view < views(); ++view)
        run_steps(frame, decisions, view, 0, steps_per_view(), feature, ctx);
    } else {
      for (std::size_t view = 0; view < views(); ++view) handoffs_[view].store(kPending, std::memory_order_relaxed);
      ctx.pool->for_each_thread([&](int t, int n) {
        run_share(frame, decisions, std::size_t(t), std::size_t(n), feature, Context{nullptr, ctx.isa});
      });
    }
    float* lowdim = feature + views() * view_width_;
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
      for (std::size_t i = 0; i < chains_.size(); ++i)
        batch_statistics_[i] = batch_statistics_[i].merged(frame_statistics_[i]);
    }
    for (std::size_t i = 0; i < chains_.size(); ++i) batch_decisions_[i] = batch_statistics_[i].decisions();
    for (std::size_t f = 0; f < frames.size(); ++f)
      encode_frame(frames[f], batch_decisions_.data(), features.row(f), ctx);
  }

 private:
  // The scratch one view's encoding writes; rgb and fusion are null for a model without rgb keys.
  struct ViewLane {
    void allocate(const VitShape* rgb, const VitShape& pmp, const FusionShape* fusion, const PackingOptions& packing) {
      image.reshape({3 * pmp.image_height * pmp.image_width});
      pointmap_tokens.reshape({pmp.patches(), pmp.width});
      pointmap = VitWorkspace(pmp, packing);
      std::size_t tokens = pmp.patches() + 1;
      std::size_t depth = std::max({pmp.width, pmp.hidden, 3 * pmp.patch * pmp.patch});
      if (rgb != nullptr) {
        rgb_tokens.reshape({rgb->patches(), rgb->width});
        dino = VitWorkspace(*rgb, packing);
        fusion_ws = FusionWorkspace(*fusion, packing);
        tokens = std::max({tokens, rgb->patches() + 1, fusion->block.tokens});
        depth = std::max({depth, rgb->width, rgb->hidden, 3 * rgb->patch * rgb->patch, fusion->block.width,
                          fusion->block.hidden});
      }
      if (packing.format == WeightFormat::kBF16Dot) bf16_activations.resize(tokens * (depth + 1));
    }
    Tensor image;
    Tensor rgb_tokens;
    Tensor pointmap_tokens;
    VitWorkspace dino;
    VitWorkspace pointmap;
    FusionWorkspace fusion_ws;
    AlignedBuffer<std::uint16_t> bf16_activations;
  };

  // A view's steps: 0 the input and the embedding of the ViT whose blocks are split (DINOv2, or
  // the PointMap ViT without rgb keys), 1 .. depth its blocks, then the rest (`rest_flops`).
  // step_end_flops_[s]: the FLOPs of steps 0 .. s of a view (all views have the same shapes).
  std::size_t steps_per_view() const { return step_end_flops_.size(); }
  void plan_steps(const VitShape& split, double rest_flops) {
    double flops = split.embed_flops();
    step_end_flops_.push_back(flops);
    for (std::size_t b = 0; b < split.depth; ++b) step_end_flops_.push_back(flops += split.block().flops());
    step_end_flops_.push_back(flops + rest_flops);
    handoffs_ = std::make_unique<std::atomic<int>[]>(views());
  }

  // Steps [first, end) of view i, its fused feature into its columns of `feature` with the last.
  void run_steps(const FrameObservation& frame, const RgbDecisions* decisions, std::size_t i, std::size_t first,
                 std::size_t end, float* feature, const Context& caller) {
    ViewLane& lane = lanes_[i];
    Context ctx = caller;
    ctx.bf16_activations = &lane.bf16_activations;
    const std::size_t depth = steps_per_view() - 2;
    for (std::size_t s = first; s < end; ++s) {
      if (s == 0) {
        embed_view(frame, decisions, i, lane, ctx);
      } else if (s <= depth) {
        if (fuses_rgb()) dino_[i]->run_blocks(s - 1, s, lane.dino, ctx);
        else pointmap_vit_[i].run_blocks(s - 1, s, lane.pointmap, ctx);
      } else {
        finish_view(frame, i, lane, feature + i * view_width_, ctx);
      }
    }
  }
  void embed_view(const FrameObservation& frame, const RgbDecisions* decisions, std::size_t i, ViewLane& lane,
                  const Context& ctx) const {
    if (fuses_rgb()) {
      chains_[i].apply(frame.rgb[i], pixels_, decisions[i], lane.image.data());
      dino_[i]->embed(lane.image.data(), lane.dino, ctx);
    } else {
      pointmap_normalizers_[i].apply_planes(frame.pointmaps[i], pixels_, lane.image.data());
      pointmap_vit_[i].embed(lane.image.data(), lane.pointmap, ctx);
    }
  }
  void finish_view(const FrameObservation& frame, std::size_t i, ViewLane& lane, float* out, const Context& ctx) const {
    if (!fuses_rgb()) return pointmap_vit_[i].finish_with_head(out, lane.pointmap, ctx);
    dino_[i]->finish(lane.rgb_tokens.matrix(), lane.dino, ctx);
    pointmap_normalizers_[i].apply_planes(frame.pointmaps[i], pixels_, lane.image.data());
    pointmap_vit_[i].forward(lane.image.data(), lane.pointmap_tokens.matrix(), lane.pointmap, ctx);
    fusion_.forward(lane.rgb_tokens.matrix(), lane.pointmap_tokens.matrix(), out, lane.fusion_ws, ctx);
  }

  // Thread t of n's share (n <= views(), so a share holds at least one view boundary): the global
  // steps (view * steps_per_view() + step) whose FLOP midpoints fall in [t, t + 1) / n of the
  // total. It runs the first part of the view it shares with thread t + 1 first, its whole views,
  // then the rest of the view whose first part thread t - 1 ran first: a view costs at most a
  // share, so that part is done (or nearly) by the time it is needed.
  void run_share(const FrameObservation& frame, const RgbDecisions* decisions, std::size_t t, std::size_t n,
                 float* feature, const Context& ctx) {
    const std::size_t steps = steps_per_view();
    const std::size_t begin = share_start(t, n), end = share_start(t + 1, n);
    const std::size_t first_whole = (begin + steps - 1) / steps, end_whole = end / steps;
    if (end % steps != 0) {
      try {
        run_steps(frame, decisions, end_whole, 0, end % steps, feature, ctx);
      } catch (...) {
        handoffs_[end_whole].store(kFailed, std::memory_order_release);
        throw;
      }
      handoffs_[end_whole].store(kReady, std::memory_order_release);
    }
    for (std::size_t view = first_whole; view < end_whole; ++view)
      run_steps(frame, decisions, view, 0, steps, feature, ctx);
    if (begin % steps != 0 && await_handoff(begin / steps))  // else its first part failed, and says why
      run_steps(frame, decisions, begin / steps, begin % steps, steps, feature, ctx);
  }

  // The first global step of thread t's share (n threads).
  std::size_t share_start(std::size_t t, std::size_t n) const {
    const std::size_t steps = steps_per_view();
    const double view_flops = step_end_flops_.back();
    const double target = view_flops * double(views()) * double(t) / double(n);
    std::size_t g = 0;
    for (; g < views() * steps; ++g) {
      const std::size_t s = g % steps;
      const double start = double(g / steps) * view_flops + (s == 0 ? 0.0 : step_end_flops_[s - 1]);
      const double mid = 0.5 * (start + double(g / steps) * view_flops + step_end_flops_[s]);
      if (mid >= target) break;
    }
    return g;
  }

  bool await_handoff(std::size_t view) const {
    int state;
    while ((state = handoffs_[view].load(std::memory_order_acquire)) == kPending) std::this_thread::yield();
    return state == kReady;
  }

  // DINOv2 of rgb key `key`: an earlier key's where the file stores the two as one (the frozen
  // copies of the published policy), so that one packed copy serves every view.
  std::shared_ptr<const DinoV2> dinov2_of(const io::Weights& weights, const WeightLoader& w, const std::string& key,
                                          const io::ModelConfig& config) const {
    const std::string model = io::VitNames::dinov2(key).model;
    for (std::size_t j = 0; j < dino_.size(); ++j) {
      if (weights.same_storage(io::VitNames::dinov2(rgb_keys_[j]).model, model)) return dino_[j];
    }
    return std::make_shared<const DinoV2>(load_dinov2(w, key, config));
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
    require(frame.rgb.size() == rgb_keys_.size() && frame.pointmaps.size() == views() &&
                frame.lowdim.size() == lowdim_keys_.size(),
            "frame: ", frame.rgb.size(), " rgb, ", frame.pointmaps.size(), " pointmap and ", frame.lowdim.size(),
            " low-dim inputs, expected ", rgb_keys_.size(), ", ", views(), " and ", lowdim_keys_.size());
  }

  std::vector<std::string> rgb_keys_;
  std::vector<std::string> pointmap_keys_;
  std::vector<std::string> lowdim_keys_;
  std::vector<std::size_t> lowdim_dims_;
  std::vector<RgbChain> chains_;
  std::vector<std::shared_ptr<const DinoV2>> dino_;  // per rgb key; frozen copies stored once share one
  std::vector<Normalizer> pointmap_normalizers_;
  std::vector<PointMapViT> pointmap_vit_;
  std::vector<Normalizer> lowdim_normalizers_;
  Fusion fusion_;  // empty without rgb keys
  std::size_t view_width_ = 0;
  std::size_t pixels_ = 0;
  std::vector<double> step_end_flops_;
  // Per view, whether the first part of a view cut between two threads is done.
  static constexpr int kPending = 0, kReady = 1, kFailed = 2;
  std::unique_ptr<std::atomic<int>[]> handoffs_;
  std::vector<ViewLane> lanes_;
  std::vector<RgbStatistics> frame_statistics_;
  std::vector<RgbStatistics> batch_statistics_;
  std::vector<RgbDecisions> batch_decisions_;
};

}  // namespace remapdp::nn
