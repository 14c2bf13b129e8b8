// io/zarr_writer.hpp: arrays written row batch by row batch read back exactly through io/zarr.hpp,
// stored as zarr-python stores uncompressed arrays; and the arrays check_zarr_writer.py reads.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "io_test_util.hpp"
#include "remapdp/io/zarr.hpp"
#include "remapdp/io/zarr_writer.hpp"

namespace remapdp::io {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

// A fresh directory for array `name` of this test binary.
std::string fresh_array_dir(const std::string& name) {
  const std::string dir = test::scratch("zarr_writer_" + name);
  std::filesystem::remove_all(dir);
  return dir;
}

// 0, 1, 2, ... as T, times `scale`, plus `offset`.
template <typename T>
std::vector<T> ramp(std::size_t count, double scale = 1, double offset = 0) {
  std::vector<T> values(count);
  for (std::size_t i = 0; i < count; ++i) values[i] = T(offset + scale * double(i));
  return values;
}

// Writes `values` as rows of `row_shape`, `chunk_rows` a chunk, appended in batches of `batch` rows.
template <typename T>
void write_array(const std::string& dir, const std::vector<T>& values, const std::vector<std::size_t>& row_shape,
                 std::size_t chunk_rows, std::size_t batch) {
  ZarrArrayWriter<T> writer(dir, row_shape, chunk_rows);
  const std::size_t rows = values.size() / writer.row_size();
  for (std::size_t r = 0; r < rows; r += batch) {
    writer.append(values.data() + r * writer.row_size(), std::min(batch, rows - r));
  }
  writer.close();
}

template <typename T>
void expect_round_trip(const std::string& name, const std::vector<std::size_t>& row_shape, std::size_t rows,
                       std::size_t chunk_rows, double scale, double offset) {
  std::size_t row_size = 1;
  for (std::size_t extent : row_shape) row_size *= extent;
  const std::vector<T> values = ramp<T>(rows * row_size, scale, offset);
  const std::string dir = fresh_array_dir(name);
  write_array(dir, values, row_shape, chunk_rows, 2);
  const ZarrArray array = ZarrArray::open(dir);
  std::vector<std::size_t> shape{rows}, chunks{chunk_rows};
  shape.insert(shape.end(), row_shape.begin(), row_shape.end());
  chunks.insert(chunks.end(), row_shape.begin(), row_shape.end());
  EXPECT_EQ(array.dtype(), npy_descr<T>());
  EXPECT_EQ(array.shape(), shape);
  EXPECT_EQ(array.chunks(), chunks);
  EXPECT_EQ(array.read_rows<T>(0, rows), values) << name;
}

TEST(ZarrWriter, EveryDtypeRoundTripsThroughTheReaderWithAPartialLastChunk) {
  expect_round_trip<float>("f4", {2, 3}, 7, 3, 0.25, -1);
  expect_round_trip<double>("f8", {5}, 4, 4, 1e-3, 0.5);
  expect_round_trip<std::uint8_t>("u1", {4, 4, 3}, 5, 2, 1, 0);
  expect_round_trip<std::int32_t>("i4", {3}, 9, 4, -7, 3);
  expect_round_trip<std::int64_t>("i8", {}, 11, 5, 3, double(std::int64_t{1} << 40));
}

TEST(ZarrWriter, ChunksAreStoredWholeWithTheLastZeroPadded) {
  const std::string dir = fresh_array_dir("padded");
  write_array(dir, ramp<float>(5 * 3, 1, 1), {3}, 2, 5);
  for (const char* chunk : {"0.0", "1.0", "2.0"}) {
    EXPECT_EQ(std::filesystem::file_size(dir + "/" + chunk), 2u * 3 * 4) << chunk;
  }
  EXPECT_FALSE(std::filesystem::exists(dir + "/3.0"));
  const std::string last = remapdp::test::read_bytes(dir + "/2.0");
  std::vector<float> stored(6);
  std::memcpy(stored.data(), last.data(), last.size());
  EXPECT_EQ(stored, (std::vector<float>{13, 14, 15, 0, 0, 0}));
}

TEST(ZarrWriter, ZarrayHoldsWhatZarrPythonWritesForAnUncompressedArray) {
  const std::string dir = fresh_array_dir("metadata");
  write_array(dir, ramp<std::uint8_t>(12), {2, 3}, 4, 1);
  const nlohmann::json meta = nlohmann::json::parse(std::ifstream(dir + "/.zarray"));
  const nlohmann::json expected = {{"chunks", {4, 2, 3}}, {"compressor", nullptr}, {"dimension_separator", "."},
                                   {"dtype", "|u1"},      {"fill_value", 0},        {"filters", nullptr},
                                   {"order", "C"},        {"shape", {2, 2, 3}},     {"zarr_format", 2}};
  EXPECT_EQ(meta, expected);
}

TEST(ZarrWriter, GroupHasAZgroupTheReaderAccepts) {
  const std::string dir = fresh_array_dir("group");
  write_zarr_group(dir + "/inner");
  EXPECT_NO_THROW(require_zarr_group(dir + "/inner"));
}

TEST(ZarrWriter, MisuseIsRefusedNamingTheArray) {
  const std::string dir = fresh_array_dir("misuse");
  EXPECT_THAT([&] { ZarrArrayWriter<float>(dir, {2}, 0); },
              ThrowsMessage<Error>(HasSubstr("misuse: chunk_rows must be positive")));
  EXPECT_THAT([&] { ZarrArrayWriter<float>(dir, {2, 0}, 4); },
              ThrowsMessage<Error>(HasSubstr("row shape (2, 0) has an empty axis")));
  ZarrArrayWriter<float> writer(dir, {2}, 4);
  EXPECT_THAT([&] { writer.append(std::vector<float>{1, 2, 3}); },
              ThrowsMessage<Error>(HasSubstr("3 values are not whole rows of 2")));
  writer.close();
  EXPECT_THAT([&] { writer.append(std::vector<float>{1, 2}); }, ThrowsMessage<Error>(HasSubstr("append after close")));
  EXPECT_THAT([&] { writer.close(); }, ThrowsMessage<Error>(HasSubstr("closed twice")));
}

// The group check_zarr_writer.py opens with zarr-python and compares with the same ramps.
TEST(ZarrWriter, WritesTheGroupZarrPythonChecks) {
  const std::string root = remapdp::test::test_data("io/zarr_writer/written.zarr");
  std::filesystem::remove_all(root);
  write_zarr_group(root);
  write_array(root + "/f4", ramp<float>(5 * 4 * 3, 0.5, -3), {4, 3}, 2, 3);
  write_array(root + "/u1", ramp<std::uint8_t>(10), {}, 4, 10);
  write_array(root + "/i8", ramp<std::int64_t>(3 * 2, 1, double(std::int64_t{1} << 40)), {2}, 2, 1);
  EXPECT_TRUE(std::filesystem::exists(root + "/i8/1.0"));
}

}  // namespace
}  // namespace remapdp::io
