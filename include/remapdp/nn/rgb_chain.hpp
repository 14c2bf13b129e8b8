// The observation normaliser and the published RGB preprocessing chain (published-semantics.md §2, steps 1-4),
// bit-exact in float32.
//
//   1. normaliser      x = x * scale[c] + offset[c]          (a multiply, then an add)
//   2. QUIRK           if max(batch) > 1: x = x / 255
//   3. ImageNet        x = (x - mean[c]) / std[c]
//   4. QUIRK           if max(batch) > 1: x = x / 255; then x = (x - mean'[c]) / std'[c] (module buffers)
//
// The two "max > 1" decisions are taken over the batch of all frames of a key, so they are split
// out: statistics() gives one frame's maxima, decide() combines frames, apply() runs the chain.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "remapdp/core/error.hpp"
#include "remapdp/io/model_config.hpp"

namespace remapdp::nn {

// x * scale + offset rounded twice, as PyTorch computes it: the product is pinned to a register so
// no compiler flag (-ffp-contract=fast, -march with FMA) can fuse it into one rounding.
inline float multiply_then_add(float x, float scale, float offset) {
  float product = x * scale;
#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
  asm("" : "+x"(product));
#else
  volatile float barrier = product;
  product = barrier;
#endif
  return product + offset;
}

// Per-index affine normaliser of one observation key (model config "normalizer"/<key>).
struct Normalizer {
  std::vector<float> scale;
  std::vector<float> offset;

  static Normalizer of(const io::NormalizerConfig& c) { return {c.scale, c.offset}; }
  float apply(float x, std::size_t index) const { return multiply_then_add(x, scale[index], offset[index]); }

  // out[i] = normalised in[i] for a vector of scale.size() values.
  void apply(const float* in, float* out) const {
    for (std::size_t i = 0; i < scale.size(); ++i) out[i] = apply(in[i], i);
  }
  // out = normalised (C, H, W) planes, channel c using entry c.
  void apply_planes(const float* in, std::size_t pixels, float* out) const {
    for (std::size_t c = 0; c < scale.size(); ++c)
      for (std::size_t p = 0; p < pixels; ++p) out[c * pixels + p] = apply(in[c * pixels + p], c);
  }
};

inline constexpr std::array<float, 3> kImagenetMean{0.485f, 0.456f, 0.406f};
inline constexpr std::array<float, 3> kImagenetStd{0.229f, 0.224f, 0.225f};

// The two branch decisions of the chain for one key, shared by every frame of the batch.
struct RgbDecisions {
  bool divide_input = false;       // step 2
  bool divide_imagenet = false;    // step 4
  bool operator==(const RgbDecisions& o) const {
    return divide_input == o.divide_input && divide_imagenet == o.divide_imagenet;
  }
  bool operator!=(const RgbDecisions& o) const { return !(*this == o); }
};

// One frame's maxima: after step 1, and after step 3 for each step-2 decision ([false, true]).
struct RgbStatistics {
  float normalized_max = -INFINITY;
  std::array<float, 2> imagenet_max{-INFINITY, -INFINITY};

  // The maxima of a batch holding both frames' pixels.
  RgbStatistics merged(const RgbStatistics& o) const {
    return RgbStatistics{std::max(normalized_max, o.normalized_max),
                         {std::max(imagenet_max[0], o.imagenet_max[0]), std::max(imagenet_max[1], o.imagenet_max[1])}};
  }
  // The decisions PyTorch takes on a batch with these maxima.
  RgbDecisions decisions() const {
    const bool divide_input = normalized_max > 1.0f;
    return RgbDecisions{divide_input, imagenet_max[divide_input ? 1 : 0] > 1.0f};
  }
};

class RgbChain {
 public:
  RgbChain() = default;
  // normalizer: 3 channels; mean/std: the DINOv2 wrapper's own buffers (used in step 4).
  RgbChain(Normalizer normalizer, std::array<float, 3> module_mean, std::array<float, 3> module_std)
      : normalizer_(std::move(normalizer)), module_mean_(module_mean), module_std_(module_std) {
    require(normalizer_.scale.size() == 3, "RgbChain: normaliser has ", normalizer_.scale.size(),
            " channels, expected 3");
  }

  // image: (3, H, W) as the network receives it before the normaliser (raw 0..255 values).
  RgbStatistics statistics(const float* image, std::size_t pixels) const {
    RgbStatistics s;
    for (std::size_t c = 0; c < 3; ++c)
      for (std::size_t p = 0; p < pixels; ++p) {
        const float x = normalizer_.apply(image[c * pixels + p], c);
        s.normalized_max = std::max(s.normalized_max, x);
        s.imagenet_max[0] = std::max(s.imagenet_max[0], imagenet(x, c));
        s.imagenet_max[1] = std::max(s.imagenet_max[1], imagenet(x / 255.0f, c));
      }
    return s;
  }

  // out (3, H, W) = steps 1-4 of image with the batch's decisions.
  void apply(const float* image, std::size_t pixels, RgbDecisions d, float* out) const {
    for (std::size_t c = 0; c < 3; ++c)
      for (std::size_t p = 0; p < pixels; ++p) {
        float x = normalizer_.apply(image[c * pixels + p], c);
        if (d.divide_input) x = x / 255.0f;
        x = imagenet(x, c);
        if (d.divide_imagenet) x = x / 255.0f;
        out[c * pixels + p] = (x - module_mean_[c]) / module_std_[c];
      }
  }

 private:
  static float imagenet(float x, std::size_t c) { return (x - kImagenetMean[c]) / kImagenetStd[c]; }

  Normalizer normalizer_;
  std::array<float, 3> module_mean_{};
  std::array<float, 3> module_std_{};
};

}  // namespace remapdp::nn
