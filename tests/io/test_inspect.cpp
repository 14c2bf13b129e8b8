// `remapdp inspect MODEL.rmap [--verify]`: what it prints, and its refusal of a corrupt file.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>

#include "io_test_util.hpp"

namespace remapdp::io {
namespace {

using remapdp::test::CliResult;
using remapdp::test::run_cli_interleaved;
using test::fixture;
using ::testing::ContainsRegex;
using ::testing::HasSubstr;

TEST(Inspect, PrintsTheConfigurationAndATableOfTensors) {
  const CliResult run = run_cli_interleaved("inspect '" + fixture("small_bf16.rmap") + "'");
  ASSERT_EQ(run.status, 0) << run.output;
  EXPECT_THAT(run.output, HasSubstr("\"horizon\": 16"));
  EXPECT_THAT(run.output, HasSubstr("\"channel_order\": \"bgr\""));
  EXPECT_THAT(run.output, ContainsRegex("name +dtype +shape +bytes"));
  EXPECT_THAT(run.output, ContainsRegex("model\\.final_conv\\.1\\.weight +bf16 +\\[14, 16, 1\\] +448\n"));
  EXPECT_THAT(run.output, ContainsRegex("model\\.final_conv\\.1\\.bias +f32 +\\[14\\] +56\n"));
  EXPECT_THAT(run.output, HasSubstr("375 tensors"));
  EXPECT_THAT(run.output, HasSubstr("model check: every tensor the configuration implies is present"));
  EXPECT_THAT(run.output, Not(HasSubstr("checksums")));
}

TEST(Inspect, VerifyChecksEveryChecksum) {
  const CliResult run = run_cli_interleaved("inspect --verify '" + fixture("small_f32.rmap") + "'");
  ASSERT_EQ(run.status, 0) << run.output;
  EXPECT_THAT(run.output, HasSubstr("checksums: all 375 tensors verified"));
}

TEST(Inspect, VerifyFailsOnACorruptFileNamingTheTensor) {
  std::string bytes = remapdp::test::read_bytes(fixture("small_f32.rmap"));
  const auto first = test::entry_fields(bytes, 0);
  bytes[test::data_offset(bytes) + test::read_at<std::uint64_t>(bytes, first.offset)] ^= 0x01;
  const std::string path = test::scratch("corrupt.rmap");
  remapdp::test::write_bytes(path, bytes);
  const CliResult run = run_cli_interleaved("inspect --verify '" + path + "'");
  EXPECT_EQ(run.status, 1) << run.output;
  EXPECT_THAT(run.output, ContainsRegex("remapdp: error: .*corrupt.rmap: tensor '[^']+' fails its checksum"));
}

}  // namespace
}  // namespace remapdp::io
