// `remapdp replay` on a small ReplayBuffer of golden frames, checked against `remapdp predict
// --views` on the same history and noise (both through the SDK), and both commands' refusals.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "../support/cli_test.hpp"
#include "../support/test_support.hpp"
#include "remapdp/io/npy.hpp"

namespace remapdp {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::Not;
using test::expect_one_line_error;

// make_replay_dataset.py's buffer: episode 0 is rows 0-1, episode 1 rows 2-4.
constexpr std::size_t kEpisode1First = 2, kEpisode1Length = 3, kActionSteps = 8, kActionDim = 14;

std::string replay_data(const std::string& relative) { return test::test_data("policy/replay/" + relative); }
std::string small_model() { return test::test_data("policy/small/model.rmap"); }

class ReplayCli : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = test::fresh_dir_for_this_test("policy_replay_"); }

  // Draws [first, first + n) of the golden noise as a file of their own.
  std::string draws(std::size_t first, std::size_t n) const {
    const io::NpyArray all = io::read_npy(test::test_data("policy/small/noise.npy"));
    const std::size_t draw = all.shape[1] * all.shape[2];
    const float* begin = all.data<float>() + first * draw;
    const std::string path = dir_ + "/draws_" + std::to_string(first) + "_" + std::to_string(n) + ".npy";
    io::write_npy(path, begin, {n, all.shape[1], all.shape[2]});
    return path;
  }

  // Replays episode 1 with DDIM 10 (one draw a step) on draws 0, 1, ...
  std::string replay_arguments(const std::string& extra) const {
    return "replay --model " + small_model() + " --dataset " + replay_data("dataset.zarr") +
           " --episode-index 1 --sampler ddim --steps 10 --threads 2 --noise " + draws(0, kEpisode1Length) +
           " --out " + dir_ + "/replay.npy " + extra;
  }
  // The same, its output as a terminal shows it.
  test::CliResult replay(const std::string& extra) const { return test::run_cli_interleaved(replay_arguments(extra)); }

  // predict --views on buffer rows `rows` (oldest first) with noise draw `draw`: the executed chunk.
  std::vector<float> predict_views(const std::vector<std::size_t>& rows, std::size_t draw) const {
    const std::string views = dir_ + "/views_" + std::to_string(draw);
    std::filesystem::remove_all(views);
    std::filesystem::create_directories(views);
    for (std::size_t i = 0; i < rows.size(); ++i) {
      std::filesystem::copy(replay_data("frames/" + std::to_string(rows[i])), views + "/" + std::to_string(i),
                            std::filesystem::copy_options::recursive);
    }
    const auto result = test::run_cli("predict --model " + small_model() + " --views " + views +
                                      " --sampler ddim --steps 10 --threads 2 --noise " + draws(draw, 1) + " --out " +
                                      views + "/action.npy");
    EXPECT_EQ(result.status, 0) << result.output;
    return io::read_npy(views + "/action.npy").to_vector<float>();
  }

  // Executed chunk of replayed step `step` (from --from's step on).
  std::vector<float> replayed_step(std::size_t step) const {
    const std::vector<float> all = io::read_npy(dir_ + "/replay.npy").to_vector<float>();
    const auto begin = all.begin() + static_cast<std::ptrdiff_t>(step * kActionSteps * kActionDim);
    return {begin, begin + static_cast<std::ptrdiff_t>(kActionSteps * kActionDim)};
  }

  std::string dir_;
};

TEST_F(ReplayCli, WritesOneExecutedChunkPerStep) {
  const auto result = replay("");
  ASSERT_EQ(result.status, 0) << result.output;
  EXPECT_EQ(io::read_npy(dir_ + "/replay.npy").shape,
            (std::vector<std::size_t>{kEpisode1Length, kActionSteps, kActionDim}));
}

