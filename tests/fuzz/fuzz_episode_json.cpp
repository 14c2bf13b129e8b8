// Fuzzes the episode JSON reader: any text must give an Episode or a remapdp::Error.
#include <cstddef>
#include <cstdint>

#include <nlohmann/json.hpp>

#include "remapdp/core/error.hpp"
#include "remapdp/io/episode.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const nlohmann::json json = nlohmann::json::parse(data, data + size, nullptr, /*allow_exceptions=*/false);
  if (json.is_discarded()) return 0;  // malformed JSON is nlohmann's to reject; read_json_file maps it to an Error
  try {
    const remapdp::io::Episode episode = remapdp::io::episode_from_json(json, "fuzz/episode.json");
    const remapdp::io::Episode again = remapdp::io::episode_from_json(remapdp::io::episode_to_json(episode), "again");
    if (again.frames.size() != episode.frames.size()) __builtin_trap();  // what it writes it must read back
  } catch (const remapdp::Error&) {
  }
  return 0;
}
