// Seeded random weights for a model configuration: demo and benchmark models with the published
// layout, made without PyTorch. They are untrained: their actions mean nothing. A tool of this
// project (init-model, the demo, the benchmarks), not part of the installed SDK.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "remapdp/core/bf16.hpp"
#include "remapdp/io/model_spec.hpp"
#include "remapdp/io/published_names.hpp"
#include "remapdp/io/weights.hpp"

namespace remapdp::tools {

namespace detail {

inline bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// The frozen DINOv2 copies are identical in a trained checkpoint: name every copy as the first.
inline std::string canonical_name(const std::string& name, const std::vector<std::string>& rgb_keys) {
  for (const std::string& key : rgb_keys) {
    const std::string prefix = io::EncoderNames::key_model(key) + ".";
    if (name.compare(0, prefix.size(), prefix) == 0) {
      return io::EncoderNames::key_model(rgb_keys.front()) + "." + name.substr(prefix.size());
    }
  }
  return name;
}

inline std::uint64_t fnv1a(const std::string& text) {
  std::uint64_t hash = 1469598103934665603ull;
  for (unsigned char c : text) hash = (hash ^ c) * 1099511628211ull;
  return hash;
}

// PyTorch-like spreads: matrices ~ N(0, 1/(3 fan_in)), norm weights near 1, LayerScale 0.1,
// biases and embeddings small; the rgb wrappers' mean/std buffers hold the ImageNet constants.
inline std::vector<float> seeded_values(const io::TensorSpec& spec, const std::string& canonical, std::uint64_t seed) {
  std::size_t numel = 1;
  for (std::int64_t d : spec.shape) numel *= static_cast<std::size_t>(d);
  std::vector<float> values(numel);
  if (ends_with(spec.name, ".mean") || ends_with(spec.name, ".std")) {
    const bool mean = ends_with(spec.name, ".mean");
    const float imagenet[2][3] = {{0.485f, 0.456f, 0.406f}, {0.229f, 0.224f, 0.225f}};
    for (std::size_t c = 0; c < numel; ++c) values[c] = imagenet[mean ? 0 : 1][c % 3];
    return values;
  }
  std::mt19937_64 rng(seed ^ fnv1a(canonical));
  std::normal_distribution<float> normal(0.f, 1.f);
  const bool matrix = io::is_matrix(spec.name, spec.shape);
  const bool norm_weight = spec.shape.size() == 1 && ends_with(spec.name, "weight");
  const float fan_in = matrix ? static_cast<float>(numel / static_cast<std::size_t>(spec.shape[0])) : 1.f;
  for (float& v : values) {
    const float n = normal(rng);
    if (ends_with(spec.name, "gamma")) v = 0.1f + 0.05f * n;
    else if (norm_weight) v = 1.f + 0.1f * n;
    else if (matrix) v = n / std::sqrt(3.f * fan_in);
    else v = 0.02f * n;
  }
  return values;
}

}  // namespace detail

// Writes a .rmap holding every tensor `model` implies (io::model_tensor_specs), drawn from `seed`;
// matrices are stored as `matrix_dtype` (f32 or bf16), everything else as f32.
inline void write_seeded_model(const nlohmann::json& model, std::uint64_t seed, io::DType matrix_dtype,
                               const std::string& path) {
  require(matrix_dtype == io::DType::kF32 || matrix_dtype == io::DType::kBF16,
          "seeded model: matrices must be f32 or bf16");
  const io::ModelConfig config = io::ModelConfig::parse(model);
  const std::vector<io::TensorSpec> specs = io::model_tensor_specs(config);
  const std::vector<std::string>& rgb_keys = config.rgb_keys;
  io::WeightsWriter writer;
  writer.set_metadata({{"format", "remapdp.rmap"}, {"model", model},
                       {"generator", {{"tool", "remapdp init-model"}, {"seed", seed}, {"trained", false}}}});
  for (const io::TensorSpec& spec : specs) {
    const std::vector<float> values = detail::seeded_values(spec, detail::canonical_name(spec.name, rgb_keys), seed);
    if (matrix_dtype == io::DType::kBF16 && io::is_matrix(spec.name, spec.shape)) {
      std::vector<std::uint16_t> packed(values.size());
      for (std::size_t i = 0; i < values.size(); ++i) packed[i] = float_to_bf16(values[i]);
      writer.add(spec.name, io::DType::kBF16, spec.shape, packed.data());
    } else {
      writer.add(spec.name, io::DType::kF32, spec.shape, values.data());
    }
  }
  writer.write(path);
}

}  // namespace remapdp::tools