TEST_F(ReplayCli, LaterStepsEqualPredictOnTheirTwoFrames) {
  ASSERT_EQ(replay("").status, 0);
  for (std::size_t t = 1; t < kEpisode1Length; ++t) {
    const std::size_t row = kEpisode1First + t;
    EXPECT_EQ(replayed_step(t), predict_views({row - 1, row}, t)) << "step " << t;
  }
}

TEST_F(ReplayCli, FirstStepSeesTheEpisodesFirstFrameTwice) {
  ASSERT_EQ(replay("").status, 0);
  EXPECT_EQ(replayed_step(0), predict_views({kEpisode1First, kEpisode1First}, 0));
  EXPECT_NE(replayed_step(0), predict_views({kEpisode1First - 1, kEpisode1First}, 0));  // not episode 0's last
}

TEST_F(ReplayCli, StartingMidEpisodeKeepsTheHistoryBeforeIt) {
  ASSERT_EQ(replay("").status, 0);
  const std::vector<float> whole = replayed_step(2);
  const auto result = test::run_cli("replay --model " + small_model() + " --dataset " + replay_data("dataset.zarr") +
                                    " --episode-index 1 --from 2 --control-steps 1 --sampler ddim --steps 10"
                                    " --threads 2 --noise " + draws(2, 1) + " --out " + dir_ + "/replay.npy");
  ASSERT_EQ(result.status, 0) << result.output;
  EXPECT_EQ(replayed_step(0), whole);
}

TEST_F(ReplayCli, PrintedMseIsAgainstTheRecordedActionsLastRepeatedPastTheEnd) {
  const auto result = replay("");
  ASSERT_EQ(result.status, 0) << result.output;
  const std::vector<float> recorded = io::read_npy(replay_data("actions.npy")).to_vector<float>();
  const std::vector<float> ours = io::read_npy(dir_ + "/replay.npy").to_vector<float>();
  double sum = 0;
  for (std::size_t t = 0; t < kEpisode1Length; ++t) {
    for (std::size_t i = 0; i < kActionSteps; ++i) {
      const std::size_t action = kEpisode1First + std::min(t + i, kEpisode1Length - 1);
      for (std::size_t d = 0; d < kActionDim; ++d) {
        const double e = double(ours[(t * kActionSteps + i) * kActionDim + d]) - recorded[action * kActionDim + d];
        sum += e * e;
      }
    }
  }
  const double expected = sum / double(kEpisode1Length * kActionSteps * kActionDim);
  const std::size_t at = result.output.find("mse ");
  ASSERT_NE(at, std::string::npos) << result.output;
  EXPECT_NEAR(std::strtod(result.output.c_str() + at + 4, nullptr), expected, 1e-7 * expected);
}

TEST_F(ReplayCli, JsonIsOneObjectWithTheTextsMseStepsAndLatency) {
  const auto text = replay("");
  ASSERT_EQ(text.status, 0) << text.output;
  const auto result = test::run_cli(replay_arguments("--json"), /*keep_stderr=*/false);
  ASSERT_EQ(result.status, 0) << result.output;
  const nlohmann::json report = nlohmann::json::parse(result.output);  // nothing but the object
  const std::size_t at = text.output.find("mse ");
  ASSERT_NE(at, std::string::npos) << text.output;
  const double mse = std::strtod(text.output.c_str() + at + 4, nullptr);
  EXPECT_NEAR(report.at("mse").get<double>(), mse, 1e-8 * mse);
  EXPECT_EQ(report.at("control_steps"), kEpisode1Length);
  EXPECT_EQ(report.at("episode_index"), 1);
  EXPECT_EQ(report.at("shape"), nlohmann::json({kEpisode1Length, kActionSteps, kActionDim}));
  EXPECT_EQ(report.at("sampler"), "ddim");
  EXPECT_EQ(report.at("steps"), 10);
  for (const char* stage : {"encode", "sample"}) {
    const nlohmann::json& latency = report.at("latency").at(stage);
    EXPECT_GT(latency.at("mean_ms").get<double>(), 0.0) << stage;
    EXPECT_GE(latency.at("max_ms").get<double>(), latency.at("mean_ms").get<double>()) << stage;
  }
}

