// `remapdp demo`, the main job, on the small golden model: every stage runs and every picture is written.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "../support/test_support.hpp"
#include "remapdp/io/npy.hpp"

namespace remapdp {
namespace {

using ::testing::HasSubstr;

TEST(DemoCli, RunsEveryStageAndWritesViewsAndTrajectory) {
  const std::string out = test::test_data("policy_demo");
  std::filesystem::remove_all(out);
  const auto result = test::run_cli("demo --model " + test::test_data("policy/small/model.rmap") +
                                        " --steps 2 --threads 2 --out " + out,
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
  EXPECT_EQ(actions.shape, (std::vector<std::size_t>{8, 14}));
}

TEST(DemoCli, ZeroStepsIsRefused) {
  const auto result = test::run_cli("demo --model " + test::test_data("policy/small/model.rmap") + " --steps 0 --out " +
                                    test::test_data("policy_demo_zero"));
  EXPECT_NE(result.status, 0);
  EXPECT_THAT(result.output, HasSubstr("--steps must be at least 1"));
}

}  // namespace
}  // namespace remapdp
