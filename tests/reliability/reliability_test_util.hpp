// Shared by the reliability tests: a scratch folder per test, and the small policy goldens
// (tests/policy/make_policy_goldens.py) as files to corrupt.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "../support/test_support.hpp"

namespace remapdp::test {

inline std::string small_golden(const std::string& name) { return test_data("policy/small/" + name); }

// A fresh, empty folder named for the running test.
inline std::string scratch_dir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::string dir = test_data(std::string("reliability/") + info->test_suite_name() + "_" + info->name());
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace remapdp::test
