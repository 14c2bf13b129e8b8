// io/zarr.hpp: arrays zarr-python wrote, read back exactly as numpy holds them, and refusals.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "io_test_util.hpp"
#include "remapdp/io/npy.hpp"
#include "remapdp/io/zarr.hpp"

namespace remapdp::io {
namespace {

using remapdp::test::read_bytes;
using remapdp::test::write_bytes;
using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

std::string zarr_fixture(const std::string& name) { return test::fixture("zarr/group.zarr/" + name); }

// A copy of fixture array `name` in the test's scratch space, to break.
std::string scratch_copy(const std::string& name) {
  const std::string copy = test::scratch("zarr_" + name);
  std::filesystem::remove_all(copy);
  std::filesystem::copy(zarr_fixture(name), copy, std::filesystem::copy_options::recursive);
  return copy;
}

template <typename T>
void expect_reads_as_numpy(const std::string& name) {
  const ZarrArray array = ZarrArray::open(zarr_fixture(name));
  const NpyArray expected = read_npy(test::fixture("zarr/" + name + ".npy"));
  EXPECT_EQ(array.dtype(), expected.descr);
  EXPECT_EQ(array.shape(), expected.shape);
  EXPECT_EQ(array.read_rows<T>(0, array.rows()), expected.to_vector<T>()) << name;
}

TEST(Zarr, BloscFloat32WithEdgeChunksOnEveryAxisReadsExactly) {
  expect_reads_as_numpy<float>("blosc_f4");
  EXPECT_EQ(ZarrArray::open(zarr_fixture("blosc_f4")).chunks(), (std::vector<std::size_t>{3, 20, 16}));
}

TEST(Zarr, UncompressedUint8ReadsExactly) { expect_reads_as_numpy<std::uint8_t>("raw_u1"); }

TEST(Zarr, ZstdBitshuffledFloat64ReadsExactly) { expect_reads_as_numpy<double>("zstd_f8"); }

TEST(Zarr, BloscInt64ReadsExactly) { expect_reads_as_numpy<std::int64_t>("blosc_i8"); }

TEST(Zarr, SlashSeparatedInt32ReadsExactly) { expect_reads_as_numpy<std::int32_t>("slash_i4"); }

TEST(Zarr, MissingChunkReadsAsFillValue) {
  ASSERT_FALSE(std::filesystem::exists(zarr_fixture("missing_chunk_f4/1.0")));
  expect_reads_as_numpy<float>("missing_chunk_f4");
  const std::vector<float> rows = ZarrArray::open(zarr_fixture("missing_chunk_f4")).read_rows<float>(2, 4);
  EXPECT_EQ(rows, std::vector<float>(8, 7.5f));
}

TEST(Zarr, RowRangeAcrossChunksIsThoseRowsOfTheArray) {
  const ZarrArray array = ZarrArray::open(zarr_fixture("blosc_f4"));
  const std::vector<float> all = read_npy(test::fixture("zarr/blosc_f4.npy")).to_vector<float>();
  const std::size_t row = array.row_size();
  ASSERT_EQ(row, 1500u);
  EXPECT_EQ(array.read_rows<float>(2, 5), std::vector<float>(all.begin() + 2 * row, all.begin() + 5 * row));
  EXPECT_EQ(array.read_rows<float>(6, 7), std::vector<float>(all.begin() + 6 * row, all.end()));
  EXPECT_TRUE(array.read_rows<float>(4, 4).empty());
}

TEST(Zarr, RowIsNumpysArrayAtThatRow) {
  const NpyArray row = ZarrArray::open(zarr_fixture("raw_u1")).read_row(9);
  const std::vector<std::uint8_t> all = read_npy(test::fixture("zarr/raw_u1.npy")).to_vector<std::uint8_t>();
  EXPECT_EQ(row.descr, "|u1");
  EXPECT_EQ(row.shape, (std::vector<std::size_t>{4}));
  EXPECT_EQ(row.to_vector<std::uint8_t>(), std::vector<std::uint8_t>(all.end() - 4, all.end()));
}

TEST(Zarr, GroupWithZgroupIsAccepted) {
  EXPECT_NO_THROW(require_zarr_group(test::fixture("zarr/group.zarr")));
  EXPECT_THAT([] { require_zarr_group(zarr_fixture("raw_u1")); }, ThrowsMessage<Error>(HasSubstr("raw_u1/.zgroup")));
}

TEST(Zarr, ReadAsAnotherTypeIsRefused) {
  const ZarrArray array = ZarrArray::open(zarr_fixture("raw_u1"));
  EXPECT_THAT([&] { array.read_rows<float>(0, 1); }, ThrowsMessage<Error>(HasSubstr("holds |u1, read as <f4")));
}

TEST(Zarr, RowsPastTheEndAreRefused) {
  const ZarrArray array = ZarrArray::open(zarr_fixture("raw_u1"));
  EXPECT_THAT([&] { array.read_rows<std::uint8_t>(8, 11); },
              ThrowsMessage<Error>(HasSubstr("rows [8, 11) are outside its 10 rows")));
}

TEST(Zarr, MissingZarrayIsNamed) {
  EXPECT_THAT([] { ZarrArray::open(test::fixture("zarr/group.zarr/absent")); },
              ThrowsMessage<Error>(HasSubstr("absent/.zarray: missing")));
}

TEST(Zarr, TruncatedUncompressedChunkIsNamed) {
  const std::string copy = scratch_copy("raw_u1");
  const std::string chunk = copy + "/1.0";
  write_bytes(chunk, read_bytes(chunk).substr(0, 5));
  const ZarrArray array = ZarrArray::open(copy);
  EXPECT_THAT([&] { array.read_rows<std::uint8_t>(0, 10); },
              ThrowsMessage<Error>(HasSubstr("1.0: chunk holds 5 bytes, a chunk of shape (4, 3) |u1 needs 12")));
}

TEST(Zarr, TruncatedBloscChunkIsNamed) {
  const std::string copy = scratch_copy("blosc_f4");
  const std::string chunk = copy + "/0.0.0";
  const std::string bytes = read_bytes(chunk);
  write_bytes(chunk, bytes.substr(0, bytes.size() - 3));
  EXPECT_THAT([&] { ZarrArray::open(copy).read_rows<float>(0, 1); },
              ThrowsMessage<Error>(HasSubstr("0.0.0: blosc header says " + std::to_string(bytes.size()))));
}

TEST(Zarr, CorruptBloscDataIsNamed) {
  const std::string copy = scratch_copy("zstd_f8");
  const std::string chunk = copy + "/0.0";
  std::string bytes = read_bytes(chunk);
  ASSERT_GT(bytes.size(), 64u);
  for (std::size_t i = 16; i < bytes.size(); ++i) bytes[i] = static_cast<char>(0xA5);  // keeps the 16-byte header
  write_bytes(chunk, bytes);
  EXPECT_THAT([&] { ZarrArray::open(copy).read_rows<double>(0, 2); },
              ThrowsMessage<Error>(HasSubstr("0.0: corrupt blosc data")));
}

TEST(Zarr, FilterIsRefused) {
  EXPECT_THAT([] { ZarrArray::open(zarr_fixture("delta_filter")); },
              ThrowsMessage<Error>(HasSubstr("delta_filter/.zarray: unsupported filters")));
}

TEST(Zarr, UnsupportedDtypeIsRefused) {
  EXPECT_THAT([] { ZarrArray::open(zarr_fixture("u2")); },
              ThrowsMessage<Error>(HasSubstr("u2/.zarray: unsupported dtype '<u2'")));
}

TEST(Zarr, FortranOrderIsRefused) {
  EXPECT_THAT([] { ZarrArray::open(zarr_fixture("fortran_f4")); },
              ThrowsMessage<Error>(HasSubstr("fortran_f4/.zarray: unsupported order 'F' (expected C)")));
}

}  // namespace
}  // namespace remapdp::io
