// `remapdp demo`, the main job, on the small published model: every stage runs, every picture is
// written, and its actions are the published code's on the frames the demo films
// (tools/published/make_published_goldens.py ran that control loop with the same noise).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "../support/cli_test.hpp"
#include "../support/test_support.hpp"
#include "remapdp/io/npy.hpp"

namespace remapdp {
namespace {

using ::testing::HasSubstr;

// The demo's frames have depth ties, which the published code orders differently (the small model's
// bound in test_published_parity.cpp).
constexpr float kDemoActionTolerance = 0.2f;

std::string published_golden(const std::string& name) {
  return test::source_path("tests/data/published/small/" + name);
}

TEST(DemoCli, RunsEveryStageAndGivesThePublishedActions) {
  const std::string out = test::test_data("policy_demo");
  std::filesystem::remove_all(out);
  const auto result = test::run_cli("demo --published-size --model " + test::test_data("published/small/model.rmap") +
                                        " --control-steps 2 --threads 2 --noise " + published_golden("demo_noise.npy") +
                                        " --out " + out,
                                    /*keep_stderr=*/false);
  ASSERT_EQ(result.status, 0) << result.output;
  EXPECT_THAT(result.output, HasSubstr("reproject"));
  EXPECT_EQ(test::line_count(result.output), 5) << result.output;  // load, header, 2 steps, summary
  for (const std::string view : {"xy", "xz", "yz"}) {
    const cv::Mat picture = cv::imread(out + "/" + view + ".png");
    EXPECT_EQ(picture.cols, 28) << view;  // the small model's rig
    EXPECT_GT(cv::countNonZero(cv::imread(out + "/" + view + "_pointmap.png", cv::IMREAD_GRAYSCALE)), 0) << view;
  }
  EXPECT_FALSE(cv::imread(out + "/trajectory.png").empty());
  const io::NpyArray actions = io::read_npy(out + "/actions.npy");
  const io::NpyArray published = io::read_npy(published_golden("demo_action.npy"));
  ASSERT_EQ(actions.shape, published.shape);
  const std::vector<float> ours = actions.to_vector<float>("actions.npy");
  const std::vector<float> theirs = published.to_vector<float>("demo_action.npy");
  EXPECT_LE(test::max_abs_difference(ours.data(), theirs.data(), ours.size()), kDemoActionTolerance);
}

TEST(DemoCli, ShowsEachControlStepOnATerminal) {
  const auto result = test::run_cli_with_terminal_stderr(
      "demo --published-size --model " + test::test_data("published/small/model.rmap") +
      " --control-steps 2 --sampler ddim --steps 2 --threads 2 --out " + test::test_data("policy_demo_progress"));
  ASSERT_EQ(result.status, 0) << result.output;
  EXPECT_THAT(result.output, HasSubstr("demo: loading "));
  EXPECT_THAT(result.output, HasSubstr("demo: control step 1 of 2: render, reproject, encode, sample (DDIM 2 steps)"));
  EXPECT_THAT(result.output, HasSubstr("demo: control step 2 of 2"));
}

TEST(DemoCli, ZeroControlStepsIsRefused) {
  const auto result = test::run_cli("demo --published-size --model " + test::test_data("published/small/model.rmap") +
                                    " --control-steps 0 --out " + test::test_data("policy_demo_zero"));
  EXPECT_NE(result.status, 0);
  EXPECT_THAT(result.output, HasSubstr("--control-steps must be at least 1"));
}

}  // namespace
}  // namespace remapdp
