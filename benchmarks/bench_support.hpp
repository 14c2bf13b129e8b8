// Shared by the benchmarks: paths into the bundled data and the published model configuration.
#pragma once

#include <string>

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

}  // namespace remapdp::bench
