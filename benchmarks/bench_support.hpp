// Shared by the benchmarks: the published model configuration, read from the bundled data.
#pragma once

#include <nlohmann/json.hpp>

#include "remapdp/io/rig_json.hpp"

namespace remapdp::bench {

// docs/model-config.md's published sizes with the demo normalisers and rig.
inline nlohmann::json published_model_config() {
  return io::read_json_file(REMAPDP_SOURCE_DATA_DIR "/published_model_config.json").at("model");
}

}  // namespace remapdp::bench
