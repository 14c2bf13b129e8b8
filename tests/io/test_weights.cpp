// The .rmap reader and writer: round trips, typed views, and every refusal with its message.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "io_test_util.hpp"
#include "remapdp/io/crc32.hpp"
#include "remapdp/io/weights.hpp"

namespace remapdp::io {
namespace {

using remapdp::test::read_bytes;
using remapdp::test::write_bytes;
using test::read_at;
using test::scratch;
using test::write_at;
using test::write_small_file;
using ::testing::HasSubstr;

// Opening `bytes` (written to a scratch file) must throw an Error whose message contains `expected`.
void expect_open_refused(const std::string& name, const std::string& bytes, const std::string& expected) {
  const std::string path = scratch(name);
  write_bytes(path, bytes);
  try {
    Weights::open(path);
    FAIL() << "opened a bad file; expected: " << expected;
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr(expected));
    EXPECT_THAT(e.what(), HasSubstr(path));
  }
}

std::string small_file_bytes(const std::string& name) { return read_bytes(write_small_file(scratch(name))); }

TEST(Crc32, MatchesZlibOnTheStandardCheckString) {
  const std::string text = "123456789";
  EXPECT_EQ(crc32(text.data(), text.size()), 0xCBF43926u);
  EXPECT_EQ(crc32(text.data() + 4, 5, crc32(text.data(), 4)), 0xCBF43926u);
  EXPECT_EQ(crc32(text.data(), 0), 0u);
}

TEST(Weights, RoundTripKeepsNamesDtypesShapesValuesAndMetadata) {
  for (const Weights::Load load : {Weights::Load::kMap, Weights::Load::kRead}) {
    const Weights w = Weights::open(write_small_file(scratch("roundtrip")), load);
    EXPECT_EQ(w.mapped(), load == Weights::Load::kMap);
    ASSERT_EQ(w.tensors().size(), 3u);
    EXPECT_EQ(w.metadata()["note"], "small");
    EXPECT_EQ(w.model_config()["horizon"], 16);
    const TensorView& a = w.tensor("a.weight", {4, 40});
    EXPECT_EQ(a.dtype, DType::kF32);
    EXPECT_EQ(a.numel(), 160u);
    EXPECT_EQ(a.f32()[0], -7.0f);
    EXPECT_EQ(a.f32()[159], 0.25f * 159 - 7.0f);
    EXPECT_EQ(w.tensor("b.bias").f32()[4], -6.0f);
    const TensorView& c = w.tensor("c.weight");
    EXPECT_EQ(c.dtype, DType::kBF16);
    EXPECT_EQ(c.bf16()[4], 0x7f80);
    for (const TensorView& t : w.tensors()) {
      EXPECT_EQ(reinterpret_cast<std::uintptr_t>(t.data) % kRmapAlignment, 0u) << t.name;
    }
    EXPECT_NO_THROW(w.verify_checksums());
  }
}

TEST(Weights, ViewsStayValidInCopiesAfterTheOriginalIsGone) {
  std::vector<Weights> copies;
  {
    const Weights w = Weights::open(write_small_file(scratch("copies")));
    copies.push_back(w);
  }
  EXPECT_EQ(copies[0].tensor("b.bias").f32()[1], -1.5f);
}

TEST(Weights, ToF32WidensBf16AndF16Exactly) {
  const std::vector<std::uint16_t> bf16 = {0x3f80, 0xc040, 0x0001};
  const std::vector<std::uint16_t> f16 = {0x3c00, 0xc200, 0x0001, 0x7bff, 0xfc00};
  WeightsWriter writer;
  writer.add("bf", DType::kBF16, {3}, bf16.data());
  writer.add("h", DType::kF16, {5}, f16.data());
  const std::string path = scratch("widen");
  writer.write(path);
  const Weights w = Weights::open(path);
  EXPECT_EQ(w.tensor("bf").to_f32(), (std::vector<float>{1.0f, -3.0f, bf16_to_float(0x0001)}));
  const std::vector<float> h = w.tensor("h").to_f32();
  EXPECT_EQ(h[0], 1.0f);
  EXPECT_EQ(h[1], -3.0f);
  EXPECT_EQ(h[2], 5.960464477539063e-08f);  // smallest f16 subnormal, 2^-24
  EXPECT_EQ(h[3], 65504.0f);
  EXPECT_EQ(h[4], -std::numeric_limits<float>::infinity());
}

TEST(Weights, TypedAccessorsRefuseTheWrongDtypeNamingTheTensor) {
  const Weights w = Weights::open(write_small_file(scratch("typed")));
  EXPECT_THAT([&] { w.tensor("c.weight").f32(); },
              ::testing::ThrowsMessage<Error>(HasSubstr("tensor 'c.weight' is stored as bf16, expected f32")));
  EXPECT_THAT([&] { w.tensor("a.weight").bf16(); },
              ::testing::ThrowsMessage<Error>(HasSubstr("tensor 'a.weight' is stored as f32, expected bf16")));
}

TEST(Weights, LookupsNameTheMissingTensorAndTheShapeExpected) {
  const Weights w = Weights::open(write_small_file(scratch("lookup")));
  EXPECT_FALSE(w.contains("nope"));
  EXPECT_THAT([&] { w.tensor("nope"); }, ::testing::ThrowsMessage<Error>(HasSubstr("no tensor named 'nope'")));
  EXPECT_THAT([&] { w.tensor("a.weight", {40, 4}); },
              ::testing::ThrowsMessage<Error>(HasSubstr("tensor 'a.weight' has shape [4, 40], expected [40, 4]")));
}

TEST(WeightsWriter, StoresIdenticalTensorsOnce) {
  const std::vector<float> v(100, 3.0f);
  std::vector<float> other = v;
  other[99] = 4.0f;
  WeightsWriter writer;
  writer.add("x", DType::kF32, {100}, v.data());
  writer.add("y", DType::kF32, {10, 10}, v.data());
  writer.add("z", DType::kF32, {100}, other.data());
  const std::string path = scratch("dedup");
  writer.write(path);
  const Weights w = Weights::open(path);
  EXPECT_EQ(w.tensor("x").offset, w.tensor("y").offset);
  EXPECT_NE(w.tensor("x").offset, w.tensor("z").offset);
  EXPECT_EQ(w.stored_bytes(), 800u);
  EXPECT_EQ(w.tensor("y").f32()[55], 3.0f);
  EXPECT_NO_THROW(w.verify_checksums());
}

TEST(Weights, SameStorageComparesTwoPrefixesSuffixForSuffix) {
  const std::vector<float> v(64, 1.0f);
  std::vector<float> other = v;
  other[0] = 2.0f;
  WeightsWriter writer;
  for (const char* prefix : {"copy_a", "copy_b", "copy_bb"}) {
    writer.add(std::string(prefix) + ".weight", DType::kF32, {8, 8}, v.data());
    writer.add(std::string(prefix) + ".bias", DType::kF32, {64}, v.data());
  }
  writer.add("copy_bb.extra", DType::kF32, {64}, v.data());
  writer.add("changed.weight", DType::kF32, {8, 8}, v.data());
  writer.add("changed.bias", DType::kF32, {64}, other.data());
  writer.add("reshaped.weight", DType::kF32, {64}, v.data());
  writer.add("reshaped.bias", DType::kF32, {64}, v.data());
  const std::string path = scratch("same_storage");
  writer.write(path);
  const Weights w = Weights::open(path);
  EXPECT_TRUE(w.same_storage("copy_a", "copy_b"));
  EXPECT_FALSE(w.same_storage("copy_b", "copy_bb")) << "copy_bb has a tensor more";
  EXPECT_FALSE(w.same_storage("copy_a", "changed")) << "another bias";
  EXPECT_FALSE(w.same_storage("copy_a", "reshaped")) << "same bytes, another shape";
  EXPECT_FALSE(w.same_storage("absent", "missing")) << "no tensors are no network";
}

double sum_of(const TensorView& t) {
  double sum = 0;
  for (std::size_t i = 0; i < t.numel(); ++i) sum += t.f32()[i];
  return sum;
}

TEST(Weights, AReleasedTensorLeavesResidentMemoryAndReadsTheSame) {
  constexpr std::int64_t kCount = std::int64_t(8) << 20;  // 32 MiB
  std::vector<float> v(static_cast<std::size_t>(kCount));
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = float(i % 1000);
  WeightsWriter writer;
  writer.add("big", DType::kF32, {kCount}, v.data());
  const std::string path = scratch("release");
  writer.write(path);
  v = {};
  for (const Weights::Load load : {Weights::Load::kMap, Weights::Load::kRead}) {
    const Weights w = Weights::open(path, load);
    const TensorView& big = w.tensor("big");
    const double sum = sum_of(big);
    const long touched = remapdp::test::resident_file_kib();
    w.release(big);
    const long released = remapdp::test::resident_file_kib();
    EXPECT_EQ(sum_of(big), sum) << "the bytes read back after release (read-in bytes must be kept)";
    if (load == Weights::Load::kMap) {
      EXPECT_LT(released, touched - 24 * 1024) << "RssFile " << touched << " KiB before, " << released << " after";
    }
  }
}

TEST(WeightsOpen, RefusesAMissingFile) {
  EXPECT_THAT([] { Weights::open(scratch("does_not_exist")); },
              ::testing::ThrowsMessage<Error>(HasSubstr("cannot open .rmap file")));
}

TEST(WeightsOpen, RefusesAFileShorterThanTheHeader) {
  std::string bytes = small_file_bytes("tiny_src");
  bytes.resize(40);
  expect_open_refused("tiny", bytes, "truncated .rmap file: 40 bytes, the header alone needs 64");
}

TEST(WeightsOpen, RefusesATruncatedFile) {
  std::string bytes = small_file_bytes("truncated_src");
  const std::size_t full = bytes.size();
  bytes.resize(full - 10);
  expect_open_refused("truncated", bytes,
                      "truncated .rmap file: " + std::to_string(full - 10) + " bytes, the header promises " +
                          std::to_string(full));
}

TEST(WeightsOpen, RefusesTrailingBytes) {
  std::string bytes = small_file_bytes("trailing_src");
  bytes.resize(bytes.size() + 3, '\0');
  expect_open_refused("trailing", bytes, "3 bytes of unexpected data after the tensor data");
}

TEST(WeightsOpen, RefusesAWrongMagic) {
  std::string bytes = small_file_bytes("magic_src");
  bytes[1] = 'G';
  expect_open_refused("magic", bytes, "not a .rmap file (bad magic)");
}

TEST(WeightsOpen, RefusesAnotherVersion) {
  std::string bytes = small_file_bytes("version_src");
  write_at<std::uint32_t>(bytes, 8, 2);
  expect_open_refused("version", bytes, "unsupported .rmap version 2 (this reader reads version 1)");
}

TEST(WeightsOpen, RefusesMetadataThatIsNotJson) {
  std::string bytes = small_file_bytes("json_src");
  bytes[read_at<std::uint64_t>(bytes, 16)] = '[';
  expect_open_refused("json", bytes, "metadata block is not valid JSON");
}

TEST(WeightsOpen, RefusesATensorPastTheEndOfTheData) {
  std::string bytes = small_file_bytes("past_end_src");
  const auto c = test::entry_fields(bytes, 2);
  const std::uint64_t data_size = read_at<std::uint64_t>(bytes, 56);
  write_at<std::uint64_t>(bytes, c.offset, data_size);  // aligned, but its 12 bytes lie beyond the end
  expect_open_refused("past_end", bytes, "tensor 'c.weight' (data bytes " + std::to_string(data_size) + "..");
  expect_open_refused("past_end", bytes, "runs past the end of the data region");
}

TEST(WeightsOpen, RefusesOverlappingTensors) {
  std::string bytes = small_file_bytes("overlap_src");
  const auto b = test::entry_fields(bytes, 1);
  write_at<std::uint64_t>(bytes, b.offset, 64);  // inside a.weight's 640 bytes
  expect_open_refused("overlap", bytes,
                      "tensors 'a.weight' (data bytes 0..640) and 'b.bias' (64..84) overlap; only identical tensors "
                      "may share bytes");
}

TEST(WeightsOpen, RefusesAMisalignedTensor) {
  std::string bytes = small_file_bytes("misaligned_src");
  const auto b = test::entry_fields(bytes, 1);
  write_at<std::uint64_t>(bytes, b.offset, read_at<std::uint64_t>(bytes, b.offset) + 4);
  expect_open_refused("misaligned", bytes, "tensor 'b.bias' at data offset 644 is not 64-byte aligned");
}

TEST(WeightsOpen, RefusesALengthThatDisagreesWithDtypeAndShape) {
  std::string bytes = small_file_bytes("length_src");
  const auto c = test::entry_fields(bytes, 2);
  write_at<std::uint32_t>(bytes, c.dtype, static_cast<std::uint32_t>(DType::kF32));
  expect_open_refused("length", bytes, "tensor 'c.weight' holds 12 bytes, but dtype f32 and shape [2, 3] need 24");
}

TEST(WeightsOpen, RefusesAnUnknownDtype) {
  std::string bytes = small_file_bytes("dtype_src");
  write_at<std::uint32_t>(bytes, test::entry_fields(bytes, 0).dtype, 9);
  expect_open_refused("dtype", bytes, "tensor 'a.weight' has unknown dtype code 9");
}

TEST(WeightsOpen, RefusesATableEntryCutOffByTheTableEnd) {
  std::string bytes = small_file_bytes("cutoff_src");
  write_at<std::uint32_t>(bytes, 12, 4);  // tensor_count one more than the table holds
  expect_open_refused("cutoff", bytes, "tensor table ends inside an entry");
}

// Random byte flips in the header, metadata and table: each file is refused with an Error, or opens
// into views that all lie inside the file.
TEST(WeightsOpen, CorruptedHeadersAndTablesAreRefusedOrStayInBounds) {
  const std::string original = small_file_bytes("mutate_src");
  const std::size_t structure = test::data_offset(original);
  const std::string path = scratch("mutate");
  std::uint64_t state = 12345;
  const auto next = [&] { return state = state * 6364136223846793005ull + 1442695040888963407ull; };
  int refused = 0;
  for (int trial = 0; trial < 300; ++trial) {
    std::string bytes = original;
    for (int k = 0, flips = 1 + static_cast<int>(next() >> 62); k < flips; ++k) {
      bytes[(next() >> 33) % structure] ^= static_cast<char>(1 + (next() >> 56) % 255);
    }
    write_bytes(path, bytes);
    try {
      const Weights w = Weights::open(path);
      const std::uint64_t data_begin = test::data_offset(bytes);
      for (const TensorView& t : w.tensors()) {
        ASSERT_LE(data_begin + t.offset + t.bytes, bytes.size()) << "trial " << trial << ", " << t.name;
        ASSERT_EQ(t.data - w.tensors().front().data,
                  static_cast<std::ptrdiff_t>(t.offset) - static_cast<std::ptrdiff_t>(w.tensors().front().offset));
      }
    } catch (const Error&) {
      ++refused;
    }
  }
  EXPECT_GT(refused, 200) << "most flips in the structure must be caught";
}

TEST(WeightsVerify, NamesTheTensorWhoseChecksumFails) {
  std::string bytes = small_file_bytes("checksum_src");
  const auto b = test::entry_fields(bytes, 1);
  bytes[test::data_offset(bytes) + read_at<std::uint64_t>(bytes, b.offset) + 2] ^= 0x10;
  const std::string path = scratch("checksum");
  write_bytes(path, bytes);
  const Weights w = Weights::open(path);  // checksums are not read at open
  EXPECT_THAT([&] { w.verify_checksums(); },
              ::testing::ThrowsMessage<Error>(HasSubstr("tensor 'b.bias' fails its checksum")));
}

}  // namespace
}  // namespace remapdp::io
