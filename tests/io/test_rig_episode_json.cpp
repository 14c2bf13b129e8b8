// The rig and episode JSON files: round trips, the shipped RoboTwin rig, and errors that name the
// file, frame, camera and field.
#include <filesystem>
#include <fstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "../support/test_support.hpp"
#include "remapdp/io/episode.hpp"
#include "remapdp/io/rig_json.hpp"

namespace remapdp::io {
namespace {

using ::testing::HasSubstr;

std::string error_of(const std::function<void()>& action) {
  try {
    action();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(RigJson, ShippedRoboTwinRigIsThePublishedOne) {
  const geometry::Rig shipped = load_rig(remapdp::test::source_path("examples/data/robotwin_rig.json"));
  EXPECT_EQ(rig_to_json(shipped), rig_to_json(geometry::Rig::robotwin()));
  EXPECT_EQ(shipped.channel_order, geometry::ChannelOrder::kBgr);
  EXPECT_EQ(shipped.views.at(2).name, "yz");
}

TEST(RigJson, RoundTripsThroughJson) {
  geometry::Rig rig = geometry::Rig::robotwin();
  rig.voxel_size = 0.0123456789;
  rig.width = 160;
  rig.channel_order = geometry::ChannelOrder::kRgb;
  const geometry::Rig back = rig_from_json(nlohmann::json::parse(rig_to_json(rig).dump()), "rig");
  EXPECT_EQ(back.voxel_size, rig.voxel_size);
  EXPECT_EQ(back.width, 160);
  EXPECT_EQ(rig_to_json(back), rig_to_json(rig));
}

TEST(RigJson, ErrorsNameTheField) {
  const nlohmann::json good = rig_to_json(geometry::Rig::robotwin());
  nlohmann::json missing = good;
  missing.erase("voxel_size");
  EXPECT_THAT(error_of([&] { rig_from_json(missing, "r.json"); }), HasSubstr("r.json: missing field 'voxel_size'"));
  nlohmann::json wrong = good;
  wrong["views"][1]["pos"] = {1, 2};
  EXPECT_THAT(error_of([&] { rig_from_json(wrong, "r.json"); }), HasSubstr("r.json: views[1].pos"));
  nlohmann::json order = good;
  order["channel_order"] = "rgba";
  EXPECT_THAT(error_of([&] { rig_from_json(order, "r.json"); }), HasSubstr("channel_order"));
  nlohmann::json unknown = good;
  unknown["voxel"] = 1;
  EXPECT_THAT(error_of([&] { rig_from_json(unknown, "r.json"); }), HasSubstr("unknown field 'voxel'"));
  nlohmann::json bounds = good;
  bounds["workspace_bounds"][2] = {1.5, 0.6};
  EXPECT_THAT(error_of([&] { rig_from_json(bounds, "r.json"); }), HasSubstr("workspace_bounds axis 2"));
  nlohmann::json twice = good;
  twice["views"][1]["name"] = "xy";
  EXPECT_THAT(error_of([&] { rig_from_json(twice, "r.json"); }), HasSubstr("'xy' appears twice"));
}

// A temporary episode folder with one 4x3 camera; tests break one thing at a time.
class EpisodeFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("remapdp_episode_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    std::filesystem::create_directories(dir_);
    cv::imwrite((dir_ / "cam.png").string(), cv::Mat(3, 4, CV_8UC3, cv::Scalar(1, 2, 3)));
    cv::imwrite((dir_ / "cam_depth.png").string(), cv::Mat(3, 4, CV_16UC1, cv::Scalar(900)));
    json_ = {{"frames",
              {{{"cameras",
                 {{{"name", "front"},
                   {"rgb", "cam.png"},
                   {"depth", "cam_depth.png"},
                   {"depth_scale", 0.001},
                   {"K", {{100, 0, 1.5}, {0, 100, 1}, {0, 0, 1}}},
                   {"world_to_camera", {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, -1}, {0, 0, 0, 1}}}}}},
                {"state", {0.5, 1.5}}}}}};
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  // Writes `json`, with the string "HUGE" replaced by 1e999, a number that overflows a double.
  std::string write(const nlohmann::json& json) const {
    const std::string path = (dir_ / "episode.json").string();
    std::string text = json.dump();
    for (std::size_t at; (at = text.find("\"HUGE\"")) != std::string::npos;) text.replace(at, 6, "1e999");
    std::ofstream(path) << text;
    return path;
  }
  nlohmann::json& camera() { return json_["frames"][0]["cameras"][0]; }

  std::filesystem::path dir_;
  nlohmann::json json_;
};

TEST_F(EpisodeFiles, LoadsFramesWithPathsRelativeToTheFile) {
  const Episode episode = load_episode(write(json_));
  EXPECT_FALSE(episode.rig.has_value());
  const LoadedFrame frame = load_frame(episode, 0);
  ASSERT_EQ(frame.cameras.size(), 1u);
  EXPECT_EQ(frame.state, (std::vector<float>{0.5f, 1.5f}));
  EXPECT_EQ(frame.cameras[0].intrinsics.width, 4);
  EXPECT_EQ(frame.cameras[0].depth.u16(2, 3), 900);
  // world_to_camera moves the world by -1 in z, so the camera sits at world z = 1.
  EXPECT_EQ(frame.cameras[0].world_from_camera.translation(), Eigen::Vector3d(0, 0, 1));
}

TEST_F(EpisodeFiles, RoundTripsThroughSaveAndLoad) {
  json_["rig"] = rig_to_json(geometry::Rig::robotwin());
  const Episode episode = load_episode(write(json_));
  save_episode(episode, (dir_ / "again.json").string());
  const Episode again = load_episode((dir_ / "again.json").string());
  EXPECT_EQ(episode_to_json(again), episode_to_json(episode));
  EXPECT_TRUE(again.rig.has_value());
}

TEST_F(EpisodeFiles, MalformedJsonNamesTheFile) {
  const std::string path = (dir_ / "episode.json").string();
  std::ofstream(path) << "{\"frames\": [";
  EXPECT_THAT(error_of([&] { load_episode(path); }), HasSubstr(path + ": malformed JSON"));
}

TEST_F(EpisodeFiles, MissingFileNamesIt) {
  EXPECT_THAT(error_of([&] { load_episode((dir_ / "nope.json").string()); }), HasSubstr("nope.json: cannot open"));
}

TEST_F(EpisodeFiles, MissingImageNamesFrameCameraAndPath) {
  camera()["depth"] = "gone.png";
  const Episode episode = load_episode(write(json_));
  EXPECT_THAT(error_of([&] { load_frame(episode, 0); }),
              HasSubstr("frame 0 camera 'front': depth image " + (dir_ / "gone.png").string() + " does not exist"));
}

TEST_F(EpisodeFiles, ColourAndDepthOfDifferentSizesAreRefused) {
  cv::imwrite((dir_ / "cam_depth.png").string(), cv::Mat(2, 4, CV_16UC1, cv::Scalar(900)));
  const Episode episode = load_episode(write(json_));
  EXPECT_THAT(error_of([&] { load_frame(episode, 0); }), HasSubstr("camera 'front': depth is 4x2, colour is 4x3"));
}

TEST_F(EpisodeFiles, EightBitDepthIsRefused) {
  cv::imwrite((dir_ / "cam_depth.png").string(), cv::Mat(3, 4, CV_8UC1, cv::Scalar(9)));
  const Episode episode = load_episode(write(json_));
  EXPECT_THAT(error_of([&] { load_frame(episode, 0); }), HasSubstr("16-bit"));
}

TEST_F(EpisodeFiles, NonFiniteOrNonRigidPoseIsRefused) {
  camera()["world_to_camera"][0][3] = "HUGE";  // JSON has no infinity; an overflowing number is the closest
  EXPECT_THAT(error_of([&] { load_episode(write(json_)); }), HasSubstr("number overflow parsing '1e999'"));
  camera()["world_to_camera"][0][3] = nullptr;
  EXPECT_THAT(error_of([&] { load_episode(write(json_)); }),
              HasSubstr("frames[0].cameras[0].world_to_camera[0][3]: expected a number"));
  camera()["world_to_camera"][0][3] = 0;
  camera()["world_to_camera"][0][0] = 2;
  EXPECT_THAT(error_of([&] { load_episode(write(json_)); }), HasSubstr("world_to_camera: rotation block"));
}

TEST_F(EpisodeFiles, BadIntrinsicsAndFieldsAreNamed) {
  camera()["K"][2][2] = 0;
  EXPECT_THAT(error_of([&] { load_episode(write(json_)); }), HasSubstr("cameras[0].K"));
  camera()["K"][2][2] = 1;
  camera().erase("depth_scale");
  EXPECT_THAT(error_of([&] { load_episode(write(json_)); }), HasSubstr("missing field 'depth_scale'"));
}

TEST_F(EpisodeFiles, LensDistortionReachesTheFrameAndRoundTrips) {
  camera()["distortion_model"] = "plumb_bob";
  camera()["D"] = {-0.0553, 0.0654, -0.0004, 0.0008, -0.0211};
  const Episode episode = load_episode(write(json_));
  EXPECT_EQ(load_frame(episode, 0).cameras[0].distortion,
            (geometry::LensDistortion{-0.0553, 0.0654, -0.0004, 0.0008, -0.0211}));
  EXPECT_EQ(episode_to_json(episode)["frames"][0]["cameras"][0]["D"], camera()["D"]);
  EXPECT_EQ(episode_to_json(episode)["frames"][0]["cameras"][0]["distortion_model"], "plumb_bob");
}

TEST_F(EpisodeFiles, CameraWithoutDIsAPinholeAndIsWrittenWithout) {
  const Episode episode = load_episode(write(json_));
  EXPECT_TRUE(load_frame(episode, 0).cameras[0].distortion.is_zero());
  EXPECT_FALSE(episode_to_json(episode)["frames"][0]["cameras"][0].contains("D"));
}

TEST_F(EpisodeFiles, BadDLengthIsRefused) {
  camera()["D"] = {-0.05, 0.06, 0, 0, 0, 0, 0, 0};
  EXPECT_THAT(error_of([&] { load_episode(write(json_)); }),
              HasSubstr("frames[0].cameras[0].D: expected 5 numbers [k1, k2, p1, p2, k3] for \"plumb_bob\""));
}

TEST_F(EpisodeFiles, UnknownDistortionModelIsRefusedByName) {
  camera()["distortion_model"] = "rational_polynomial";
  EXPECT_THAT(error_of([&] { load_episode(write(json_)); }),
              HasSubstr("frames[0].cameras[0].distortion_model: unsupported distortion model \"rational_polynomial\""));
}

TEST_F(EpisodeFiles, FramesMustAgreeOnCamerasAndStateLength) {
  nlohmann::json second = json_["frames"][0];
  second["state"] = {1, 2, 3};
  json_["frames"].push_back(second);
  EXPECT_THAT(error_of([&] { load_episode(write(json_)); }), HasSubstr("frames[1].state: has 3 values, frame 0 has 2"));
  json_["frames"][1]["state"] = {1, 2};
  json_["frames"][1]["cameras"][0]["name"] = "back";
  EXPECT_THAT(error_of([&] { load_episode(write(json_)); }), HasSubstr("frames[1].cameras[0]: named 'back'"));
}

TEST_F(EpisodeFiles, FrameIndexOutOfRangeIsRefused) {
  const Episode episode = load_episode(write(json_));
  EXPECT_THAT(error_of([&] { load_frame(episode, 5); }), HasSubstr("frame 5 does not exist (1 frames)"));
}

}  // namespace
}  // namespace remapdp::io
