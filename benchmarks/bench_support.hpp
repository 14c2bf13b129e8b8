// Shared by the benchmarks: paths into the bundled data, the published model configuration and
// seeded random inputs.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "remapdp/io/rig_json.hpp"

namespace remapdp::bench {

// A file of the bundled examples/data folder (the compile definition set by benchmarks/CMakeLists.txt).
inline std::string source_data(const std::string& relative) {
  return std::string(REMAPDP_SOURCE_DATA_DIR) + "/" + relative;
}

// docs/model-config.md's published sizes with the demo normalisers and rig.
inline nlohmann::json published_model_config() {
  return io::read_json_file(source_data("published_model_config.json")).at("model");
}

// splitmix64: a fast seeded stream of uniform floats in [-1, 1).
struct Uniform {
  std::uint64_t state;
  float operator()() {
    std::uint64_t z = (state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return float((z ^ (z >> 31)) >> 40) * 0x1.0p-23f - 1.0f;
  }
};

// `count` values uniform in [lo, hi), the same for the same seed.
inline std::vector<float> uniform_values(std::size_t count, float lo, float hi, std::uint64_t seed) {
  Uniform uniform{seed};
  std::vector<float> values(count);
  for (float& v : values) v = lo + (hi - lo) * 0.5f * (uniform() + 1.0f);
  return values;
}

}  // namespace remapdp::bench
