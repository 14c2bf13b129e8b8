// `remapdp inspect MODEL.rmap [--verify]`: what it prints, and its refusal of a corrupt file.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <cstdio>
#include <string>

#include "io_test_util.hpp"

namespace remapdp::io {
namespace {

using test::fixture;
using ::testing::ContainsRegex;
using ::testing::HasSubstr;

struct CliRun {
  int status;
  std::string output;  // stdout and stderr
};

CliRun run_cli(const std::string& arguments) {
  const std::string command = "'" + test::env("REMAPDP_CLI") + "' " + arguments + " 2>&1";
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) throw Error("cannot run " + command);
  CliRun run{0, ""};
  char buffer[4096];
  std::size_t n;
  while ((n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0) run.output.append(buffer, n);
  const int status = pclose(pipe);
  run.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return run;
}

TEST(Inspect, PrintsTheConfigurationAndATableOfTensors) {
  const CliRun run = run_cli("inspect '" + fixture("small_bf16.rmap") + "'");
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
  const CliRun run = run_cli("inspect --verify '" + fixture("small_f32.rmap") + "'");
  ASSERT_EQ(run.status, 0) << run.output;
  EXPECT_THAT(run.output, HasSubstr("checksums: all 375 tensors verified"));
}

TEST(Inspect, VerifyFailsOnACorruptFileNamingTheTensor) {
  std::vector<char> bytes = test::read_bytes(fixture("small_f32.rmap"));
  const auto first = test::entry_fields(bytes, 0);
  bytes[test::data_offset(bytes) + test::read_at<std::uint64_t>(bytes, first.offset)] ^= 0x01;
  const std::string path = test::scratch("corrupt.rmap");
  test::write_bytes(path, bytes);
  const CliRun run = run_cli("inspect --verify '" + path + "'");
  EXPECT_EQ(run.status, 1) << run.output;
  EXPECT_THAT(run.output, ContainsRegex("remapdp: error: .*corrupt.rmap: tensor '[^']+' fails its checksum"));
}

}  // namespace
}  // namespace remapdp::io
