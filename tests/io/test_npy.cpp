// io/npy.hpp: C++ round trips, files numpy wrote, and refusals.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdint>
#include <string>
#include <vector>

#include "io_test_util.hpp"
#include "remapdp/io/npy.hpp"

namespace remapdp::io {
namespace {

using remapdp::test::read_bytes;
using remapdp::test::write_bytes;
using test::fixture;
using test::scratch;
using ::testing::HasSubstr;

TEST(Npy, RoundTripKeepsDtypeShapeAndValues) {
  const std::vector<float> f = {1.5f, -2.0f, 3.25f, 0.0f, 1e-30f, 7.0f};
  write_npy(scratch("f32.npy"), f.data(), {2, 3});
  const NpyArray a = read_npy(scratch("f32.npy"));
  EXPECT_EQ(a.descr, "<f4");
  EXPECT_EQ(a.shape, (std::vector<std::size_t>{2, 3}));
  EXPECT_EQ(a.to_vector<float>(), f);

  const std::vector<std::uint8_t> u = {0, 128, 255};
  write_npy(scratch("u8.npy"), u.data(), {3});
  EXPECT_EQ(read_npy(scratch("u8.npy")).to_vector<std::uint8_t>(), u);

  const std::vector<std::int64_t> i = {-(std::int64_t{1} << 50)};
  write_npy(scratch("scalar.npy"), i.data(), {});
  const NpyArray s = read_npy(scratch("scalar.npy"));
  EXPECT_TRUE(s.shape.empty());
  EXPECT_EQ(s.to_vector<std::int64_t>(), i);
}

TEST(Npy, ReadsWhatNumpyWrites) {
  const NpyArray f = read_npy(fixture("numpy_f32.npy"));
  EXPECT_EQ(f.shape, (std::vector<std::size_t>{2, 3, 4}));
  const std::vector<float> values = f.to_vector<float>();
  for (std::size_t k = 0; k < values.size(); ++k) EXPECT_EQ(values[k], 0.5f * static_cast<float>(k) - 3.0f);
  const NpyArray u = read_npy(fixture("numpy_u8.npy"));
  EXPECT_EQ(u.shape, (std::vector<std::size_t>{7, 8}));
  const std::vector<std::uint8_t> bytes = u.to_vector<std::uint8_t>();
  ASSERT_EQ(bytes.size(), 56u);
  EXPECT_EQ(bytes[55], 255);
  EXPECT_EQ(read_npy(fixture("numpy_i64.npy")).to_vector<std::int64_t>(),
            (std::vector<std::int64_t>{-(std::int64_t{1} << 40), 0, 7}));
}

TEST(Npy, TypedAccessRefusesAnotherDtype) {
  EXPECT_THAT([] { read_npy(fixture("numpy_u8.npy")).data<float>("u8"); },
              ::testing::ThrowsMessage<Error>(HasSubstr("u8: expected dtype <f4, file has |u1")));
}

TEST(Npy, RefusesFortranOrder) {
  EXPECT_THAT([] { read_npy(fixture("numpy_fortran.npy")); },
              ::testing::ThrowsMessage<Error>(HasSubstr("Fortran-order .npy arrays are not supported")));
}

TEST(Npy, RefusesBadMagicAndTruncatedData) {
  std::string bytes = read_bytes(fixture("numpy_f32.npy"));
  std::string truncated(bytes.begin(), bytes.end() - 4);
  write_bytes(scratch("truncated.npy"), truncated);
  EXPECT_THAT([] { read_npy(scratch("truncated.npy")); },
              ::testing::ThrowsMessage<Error>(HasSubstr(".npy data holds 92 bytes, shape needs 96")));
  bytes[1] = 'X';
  write_bytes(scratch("magic.npy"), bytes);
  EXPECT_THAT([] { read_npy(scratch("magic.npy")); }, ::testing::ThrowsMessage<Error>(HasSubstr("bad magic")));
}

}  // namespace
}  // namespace remapdp::io
