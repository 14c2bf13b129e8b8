// Fuzzes the .npy parser: any bytes must give an array or a remapdp::Error, nothing else.
#include <cstddef>
#include <cstdint>

#include "remapdp/core/error.hpp"
#include "remapdp/io/npy.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const auto array = remapdp::io::parse_npy(data, size, "fuzz.npy");
    volatile std::size_t sink = array.element_count();
    (void)sink;
  } catch (const remapdp::Error&) {
  }
  return 0;
}
