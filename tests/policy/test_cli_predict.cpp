// `remapdp predict` run as a user would: parity with the reference run, and bad input refused
// with one line and a non-zero exit status.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "../support/cli_test.hpp"
#include "../support/test_support.hpp"
#include "remapdp/io/npy.hpp"

namespace remapdp {
namespace {

using ::testing::HasSubstr;
using test::expect_one_line_error;

// Predicts frames 1,2 of the size's golden episode with the reference noise, writing into `dir`.
test::CliResult predict(const std::string& size, const std::string& dir, const std::string& extra = "") {
  const std::string g = test::test_data("policy/" + size + "/");
  return test::run_cli("predict --model " + g + "model.rmap --episode " + g + "episode.json --frames 1,2 --noise " + g +
                       "noise.npy --threads 2 --out " + dir + "/action.npy --out-horizon " + dir +
                       "/horizon.npy --out-features " + dir + "/features.npy " + extra);
}

void expect_matches_golden(const std::string& size, const std::string& dir, const std::string& call) {
  for (const std::string what : {"action", "horizon", "features"}) {
    const auto ours = io::read_npy(dir + "/" + what + ".npy").to_vector<float>();
    const std::string golden = test::test_data("policy/" + size + "/" + call + "_" + what + ".npy");
    const auto reference = io::read_npy(golden).to_vector<float>();
    ASSERT_EQ(ours.size(), reference.size()) << golden;
    const float scale = std::max(1.0f, test::max_abs(reference.data(), reference.size()));
    EXPECT_LE(test::max_abs_difference(ours.data(), reference.data(), ours.size()), 1e-4f * scale) << golden;
  }
}

class PredictCli : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = test::fresh_dir_for_this_test("policy_cli_"); }
  // The small golden episode with `edit` applied, written into the test's directory.
  std::string edited_episode(const std::function<void(nlohmann::json&)>& edit) const {
    std::ifstream in(test::test_data("policy/small/episode.json"));
    nlohmann::json episode = nlohmann::json::parse(in);
    edit(episode);
    const std::string path = dir_ + "/episode.json";
    std::ofstream(path) << episode.dump();
    return path;
  }
  test::CliResult predict_episode(const std::string& episode, const std::string& extra = "") const {
    return test::run_cli("predict --model " + test::test_data("policy/small/model.rmap") + " --episode " + episode +
                         " --out " + dir_ + "/action.npy " + extra);
  }

  std::string dir_;
};

TEST_F(PredictCli, SmallModelMatchesReferenceRun) {
  const auto result = predict("small", dir_);
  ASSERT_EQ(result.status, 0) << result.output;
  expect_matches_golden("small", dir_, "call_2");
}

TEST_F(PredictCli, PublishedSizeModelMatchesReferenceRun) {
  const auto result = predict("published", dir_);
  ASSERT_EQ(result.status, 0) << result.output;
  expect_matches_golden("published", dir_, "call_0");
}

TEST_F(PredictCli, MissingCameraFileIsNamed) {
  const std::string episode =
      edited_episode([](nlohmann::json& e) { e["frames"][2]["cameras"][1]["rgb"] = "/nonexistent/cam.png"; });
  expect_one_line_error(predict_episode(episode), "/nonexistent/cam.png");
}

TEST_F(PredictCli, DepthOfTheWrongSizeIsNamed) {
  const std::string small_depth = dir_ + "/depth.png";
  cv::imwrite(small_depth, cv::Mat(10, 12, CV_16UC1, cv::Scalar(800)));
  const std::string episode =
      edited_episode([&](nlohmann::json& e) { e["frames"][2]["cameras"][0]["depth"] = small_depth; });
  expect_one_line_error(predict_episode(episode), "12x10");
}

TEST_F(PredictCli, StateOfTheWrongLengthIsNamed) {
  const std::string episode = edited_episode([](nlohmann::json& e) { e["frames"][2]["state"].erase(0); });
  expect_one_line_error(predict_episode(episode), "27");
}

