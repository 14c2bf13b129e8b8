// The real-camera JSON (a ROS CameraInfo): the shipped RealSense example, and errors that name the
// file and the field.
#include <functional>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "../support/test_support.hpp"
#include "remapdp/io/camera_info.hpp"

namespace remapdp::io {
namespace {

using ::testing::HasSubstr;

const char* const kExample = "examples/data/realsense_d455_color_camera.json";

nlohmann::json camera_info_example() { return read_json_file(remapdp::test::source_path(kExample)); }

std::string camera_info_error(const nlohmann::json& json) {
  try {
    camera_info_from_json(json, "color.json");
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(CameraInfoJson, ShippedRealSenseExampleGivesItsIntrinsicsAndLens) {
  const CameraInfo info = load_camera_info(remapdp::test::source_path(kExample));
  EXPECT_EQ(info.intrinsics, (geometry::PinholeIntrinsics{386.1, 385.7, 321.2, 242.9, 640, 480}));
  EXPECT_EQ(info.distortion, (geometry::LensDistortion{-0.0553, 0.0654, -0.0004, 0.0008, -0.0211}));
  EXPECT_EQ(info.frame_id, "camera_color_optical_frame");
}

TEST(CameraInfoJson, ReadsKRowMajor) {
  nlohmann::json json = camera_info_example();
  json["k"] = {300, 0, 310, 0, 301, 240, 0, 0, 1};
  const CameraInfo info = camera_info_from_json(json, "color.json");
  EXPECT_EQ(info.intrinsics.fy, 301);
  EXPECT_EQ(info.intrinsics.cx, 310);
  EXPECT_EQ(info.intrinsics.cy, 240);
}

TEST(CameraInfoJson, RefusesADOfAnotherLength) {
  nlohmann::json json = camera_info_example();
  json["d"] = {-0.05, 0.06, 0, 0};
  EXPECT_THAT(camera_info_error(json),
              HasSubstr("color.json: d: expected 5 numbers [k1, k2, p1, p2, k3] for \"plumb_bob\", got"));
}

TEST(CameraInfoJson, RefusesOtherDistortionModelsByName) {
  nlohmann::json json = camera_info_example();
  json["distortion_model"] = "equidistant";
  EXPECT_THAT(camera_info_error(json),
              HasSubstr("color.json: distortion_model: unsupported distortion model \"equidistant\"; only "
                        "\"plumb_bob\""));
}

TEST(CameraInfoJson, RefusesUnknownAndMissingFields) {
  nlohmann::json unknown = camera_info_example();
  unknown["D"] = unknown["d"];  // ROS 1 spelling
  EXPECT_THAT(camera_info_error(unknown), HasSubstr("color.json: unknown field 'D'"));
  nlohmann::json missing = camera_info_example();
  missing.erase("k");
  EXPECT_THAT(camera_info_error(missing), HasSubstr("color.json: missing field 'k'"));
}

TEST(CameraInfoJson, RefusesABadCameraMatrix) {
  nlohmann::json json = camera_info_example();
  json["k"][8] = 0;
  EXPECT_THAT(camera_info_error(json), HasSubstr("color.json: k: expected [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]"));
  json["k"] = {1, 2, 3};
  EXPECT_THAT(camera_info_error(json), HasSubstr("color.json: k: expected 9 numbers"));
}

TEST(CameraInfoJson, RefusesBinnedAndCroppedImages) {
  nlohmann::json binned = camera_info_example();
  binned["binning_x"] = 2;
  EXPECT_THAT(camera_info_error(binned), HasSubstr("color.json: binning_x: binned images (2) are not supported"));
  nlohmann::json cropped = camera_info_example();
  cropped["roi"]["width"] = 320;
  EXPECT_THAT(camera_info_error(cropped), HasSubstr("color.json: roi.width: a region of interest is not supported"));
}

}  // namespace
}  // namespace remapdp::io
