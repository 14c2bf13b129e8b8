// Fuzzes the .rmap reader: any file must open into checked views or give a remapdp::Error.
#include <sys/mman.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <string>

#include "remapdp/core/error.hpp"
#include "remapdp/io/model_spec.hpp"
#include "remapdp/io/weights.hpp"

namespace {

// The reader takes a path; an in-memory file keeps the fuzz loop off the disk.
class MemoryFile {
 public:
  MemoryFile(const std::uint8_t* data, std::size_t size) : fd_(::memfd_create("fuzz.rmap", 0)) {
    if (fd_ < 0) __builtin_trap();
    for (std::size_t done = 0; done < size;) {
      const ::ssize_t n = ::write(fd_, data + done, size - done);
      if (n <= 0) __builtin_trap();
      done += static_cast<std::size_t>(n);
    }
  }
  ~MemoryFile() { ::close(fd_); }
  std::string path() const { return "/proc/self/fd/" + std::to_string(fd_); }

 private:
  int fd_;
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const MemoryFile file(data, size);
  // The first byte picks mapping or reading, so both byte sources are exercised.
  const auto load = size > 0 && (data[0] & 1) ? remapdp::io::Weights::Load::kRead : remapdp::io::Weights::Load::kMap;
  try {
    const remapdp::io::Weights weights = remapdp::io::Weights::open(file.path(), load);
    weights.verify_checksums();
    volatile std::size_t sink = weights.stored_bytes();
    for (const remapdp::io::TensorView& t : weights.tensors()) {
      if (t.bytes > 0)
        sink = sink + static_cast<std::size_t>(t.data[0]) + static_cast<std::size_t>(t.data[t.bytes - 1]);
    }
    remapdp::io::check_model_tensors(weights);
  } catch (const remapdp::Error&) {
  }
  return 0;
}
