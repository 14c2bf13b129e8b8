// Shared by the tests that run the `remapdp` tool: a fresh folder per test, and the CLI's one-line refusals.
#pragma once

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fcntl.h>
#include <unistd.h>

#include <array>
#include <cstdlib>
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

// Runs the tool with stderr a terminal (a pseudo-terminal read here) and stdout discarded; keeps
// what reached the terminal, its line ends as "\n".
inline CliResult run_cli_with_terminal_stderr(const std::string& arguments) {
  const int terminal = posix_openpt(O_RDWR | O_NOCTTY);
  if (terminal < 0 || grantpt(terminal) != 0 || unlockpt(terminal) != 0) throw Error("cannot open a pseudo-terminal");
  const std::string device = ptsname(terminal);
  // Held open so that what the tool wrote stays readable after it exits.
  const int device_held = open(device.c_str(), O_RDWR | O_NOCTTY);
  CliResult result = detail::run_cli_redirected(arguments, " 2>" + device + " >/dev/null");
  fcntl(terminal, F_SETFL, O_NONBLOCK);
  std::array<char, 4096> buffer;
  for (ssize_t n; (n = read(terminal, buffer.data(), buffer.size())) > 0;) {
    for (ssize_t i = 0; i < n; ++i) {
      if (buffer[std::size_t(i)] != '\r') result.output += buffer[std::size_t(i)];
    }
  }
  close(device_held);
  close(terminal);
  return result;
}

}  // namespace remapdp::test
