// The pictures the CLI writes for people: round axis ticks, the trajectory plot's words from the
// model config (or their stated defaults), and the PointMap picture's colour scale.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "../../tools/cli/trajectory_plot.hpp"
#include "../../tools/cli/view_pictures.hpp"
#include "remapdp/core/error.hpp"

namespace remapdp::cli {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

TEST(CliPictures, TicksAreRoundMultiplesCoveringTheRange) {
  EXPECT_THAT(ticks(0, 15, 8), ElementsAre(0, 2, 4, 6, 8, 10, 12, 14));  // step 15/8 rounds up to 2
  const std::vector<double> metres = ticks(0.12, 0.56, 4);                  // step 0.11 rounds up to 0.2
  ASSERT_EQ(metres.size(), 2u);
  EXPECT_NEAR(metres[0], 0.2, 1e-12);
  EXPECT_NEAR(metres[1], 0.4, 1e-12);
  EXPECT_EQ(tick_text(0.4, 0.2), "0.4");
  EXPECT_EQ(tick_text(-0.05, 0.05), "-0.05");
  EXPECT_EQ(tick_text(12, 2), "12");
}

TEST(CliPictures, TrajectoryLabelsComeFromTheModelConfig) {
  const TrajectoryLabels labels =
      TrajectoryLabels::from_config({{"action_names", {"left_x", "gripper"}}, {"control_rate_hz", 15}}, 2);
  EXPECT_THAT(labels.dimensions, ElementsAre("left_x", "gripper"));
  ASSERT_TRUE(labels.control_rate_hz.has_value());
  EXPECT_EQ(*labels.control_rate_hz, 15.0);
}

TEST(CliPictures, TrajectoryLabelsDefaultToIndexedNamesAndStepsOnly) {
  const TrajectoryLabels labels = TrajectoryLabels::from_config(nlohmann::json::object(), 3);
  EXPECT_THAT(labels.dimensions, ElementsAre("a0", "a1", "a2"));
  EXPECT_FALSE(labels.control_rate_hz.has_value());
}

TEST(CliPictures, ActionNamesOfTheWrongCountAreRefused) {
  try {
    TrajectoryLabels::from_config({{"action_names", {"only_one"}}}, 2);
    FAIL() << "accepted one name for two dimensions";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("\"action_names\" must hold 2 strings"));
  }
}

TEST(CliPictures, NonPositiveControlRateIsRefused) {
  EXPECT_THROW(TrajectoryLabels::from_config({{"control_rate_hz", 0}}, 1), Error);
}

ActionChunk ramp_chunk() {
  ActionChunk chunk{8, 16, 2, {}, {}};
  for (int t = 0; t < chunk.horizon; ++t) chunk.trajectory.insert(chunk.trajectory.end(), {0.1f * t, -0.1f * t});
  return chunk;
}

// Columns right of the plot's frame (left margin 70 + plot 560) that hold anything but white.
int legend_ink(const cv::Mat& picture) {
  cv::Mat gray;
  cv::cvtColor(picture(cv::Rect(640, 0, picture.cols - 640, picture.rows)), gray, cv::COLOR_BGR2GRAY);
  return cv::countNonZero(gray < 250);
}

TEST(CliPictures, TrajectoryHasALegendBesideThePlot) {
  const cv::Mat picture = trajectory_picture(ramp_chunk(), 2, TrajectoryLabels::from_config({}, 2));
  EXPECT_GT(picture.cols, 640);
  EXPECT_GT(legend_ink(picture), 0);
}

TEST(CliPictures, AControlRateAddsARowOfSeconds) {
  const cv::Mat steps = trajectory_picture(ramp_chunk(), 2, TrajectoryLabels::from_config({}, 2));
  const cv::Mat seconds =
      trajectory_picture(ramp_chunk(), 2, TrajectoryLabels::from_config({{"control_rate_hz", 10}}, 2));
  EXPECT_GT(seconds.rows, steps.rows);
}

TEST(CliPictures, PointmapPictureEnlargesTheViewOverAColourScale) {
  geometry::RenderedView view;
  view.name = "xy";
  view.allocate(28, 20);
  view.pointmap.setTo(cv::Scalar(0.5f, 0.0f, 0.0f));
  view.pointmap.at<cv::Vec3f>(0, 0) = {1.5f, 0.0f, 0.0f};  // x spans 0.5 .. 1.5 m
  view.valid.setTo(1);
  const cv::Mat picture = pointmap_picture(view);
  const int zoom = (kPointmapPictureWidth + 27) / 28;
  EXPECT_EQ(picture.cols, 28 * zoom);
  EXPECT_GT(picture.rows, 20 * zoom);                               // the scale below the view
  EXPECT_EQ(picture.at<cv::Vec3b>(0, 0), cv::Vec3b(0, 0, 255));      // x at its top: full red
  EXPECT_EQ(picture.at<cv::Vec3b>(zoom - 1, zoom - 1), cv::Vec3b(0, 0, 255));  // one view pixel, enlarged
  EXPECT_EQ(picture.at<cv::Vec3b>(zoom, zoom), cv::Vec3b(0, 0, 0));  // x at its bottom
}

}  // namespace
}  // namespace remapdp::cli
