// `remapdp eval`: the expert succeeds on every episode, an untrained policy on none; the JSON holds
// the success rate, per-episode outcomes, latency and how far the targets move; --out gets a
// playable MP4 and a plot of each --video-episodes episode; --realtime reports the controller's
// figures; refusals name the problem.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "../support/cli_test.hpp"

namespace remapdp::sim {
namespace {

using ::testing::HasSubstr;

// An untrained policy of the task's sizes, written once.
const std::string& untrained_policy() {
  static const std::string path = [] {
    const std::string file = test::test_data("sim/eval_untrained.rmap");
    std::filesystem::create_directories(test::test_data("sim"));
    const test::CliResult result =
        test::run_cli("init-model --config " + test::source_path("tests/sim/untrained_tabletop_model_config.json") +
                      " --seed 3 --out " + file);
    EXPECT_EQ(result.status, 0) << result.output;
    return file;
  }();
  return path;
}

// One thread: the episodes are short, and a pool's workers would wait on the tests running beside.
nlohmann::json eval_json(const std::string& arguments) {
  const bool expert = arguments.find("--expert") != std::string::npos;
  const test::CliResult result = test::run_cli("eval --json " + arguments + (expert ? "" : " --threads 1"), false);
  EXPECT_EQ(result.status, 0) << result.output;
  return nlohmann::json::parse(result.output);
}

TEST(EvalCli, ExpertSucceedsOnEveryEpisode) {
  const nlohmann::json report = eval_json("--expert --episodes 3 --seed 40");
  EXPECT_EQ(report["mode"], "expert");
  EXPECT_EQ(report["episodes"], 3);
  EXPECT_EQ(report["successes"], 3);
  EXPECT_EQ(report["success_rate"], 1.0);
  ASSERT_EQ(report["per_episode"].size(), 3u);
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(report["per_episode"][k]["seed"], 40 + k);
    EXPECT_EQ(report["per_episode"][k]["success"], true);
  }
  EXPECT_EQ(report["interval95"][1], 1.0);
  // Its targets are where the gripper is next, and the gripper moves at most 0.03 m a step.
  EXPECT_LE(report["target_step_m"]["max"].get<double>(), 0.03 + 1e-9);
}

TEST(EvalCli, UntrainedPolicyPlacesNoCubeAndItsEpisodeIsFilmed) {
  const std::string out = test::fresh_dir_for_this_test("sim/eval_");
  const nlohmann::json report =
      eval_json("--model " + untrained_policy() + " --episodes 1 --sampler ddim --steps 2 --out " + out);
  EXPECT_EQ(report["mode"], "receding_horizon");
  EXPECT_EQ(report["successes"], 0);
  EXPECT_EQ(report["steps"], 2);
  EXPECT_GT(report["target_step_m"]["max"].get<double>(), 0);
  EXPECT_GE(report["target_step_m"]["max"].get<double>(), report["target_step_m"]["mean"].get<double>());
  for (const char* stage : {"reproject", "encode", "sample", "inference"}) {
    EXPECT_GT(report["latency"][stage]["mean_ms"].get<double>(), 0) << stage;
  }
  EXPECT_TRUE(report["keeps_up"].is_boolean());
  EXPECT_EQ(report["per_episode"][0]["steps"], 150);

  cv::VideoCapture video(out + "/episode_0.mp4");
  ASSERT_TRUE(video.isOpened());
  EXPECT_EQ(video.get(cv::CAP_PROP_FRAME_WIDTH), 960);
  EXPECT_EQ(video.get(cv::CAP_PROP_FRAME_HEIGHT), 480);
  EXPECT_EQ(video.get(cv::CAP_PROP_FRAME_COUNT), 151);  // the reset's observation and one per step
  EXPECT_FALSE(cv::imread(out + "/episode_0_actions.png").empty());
}

TEST(EvalCli, FilmsTheVideoEpisodesOnly) {
  const std::string out = test::fresh_dir_for_this_test("sim/eval_");
  const nlohmann::json report = eval_json("--expert --episodes 2 --video-episodes 1 --out " + out);
  EXPECT_EQ(report["written"], nlohmann::json({out + "/episode_1.mp4", out + "/episode_1_actions.png"}));
  EXPECT_TRUE(std::filesystem::exists(out + "/episode_1.mp4"));
  EXPECT_FALSE(std::filesystem::exists(out + "/episode_0.mp4"));
}

TEST(EvalCli, RealtimeReportsTheControllersFigures) {
  const nlohmann::json report =
      eval_json("--model " + untrained_policy() + " --episodes 1 --realtime --join inpaint --sampler ddim --steps 2");
  EXPECT_EQ(report["mode"], "realtime");
  EXPECT_EQ(report["join"], "inpaint");
  EXPECT_GT(report["realtime"]["inferences"].get<int>(), 0);
  EXPECT_GE(report["realtime"]["late_actions"].get<int>(), 0);
  EXPECT_GE(report["realtime"]["held_ticks"].get<int>(), 0);
  EXPECT_TRUE(report["keeps_up"].is_boolean());
}

TEST(EvalCli, RefusesWhatItCannotRun) {
  const test::CliResult both = test::run_cli("eval --expert --model " + untrained_policy());
  EXPECT_NE(both.status, 0);
  EXPECT_THAT(both.output, HasSubstr("--model excludes --expert"));
  const std::string out = test::fresh_dir_for_this_test("sim/eval_refused_");
  test::expect_one_line_error(test::run_cli("eval --expert --episodes 2 --video-episodes 2 --out " + out),
                              "--video-episodes 2 is not one of the 2 episodes (0 to 1)");
  const test::CliResult unfilmed = test::run_cli("eval --expert --episodes 2 --video-episodes 1");
  EXPECT_NE(unfilmed.status, 0);
  EXPECT_THAT(unfilmed.output, HasSubstr("--video-episodes requires --out"));
  const test::CliResult joined = test::run_cli("eval --model " + untrained_policy() + " --join inpaint");
  EXPECT_NE(joined.status, 0);
  EXPECT_THAT(joined.output, HasSubstr("--join requires --realtime"));
  test::expect_one_line_error(test::run_cli("eval --expert --episodes 0"), "--episodes must be at least 1, got 0");
  test::expect_one_line_error(test::run_cli("eval --model " + untrained_policy() + " --steps 4"),
                              "--steps 4 sets DDIM's denoising steps");
}

}  // namespace
}  // namespace remapdp::sim
