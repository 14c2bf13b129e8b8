// WeightLoader: layers built from the published state-dict names of a .rmap file, shapes checked.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "remapdp/io/weights.hpp"
#include "remapdp/nn/layers.hpp"
#include "remapdp/nn/tensor.hpp"

namespace remapdp::nn {

class WeightLoader {
 public:
  WeightLoader(const io::Weights& weights, PackingOptions packing) : weights_(weights), packing_(packing) {}
  const PackingOptions& packing() const { return packing_; }

  // The values of `name`, which must have exactly `shape`, widened to float32. Every tensor is
  // read through here or floats() to be packed, so its file pages are released once read: the
  // packed copy is what stays resident.
  std::vector<float> values(const std::string& name, const std::vector<std::int64_t>& shape) const {
    const io::TensorView& t = weights_.tensor(name, shape);
    std::vector<float> v = t.to_f32();
    weights_.release(t);
    return v;
  }

  // A tensor as float32: `data` points into the mapped file when stored f32, else into `widened`;
  // the file pages are released when it goes.
  class Floats {
   public:
    Floats(const io::Weights& weights, const io::TensorView& t) : weights_(weights), tensor_(t) {
      if (t.dtype == io::DType::kF32) {
        data = t.f32();
      } else {
        widened = t.to_f32();
        data = widened.data();
      }
    }
    Floats(const Floats&) = delete;
    Floats& operator=(const Floats&) = delete;
    ~Floats() { weights_.release(tensor_); }

    std::vector<float> widened;
    const float* data = nullptr;

   private:
    const io::Weights& weights_;
    const io::TensorView& tensor_;
  };
  // values(), without copying an f32 tensor: the packers of large convolutions read it in place.
  Floats floats(const std::string& name, const std::vector<std::int64_t>& shape) const {
    return Floats(weights_, weights_.tensor(name, shape));
  }

  // nn.Linear `module`.weight [out, in] and `module`.bias [out].
  Linear linear(const std::string& module, std::size_t out, std::size_t in) const {
    return linear(module + ".weight", module + ".bias", out, in);
  }
  Linear linear(const std::string& weight, const std::string& bias, std::size_t out, std::size_t in) const {
    const std::vector<float> w = values(weight, {std::int64_t(out), std::int64_t(in)});
    return Linear(ConstMatrixRef(w.data(), out, in), values(bias, {std::int64_t(out)}), packing_);
  }

  // nn.LayerNorm `module`.weight and `module`.bias of `width`.
  LayerNorm layer_norm(const std::string& module, std::size_t width, float eps) const {
    return LayerNorm(values(module + ".weight", {std::int64_t(width)}), values(module + ".bias", {std::int64_t(width)}),
                     eps);
  }

  // nn.Conv2d(3, out, patch, stride=patch) `module`.weight [out, 3, p, p] as a patch embedding.
  PatchEmbedding patch_embedding(const std::string& module, std::size_t out, std::size_t patch) const {
    const std::int64_t p = static_cast<std::int64_t>(patch);
    const std::vector<float> w = values(module + ".weight", {std::int64_t(out), 3, p, p});
    return PatchEmbedding(ConstMatrixRef(w.data(), out, 3 * patch * patch),
                          values(module + ".bias", {std::int64_t(out)}), 3, patch, packing_);
  }

 private:
  const io::Weights& weights_;
  PackingOptions packing_;
};

}  // namespace remapdp::nn