TEST_F(PredictCli, NoiseOfTheWrongShapeIsNamed) {
  const std::vector<float> draws(3 * 4 * 5, 0.f);
  io::write_npy(dir_ + "/noise.npy", draws.data(), {3, 4, 5});
  expect_one_line_error(predict_episode(test::test_data("policy/small/episode.json"), "--noise " + dir_ + "/noise.npy"),
                        "expected shape (draws, 16, 14)");
}

TEST_F(PredictCli, TooFewNoiseDrawsAreNamed) {
  const std::vector<float> draws(3 * 16 * 14, 0.f);
  io::write_npy(dir_ + "/noise.npy", draws.data(), {3, 16, 14});
  expect_one_line_error(predict_episode(test::test_data("policy/small/episode.json"), "--noise " + dir_ + "/noise.npy"),
                        "holds 3 draws, too few: trained scheduler uses 100 per prediction");
}

TEST_F(PredictCli, FrameIndexPastTheEpisodeIsNamed) {
  expect_one_line_error(predict_episode(test::test_data("policy/small/episode.json"), "--frames 1,9"),
                        "frame 9 is past the episode's 3 frames");
}

TEST_F(PredictCli, JsonIsOneObjectOfTheActionsShapesAndLatencies) {
  const auto result = test::run_cli("predict --model " + test::test_data("policy/small/model.rmap") + " --episode " +
                                        test::test_data("policy/small/episode.json") + " --threads 2 --out " + dir_ +
                                        "/action.npy --json",
                                    /*keep_stderr=*/false);
  ASSERT_EQ(result.status, 0) << result.output;
  const nlohmann::json report = nlohmann::json::parse(result.output);  // nothing but the object
  EXPECT_EQ(report.at("model"), test::test_data("policy/small/model.rmap"));
  EXPECT_EQ(report.at("sampler"), "ddpm");
  EXPECT_EQ(report.at("steps"), 100);
  EXPECT_EQ(report.at("executed_shape"), nlohmann::json({8, 14}));
  EXPECT_EQ(report.at("horizon_shape"), nlohmann::json({16, 14}));
  EXPECT_EQ(report.at("frames").size(), 2u);  // the episode's last n_obs_steps
  EXPECT_GT(report.at("frames")[0].at("reproject_ms").get<double>(), 0.0);
  EXPECT_GT(report.at("load_ms").get<double>(), 0.0);
  EXPECT_GT(report.at("sample_ms").get<double>(), 0.0);
  std::vector<float> actions;
  for (const nlohmann::json& row : report.at("actions")) {
    for (float v : row.get<std::vector<float>>()) actions.push_back(v);
  }
  EXPECT_EQ(actions, io::read_npy(dir_ + "/action.npy").to_vector<float>());
}

TEST_F(PredictCli, StepsWithoutDdimIsRefusedNamingTheFix) {
  expect_one_line_error(predict_episode(test::test_data("policy/small/episode.json"), "--sampler ddpm --steps 5"),
                        "--steps 5 sets DDIM's denoising steps, but --sampler is ddpm, whose steps the checkpoint "
                        "fixes; add --sampler ddim or drop --steps");
}

TEST_F(PredictCli, SeedWithRecordedNoiseIsRefused) {
  const auto result = predict_episode(test::test_data("policy/small/episode.json"),
                                      "--seed 3 --noise " + test::test_data("policy/small/noise.npy"));
  EXPECT_NE(result.status, 0);
  EXPECT_THAT(result.output, HasSubstr("--noise excludes --seed"));
}

TEST_F(PredictCli, UnknownSamplerIsRefused) {
  const auto result = predict_episode(test::test_data("policy/small/episode.json"), "--sampler euler");
  EXPECT_NE(result.status, 0);
  EXPECT_THAT(result.output, HasSubstr("euler"));
}

TEST_F(PredictCli, ZeroThreadsIsRefused) {
  const auto result = predict_episode(test::test_data("policy/small/episode.json"), "--threads 0");
  EXPECT_NE(result.status, 0);
  EXPECT_THAT(result.output, HasSubstr("--threads"));
}

}  // namespace
}  // namespace remapdp
