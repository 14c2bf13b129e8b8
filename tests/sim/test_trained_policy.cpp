// The bundled trained tabletop policy (examples/data/sim/tabletop_policy.rmap). On an episode
// training never saw, with the same history and noise, it gives the actions of the published
// predict_action (tools/published/make_tabletop_goldens.py ran it on the same checkpoint). In
// closed loop, `remapdp demo` runs it in the fast mode, reports the success rate and films every
// episode.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <regex>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "../support/cli_test.hpp"
#include "../support/test_support.hpp"
#include "remapdp/io/npy.hpp"

namespace remapdp::sim {
namespace {

using ::testing::HasSubstr;

// make_tabletop_goldens.py's episode and its first control steps.
constexpr const char* kGoldenEpisodeSeed = "2000000";
constexpr const char* kGoldenSteps = "3";
// float32 rounding through 100 denoising steps; a wrong preprocessing or layer is off by 0.1 or more.
constexpr float kPublishedActionTolerance = 1e-4f;

constexpr int kDemoEpisodes = 2;

std::string golden(const std::string& name) { return test::source_path("tests/data/published/tabletop/" + name); }

TEST(TrainedPolicy, GivesThePublishedActionsOnAnUnseenEpisode) {
  const std::string dir = test::fresh_dir_for_this_test("sim/trained_");
  const test::CliResult recorded = test::run_cli("record-dataset --episodes 1 --seed " +
                                                 std::string(kGoldenEpisodeSeed) + " --out " + dir + "/episode.zarr");
  ASSERT_EQ(recorded.status, 0) << recorded.output;
  const test::CliResult replayed =
      test::run_cli("replay --model " + test::source_path("examples/data/sim/tabletop_policy.rmap") + " --dataset " +
                    dir + "/episode.zarr --episode-index 0 --control-steps " + kGoldenSteps + " --noise " +
                    golden("noise.npy") + " --threads 2 --out " + dir + "/actions.npy");
  ASSERT_EQ(replayed.status, 0) << replayed.output;
  const io::NpyArray ours = io::read_npy(dir + "/actions.npy");
  const io::NpyArray published = io::read_npy(golden("actions.npy"));
  ASSERT_EQ(ours.shape, published.shape);
  const std::vector<float> a = ours.to_vector<float>("actions.npy"), b = published.to_vector<float>("golden");
  EXPECT_LE(test::max_abs_difference(a.data(), b.data(), a.size()), kPublishedActionTolerance);
}

TEST(TrainedPolicy, DemoRunsItInTheFastModeAndFilmsEachEpisode) {
  const std::string out = test::fresh_dir_for_this_test("sim/demo_");
  const test::CliResult result =
      test::run_cli("demo --episodes " + std::to_string(kDemoEpisodes) + " --threads 2 --out " + out, false);
  ASSERT_EQ(result.status, 0) << result.output;
  EXPECT_THAT(result.output, HasSubstr("DDIM 10 steps"));
  EXPECT_THAT(result.output, HasSubstr("latency per inference"));
  const std::regex success_line("success: [0-9]+ of " + std::to_string(kDemoEpisodes) + " = ");
  EXPECT_TRUE(std::regex_search(result.output, success_line)) << result.output;
  for (int k = 0; k < kDemoEpisodes; ++k) {
    const std::string stem = out + "/episode_" + std::to_string(k);
    EXPECT_TRUE(cv::VideoCapture(stem + ".mp4").isOpened()) << stem;
    EXPECT_FALSE(cv::imread(stem + "_actions.png").empty()) << stem;
  }
}

}  // namespace
}  // namespace remapdp::sim
