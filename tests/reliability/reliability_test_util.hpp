// Shared by the reliability tests: a scratch folder per test, and the small policy goldens
// (tests/policy/make_policy_goldens.py) as files to corrupt, the recorded noise among them.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "../support/test_support.hpp"

namespace remapdp::test {

inline std::string small_golden(const std::string& name) { return test_data("policy/small/" + name); }

// The small policy's recorded noise (draws, horizon, action_dim) with draw 2's value at horizon step 5,
// action dimension 3 set to `bad`, written as DIR/noise.npy; returns its path.
inline std::string small_noise_with(float bad, const std::string& dir) {
  const io::NpyArray draws = io::read_npy(small_golden("noise.npy"));
  std::vector<float> values = draws.to_vector<float>();
  values[(2 * draws.shape[1] + 5) * draws.shape[2] + 3] = bad;
  const std::string path = dir + "/noise.npy";
  io::write_npy(path, values.data(), draws.shape);
  return path;
}
// What RecordedNoise says of that file, `shown` being how the bad value prints.
inline std::string small_noise_refusal(const std::string& path, const std::string& shown) {
  return path + ": draw 2 holds " + shown + " at horizon step 5, action dimension 3";
}

// A fresh, empty folder named for the running test.
inline std::string scratch_dir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::string dir = test_data(std::string("reliability/") + info->test_suite_name() + "_" + info->name());
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace remapdp::test
