// Helpers of the io tests: fixture paths, fields of a file's bytes, and small hand-built .rmap files.
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "../support/test_support.hpp"
#include "remapdp/core/error.hpp"
#include "remapdp/io/weights.hpp"

namespace remapdp::io::test {

inline std::string fixture(const std::string& relative) { return remapdp::test::test_data("io/" + relative); }
// A scratch path of this test binary, unique per test name.
inline std::string scratch(const std::string& name) { return remapdp::test::test_data("io_scratch_" + name); }

template <typename T>
T read_at(const std::string& bytes, std::size_t at) {
  T value;
  std::memcpy(&value, bytes.data() + at, sizeof value);
  return value;
}
template <typename T>
void write_at(std::string& bytes, std::size_t at, T value) {
  std::memcpy(bytes.data() + at, &value, sizeof value);
}

// Where the fields of table entry `index` sit in the file (docs/format.md).
struct EntryFields {
  std::size_t dtype, offset, size, checksum;
};
inline EntryFields entry_fields(const std::string& bytes, std::size_t index) {
  std::size_t at = read_at<std::uint64_t>(bytes, 32);  // table_offset
  for (std::size_t i = 0;; ++i) {
    at += 4 + read_at<std::uint32_t>(bytes, at);
    const std::size_t dtype = at;
    at += 8 + 8 * read_at<std::uint32_t>(bytes, at + 4);
    if (i == index) return {dtype, at, at + 8, at + 16};
    at += 24;
  }
}
inline std::size_t data_offset(const std::string& bytes) { return read_at<std::uint64_t>(bytes, 48); }

// Three tensors: "a.weight" f32 [4, 40] (640 bytes), "b.bias" f32 [5], "c.weight" bf16 [2, 3].
inline std::string write_small_file(const std::string& path) {
  std::vector<float> a(160), b(5);
  for (std::size_t i = 0; i < a.size(); ++i) a[i] = 0.25f * static_cast<float>(i) - 7.0f;
  for (std::size_t i = 0; i < b.size(); ++i) b[i] = -1.5f * static_cast<float>(i);
  const std::vector<std::uint16_t> c = {0x3f80, 0xbf80, 0x4000, 0x0000, 0x7f80, 0x3eaa};
  WeightsWriter writer;
  writer.set_metadata({{"model", {{"horizon", 16}}}, {"note", "small"}});
  writer.add("a.weight", DType::kF32, {4, 40}, a.data());
  writer.add("b.bias", DType::kF32, {5}, b.data());
  writer.add("c.weight", DType::kBF16, {2, 3}, c.data());
  writer.write(path);
  return path;
}

}  // namespace remapdp::io::test