TEST_F(ReplayCli, ProgressLinesGoToATerminalAndNowhereElse) {
  const auto terminal = test::run_cli_with_terminal_stderr(replay_arguments(""));
  ASSERT_EQ(terminal.status, 0) << terminal.output;
  for (std::size_t t = 0; t < kEpisode1Length; ++t) {
    EXPECT_THAT(terminal.output, HasSubstr("replay: step " + std::to_string(t) + " (" + std::to_string(t + 1) +
                                           " of " + std::to_string(kEpisode1Length) + ")"));
  }
  EXPECT_EQ(test::line_count(terminal.output), int(kEpisode1Length)) << terminal.output;
  EXPECT_THAT(replay("").output, Not(HasSubstr("replay: step")));
}

TEST_F(ReplayCli, TooFewNoiseDrawsAreRefusedBeforeAnyStep) {
  const auto result = test::run_cli("replay --model " + small_model() + " --dataset " + replay_data("dataset.zarr") +
                                    " --episode-index 1 --control-steps 2 --threads 2 --noise " + draws(0, 100) +
                                    " --out " + dir_ + "/replay.npy");
  expect_one_line_error(result, "holds 100 draws, too few: trained scheduler uses 100 per prediction, 200 for 2");
  EXPECT_FALSE(std::filesystem::exists(dir_ + "/replay.npy"));
}

TEST_F(ReplayCli, DatasetMissingAViewKeyIsNamed) {
  const std::string dataset = dir_ + "/dataset.zarr";
  std::filesystem::copy(replay_data("dataset.zarr"), dataset, std::filesystem::copy_options::recursive);
  std::filesystem::remove_all(dataset + "/data/pmp_xz_plane");
  expect_one_line_error(test::run_cli("replay --model " + small_model() + " --dataset " + dataset +
                                      " --episode-index 1 --out " + dir_ + "/replay.npy"),
                        "dataset.zarr: has no data/pmp_xz_plane");
}

TEST_F(ReplayCli, EpisodePastTheDatasetIsNamed) {
  expect_one_line_error(test::run_cli("replay --model " + small_model() + " --dataset " + replay_data("dataset.zarr") +
                                      " --episode-index 2 --out " + dir_ + "/replay.npy"),
                        "--episode-index 2 is past its 2 episodes");
}

TEST_F(ReplayCli, PredictRefusesViewsWithEpisode) {
  const auto result = test::run_cli("predict --model " + small_model() + " --views " + replay_data("frames") +
                                    " --episode " + test::test_data("policy/small/episode.json") + " --out " + dir_ +
                                    "/action.npy");
  EXPECT_NE(result.status, 0);
  EXPECT_THAT(result.output, AllOf(HasSubstr("excludes"), HasSubstr("--views"), HasSubstr("--episode")));
}

TEST_F(ReplayCli, PredictNeedsViewsOrEpisode) {
  expect_one_line_error(test::run_cli("predict --model " + small_model() + " --out " + dir_ + "/action.npy"),
                        "give --episode or --views");
}

TEST_F(ReplayCli, PredictViewsFolderMissingAKeyIsNamed) {
  const std::string views = dir_ + "/views";
  std::filesystem::create_directories(views);
  std::filesystem::copy(replay_data("frames/2"), views + "/0", std::filesystem::copy_options::recursive);
  std::filesystem::remove(views + "/0/pmp_yz_plane.npy");
  expect_one_line_error(test::run_cli("predict --model " + small_model() + " --views " + views + " --out " + dir_ +
                                      "/action.npy"),
                        "views/0/pmp_yz_plane.npy: cannot open .npy file");
}

}  // namespace
}  // namespace remapdp
