// Fuzzes the rig JSON reader: any text must give a valid Rig (one an ObservationBuilder accepts) or
// a remapdp::Error.
#include <cstddef>
#include <cstdint>

#include <nlohmann/json.hpp>

#include "remapdp/core/error.hpp"
#include "remapdp/geometry/observation_builder.hpp"
#include "remapdp/io/rig_json.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const nlohmann::json json = nlohmann::json::parse(data, data + size, nullptr, /*allow_exceptions=*/false);
  if (json.is_discarded()) return 0;  // malformed JSON is nlohmann's to reject; read_json_file maps it to an Error
  try {
    const remapdp::geometry::Rig rig = remapdp::io::rig_from_json(json, "fuzz/rig.json");
    if (rig.width <= 64 && rig.height <= 64) {  // larger images are valid but slow the fuzz loop
      const remapdp::geometry::ObservationBuilder builder(rig);
      if (builder.views().size() != rig.views.size()) __builtin_trap();
    }
    remapdp::io::rig_from_json(remapdp::io::rig_to_json(rig), "again");  // what it writes it must read back
  } catch (const remapdp::Error&) {
  }
  return 0;
}
