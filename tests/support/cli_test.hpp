// Shared by the tests that run the `remapdp` tool: a fresh folder per test, and the CLI's one-line refusals.
#pragma once

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "test_support.hpp"

namespace remapdp::test {

// An empty test-data folder named `prefix` + the running test's name.
inline std::string fresh_dir_for_this_test(const std::string& prefix) {
  const std::string dir = test_data(prefix + ::testing::UnitTest::GetInstance()->current_test_info()->name());
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

// The CLI refused: a non-zero status and one line that says `message`.
inline void expect_one_line_error(const CliResult& result, const std::string& message) {
  EXPECT_NE(result.status, 0);
  EXPECT_EQ(line_count(result.output), 1) << result.output;
  EXPECT_THAT(result.output, ::testing::HasSubstr(message));
}

}  // namespace remapdp::test
