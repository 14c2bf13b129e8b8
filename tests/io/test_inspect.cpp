// `remapdp inspect --model MODEL.rmap [--verify] [--json]`: what it prints, and its refusal of a corrupt file.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <string>

#include <nlohmann/json.hpp>

#include "io_test_util.hpp"

namespace remapdp::io {
namespace {

using remapdp::test::CliResult;
using remapdp::test::run_cli_interleaved;
using test::fixture;
using ::testing::ContainsRegex;
using ::testing::HasSubstr;

TEST(Inspect, PrintsTheConfigurationAndATableOfTensors) {
  const CliResult run = run_cli_interleaved("inspect --model '" + fixture("small_bf16.rmap") + "'");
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
  const CliResult run = run_cli_interleaved("inspect --verify --model '" + fixture("small_f32.rmap") + "'");
  ASSERT_EQ(run.status, 0) << run.output;
  EXPECT_THAT(run.output, HasSubstr("checksums: all 375 tensors verified"));
}

TEST(Inspect, JsonHoldsTheConfigurationTheTableAndTheChecks) {
  const CliResult run = remapdp::test::run_cli("inspect --verify --json --model '" + fixture("small_bf16.rmap") + "'",
                                               /*keep_stderr=*/false);
  ASSERT_EQ(run.status, 0) << run.output;
  const nlohmann::json report = nlohmann::json::parse(run.output);  // nothing but the object
  EXPECT_EQ(report.at("metadata").at("model").at("horizon"), 16);
  const nlohmann::json& tensors = report.at("tensors");
  EXPECT_EQ(tensors.at("count"), 375);
  ASSERT_EQ(tensors.at("table").size(), 375u);
  const auto final_conv =
      std::find_if(tensors.at("table").begin(), tensors.at("table").end(),
                   [](const nlohmann::json& t) { return t.at("name") == "model.final_conv.1.weight"; });
  ASSERT_NE(final_conv, tensors.at("table").end());
  EXPECT_EQ(*final_conv, nlohmann::json({{"name", "model.final_conv.1.weight"}, {"dtype", "bf16"},
                                         {"shape", {14, 16, 1}}, {"bytes", 448}}));
  EXPECT_GT(tensors.at("parameters").get<std::size_t>(), 0u);
  EXPECT_EQ(report.at("model_check"), "passed");
  EXPECT_EQ(report.at("checksums"), "verified");
}

TEST(Inspect, VerifyFailsOnACorruptFileNamingTheTensor) {
  std::string bytes = remapdp::test::read_bytes(fixture("small_f32.rmap"));
  const auto first = test::entry_fields(bytes, 0);
  bytes[test::data_offset(bytes) + test::read_at<std::uint64_t>(bytes, first.offset)] ^= 0x01;
  const std::string path = test::scratch("corrupt.rmap");
  remapdp::test::write_bytes(path, bytes);
  const CliResult run = run_cli_interleaved("inspect --verify --model '" + path + "'");
  EXPECT_EQ(run.status, 1) << run.output;
  EXPECT_THAT(run.output, ContainsRegex("remapdp: error: .*corrupt.rmap: tensor '[^']+' fails its checksum"));
}

}  // namespace
}  // namespace remapdp::io
