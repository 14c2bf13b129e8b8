// Bad input through the library: each case either gives a defined output (an empty view is a valid
// view) or throws a remapdp::Error whose message names the problem.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <list>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "reliability_test_util.hpp"
#include "remapdp/diffusion/noise.hpp"
#include "remapdp/geometry/camera.hpp"
#include "remapdp/geometry/observation_builder.hpp"
#include "remapdp/io/episode.hpp"
#include "remapdp/io/model_spec.hpp"
#include "remapdp/io/rig_json.hpp"
#include "remapdp/io/weights.hpp"
#include "remapdp/policy.hpp"

namespace remapdp {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;
using test::small_golden;

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

// ---- model files -------------------------------------------------------------------------------

class BadModelFile : public ::testing::Test {
 protected:
  BadModelFile() : dir_(test::scratch_dir()), model_(test::read_bytes(small_golden("model.rmap"))) {}

  // Writes `bytes` as a model file and returns its path.
  std::string model_file(const std::string& bytes) const {
    const std::string path = dir_ + "/model.rmap";
    test::write_bytes(path, bytes);
    return path;
  }
  // The small model rewritten with `edit` applied to its metadata and tensor list.
  struct Entry {
    std::string name;
    io::DType dtype;
    std::vector<std::int64_t> shape;
    const std::byte* data;
  };
  std::string rewritten(const std::function<void(nlohmann::json&, std::vector<Entry>&)>& edit) const {
    const io::Weights weights = io::Weights::open(small_golden("model.rmap"));
    nlohmann::json metadata = weights.metadata();
    std::vector<Entry> entries;
    for (const io::TensorView& t : weights.tensors()) entries.push_back({t.name, t.dtype, t.shape, t.data});
    edit(metadata, entries);
    io::WeightsWriter writer;
    writer.set_metadata(metadata);
    for (const Entry& e : entries) writer.add(e.name, e.dtype, e.shape, e.data);
    const std::string path = dir_ + "/rewritten.rmap";
    writer.write(path);
    return path;
  }
  static void open_policy(const std::string& path) { Policy policy(path); }

  std::string dir_;
  std::string model_;
};

TEST_F(BadModelFile, MissingFileIsNamed) {
  EXPECT_THAT([&] { open_policy(dir_ + "/absent.rmap"); },
              ThrowsMessage<Error>(HasSubstr("absent.rmap: cannot open .rmap file")));
}

TEST_F(BadModelFile, EmptyFileIsTruncated) {
  EXPECT_THAT([&] { open_policy(model_file("")); },
              ThrowsMessage<Error>(HasSubstr("truncated .rmap file: 0 bytes, the header alone needs 64")));
}

TEST_F(BadModelFile, FileCutInsideTheHeaderIsTruncated) {
  EXPECT_THAT([&] { open_policy(model_file(model_.substr(0, 40))); },
              ThrowsMessage<Error>(HasSubstr("truncated .rmap file: 40 bytes")));
}

TEST_F(BadModelFile, FileCutInsideTheTensorDataIsTruncated) {
  EXPECT_THAT([&] { open_policy(model_file(model_.substr(0, model_.size() / 2))); },
              ThrowsMessage<Error>(HasSubstr("truncated .rmap file")));
}

TEST_F(BadModelFile, BadMagicIsNotARmapFile) {
  std::string bytes = model_;
  bytes[1] = 'X';
  EXPECT_THAT([&] { open_policy(model_file(bytes)); }, ThrowsMessage<Error>(HasSubstr("not a .rmap file (bad magic)")));
}

TEST_F(BadModelFile, NewerVersionIsRefused) {
  std::string bytes = model_;
  const std::uint32_t version = 2;
  std::memcpy(&bytes[8], &version, sizeof version);  // the header's version follows the 8-byte magic
  EXPECT_THAT([&] { open_policy(model_file(bytes)); },
              ThrowsMessage<Error>(HasSubstr("unsupported .rmap version 2 (this reader reads version 1)")));
}

TEST_F(BadModelFile, TrailingBytesAreRefused) {
  EXPECT_THAT([&] { open_policy(model_file(model_ + "junk")); },
              ThrowsMessage<Error>(HasSubstr("4 bytes of unexpected data after the tensor data")));
}

TEST_F(BadModelFile, FlippedTensorByteFailsItsChecksum) {
  std::string bytes = model_;
  io::detail::RmapHeader header;
  std::memcpy(&header, bytes.data(), sizeof header);
  bytes[header.data_offset + 5] = char(bytes[header.data_offset + 5] ^ 0x40);  // inside the first tensor
  const io::Weights weights = io::Weights::open(model_file(bytes));
  EXPECT_THAT([&] { weights.verify_checksums(); }, ThrowsMessage<Error>(HasSubstr("fails its checksum")));
}

TEST_F(BadModelFile, TensorOfTheWrongShapeIsNamed) {
  const std::string path = rewritten([](nlohmann::json&, std::vector<Entry>& entries) {
    Entry& e = entries.front();
    std::int64_t numel = 1;
    for (std::int64_t d : e.shape) numel *= d;
    e.shape = {numel, 1};
  });
  EXPECT_THAT([&] { open_policy(path); }, ThrowsMessage<Error>(HasSubstr("has shape")));
}

TEST_F(BadModelFile, MissingTensorIsNamed) {
  std::string name;
  const std::string path = rewritten([&](nlohmann::json&, std::vector<Entry>& entries) {
    name = entries.back().name;
    entries.pop_back();
  });
  EXPECT_THAT([&] { open_policy(path); }, ThrowsMessage<Error>(HasSubstr("the model needs tensor '" + name + "'")));
}

TEST_F(BadModelFile, UnusedTensorIsNamed) {
  const std::string path = rewritten([](nlohmann::json&, std::vector<Entry>& entries) {
    entries.push_back({"stray.weight", entries.front().dtype, entries.front().shape, entries.front().data});
  });
  EXPECT_THAT([&] { open_policy(path); },
              ThrowsMessage<Error>(HasSubstr("tensor 'stray.weight' is not used by the model configuration")));
}

TEST_F(BadModelFile, MetadataWithoutAModelIsRefused) {
  const std::string path = rewritten([](nlohmann::json& metadata, std::vector<Entry>&) { metadata.erase("model"); });
  EXPECT_THAT([&] { open_policy(path); }, ThrowsMessage<Error>(HasSubstr("metadata has no \"model\" object")));
}

TEST_F(BadModelFile, RigOfAnotherImageSizeIsRefused) {
  const std::string path = rewritten([](nlohmann::json& metadata, std::vector<Entry>&) {
    metadata["model"]["rig"]["image_size"] = {32, 32};
  });
  EXPECT_THAT([&] { open_policy(path); }, ThrowsMessage<Error>(HasSubstr("differs from the model's 28x28")));
}

TEST_F(BadModelFile, ThreadCountZeroIsRefused) {
  PolicyOptions options;
  options.threads = 0;
  EXPECT_THAT([&] { Policy(small_golden("model.rmap"), options); },
              ThrowsMessage<Error>(HasSubstr("thread count must be at least 1, got 0")));
}

// ---- camera frames and the views made from them -------------------------------------------------

// Views own their Mats: a copy taken before the next build() that reuses the buffers.
std::vector<geometry::RenderedView> cloned(const std::vector<geometry::RenderedView>& views) {
  std::vector<geometry::RenderedView> out = views;
  for (geometry::RenderedView& v : out)
    v.rgb = v.rgb.clone(), v.pointmap = v.pointmap.clone(), v.valid = v.valid.clone();
  return out;
}

class BadFrames : public ::testing::Test {
 public:
  BadFrames()
      : episode_(io::load_episode(small_golden("episode.json"))),
        loaded_(io::load_frame(episode_, 0)),
        builder_(io::load_rig(small_golden("rig.json"))) {}

  // Camera c of frame 0 with float32 depth in metres, `edit` applied to it.
  geometry::RgbdFrame float_depth_camera(std::size_t c, const std::function<void(cv::Mat&)>& edit) {
    const geometry::RgbdFrame& original = loaded_.cameras[c];
    cv::Mat depth;
    loaded_.depth[c].convertTo(depth, CV_32F, original.depth.depth_scale);
    edit(depth);
    depths_.push_back(depth);
    return geometry::RgbdFrame::from_mats(original.name, loaded_.color[c], original.color.order, depths_.back(), 1.0,
                                          original.intrinsics, original.world_from_camera);
  }
  std::vector<geometry::RgbdFrame> float_depth_cameras(const std::function<void(cv::Mat&)>& edit) {
    std::vector<geometry::RgbdFrame> cameras;
    for (std::size_t c = 0; c < loaded_.cameras.size(); ++c) cameras.push_back(float_depth_camera(c, edit));
    return cameras;
  }
  static bool all_views_empty(const std::vector<geometry::RenderedView>& views) {
    for (const geometry::RenderedView& view : views) {
      if (cv::countNonZero(view.valid) != 0 || cv::countNonZero(view.rgb.reshape(1)) != 0) return false;
    }
    return true;
  }
  static bool same_views(const std::vector<geometry::RenderedView>& a, const std::vector<geometry::RenderedView>& b) {
    for (std::size_t v = 0; v < a.size(); ++v) {
      if (cv::norm(a[v].rgb, b[v].rgb, cv::NORM_INF) != 0 || cv::norm(a[v].pointmap, b[v].pointmap, cv::NORM_INF) != 0)
        return false;
    }
    return true;
  }

  io::Episode episode_;
  io::LoadedFrame loaded_;
  geometry::ObservationBuilder builder_;
  std::list<cv::Mat> depths_;  // the frames' depth images; a list keeps them in place
};

// Pixels 0, 3, 6, ... of every row get `bad`; the rest keep their depth.
void spoil_every_third_pixel(cv::Mat& depth, float bad) {
  for (int r = 0; r < depth.rows; ++r) {
    for (int x = 0; x < depth.cols; x += 3) depth.at<float>(r, x) = bad;
  }
}

void expect_bad_depth_is_no_depth(BadFrames& t, float bad) {
  const std::vector<geometry::RenderedView> zero =
      cloned(t.builder_.build(t.float_depth_cameras([](cv::Mat& d) { spoil_every_third_pixel(d, 0.0f); })));
  const std::vector<geometry::RenderedView>& spoiled =
      t.builder_.build(t.float_depth_cameras([bad](cv::Mat& d) { spoil_every_third_pixel(d, bad); }));
  ASSERT_FALSE(BadFrames::all_views_empty(zero));
  EXPECT_TRUE(BadFrames::same_views(zero, spoiled)) << "depth " << bad;
}

TEST_F(BadFrames, NaNDepthPixelsAreDroppedLikeMissingDepth) { expect_bad_depth_is_no_depth(*this, kNaN); }
TEST_F(BadFrames, InfiniteDepthPixelsAreDroppedLikeMissingDepth) { expect_bad_depth_is_no_depth(*this, kInf); }
TEST_F(BadFrames, NegativeDepthPixelsAreDroppedLikeMissingDepth) { expect_bad_depth_is_no_depth(*this, -0.5f); }

TEST_F(BadFrames, AllNaNDepthGivesEmptyViews) {
  EXPECT_TRUE(all_views_empty(builder_.build(float_depth_cameras([](cv::Mat& d) { d.setTo(kNaN); }))));
  EXPECT_EQ(builder_.cloud().size(), 0u);
}

TEST_F(BadFrames, CloudCroppedAwayEntirelyGivesEmptyViews) {
  geometry::Rig rig = builder_.rig();
  rig.workspace = {{10, 10, 10}, {11, 11, 11}};  // nowhere near the table
  geometry::ObservationBuilder far(rig);
  EXPECT_TRUE(all_views_empty(far.build(loaded_.cameras)));
}

TEST_F(BadFrames, EmptyViewsStillGiveFiniteActions) {
  Policy policy(small_golden("model.rmap"), PolicyOptions{});
  const std::vector<geometry::RgbdFrame> cameras = float_depth_cameras([](cv::Mat& d) { d.setTo(0.0f); });
  policy.observe(cameras, loaded_.state.data(), loaded_.state.size());
  EXPECT_TRUE(all_views_empty(policy.last_views()));
  diffusion::GaussianNoise noise(7);
  for (float a : policy.predict(noise).trajectory) ASSERT_TRUE(std::isfinite(a));
}

TEST_F(BadFrames, FramesOfDifferentSizesFromStepToStepAreEachUsable) {
  const std::vector<geometry::RenderedView> full = cloned(builder_.build(loaded_.cameras));
  std::vector<cv::Mat> colors(loaded_.cameras.size()), depths(loaded_.cameras.size());
  std::vector<geometry::RgbdFrame> halves;
  for (std::size_t c = 0; c < loaded_.cameras.size(); ++c) {
    const geometry::RgbdFrame& original = loaded_.cameras[c];
    cv::resize(loaded_.color[c], colors[c], {}, 0.5, 0.5, cv::INTER_NEAREST);
    cv::resize(loaded_.depth[c], depths[c], {}, 0.5, 0.5, cv::INTER_NEAREST);
    geometry::PinholeIntrinsics k = original.intrinsics;
    k.fx *= 0.5, k.fy *= 0.5, k.cx = (k.cx + 0.5) * 0.5 - 0.5, k.cy = (k.cy + 0.5) * 0.5 - 0.5;
    halves.push_back(geometry::RgbdFrame::from_mats(original.name, colors[c], original.color.order, depths[c],
                                                    original.depth.depth_scale, k, original.world_from_camera));
  }
  const std::vector<geometry::RenderedView>& half = builder_.build(halves);
  for (std::size_t v = 0; v < half.size(); ++v) {
    // A quarter of the points over the same surfaces: most pixels of the full view are still covered.
    EXPECT_GT(cv::countNonZero(half[v].valid), cv::countNonZero(full[v].valid) / 2) << half[v].name;
  }
}

TEST_F(BadFrames, DepthAndColourOfDifferentSizesAreRefused) {
  const cv::Mat small_depth(10, 12, CV_16UC1, cv::Scalar(500));
  const geometry::RgbdFrame& c = loaded_.cameras[0];
  EXPECT_THAT([&] { geometry::RgbdFrame::from_mats("cam", loaded_.color[0], c.color.order, small_depth, 0.001,
                                                   c.intrinsics, c.world_from_camera); },
              ThrowsMessage<Error>(HasSubstr("cam: depth is 12x10, colour is 320x240")));
}

void expect_intrinsics_refused(const BadFrames& t, const std::function<void(geometry::PinholeIntrinsics&)>& edit,
                               const std::string& message) {
  const geometry::RgbdFrame& c = t.loaded_.cameras[0];
  geometry::PinholeIntrinsics k = c.intrinsics;
  edit(k);
  EXPECT_THAT([&] { geometry::RgbdFrame::from_mats("cam", t.loaded_.color[0], c.color.order, t.loaded_.depth[0], 0.001,
                                                   k, c.world_from_camera); },
              ThrowsMessage<Error>(HasSubstr(message)));
}

TEST_F(BadFrames, ZeroFocalLengthIsRefused) {
  expect_intrinsics_refused(*this, [](auto& k) { k.fx = 0; }, "focal lengths must be positive and finite, got fx=0");
}
TEST_F(BadFrames, NaNFocalLengthIsRefused) {
  expect_intrinsics_refused(*this, [](auto& k) { k.fy = std::nan(""); }, "focal lengths must be positive and finite");
}
TEST_F(BadFrames, InfinitePrincipalPointIsRefused) {
  expect_intrinsics_refused(*this, [](auto& k) { k.cx = HUGE_VAL; }, "principal point must be finite");
}

TEST_F(BadFrames, ZeroDepthScaleIsRefused) {
  const geometry::RgbdFrame& c = loaded_.cameras[0];
  EXPECT_THAT([&] { geometry::RgbdFrame::from_mats("cam", loaded_.color[0], c.color.order, loaded_.depth[0], 0.0,
                                                   c.intrinsics, c.world_from_camera); },
              ThrowsMessage<Error>(HasSubstr("depth_scale must be positive and finite, got 0")));
}

TEST_F(BadFrames, NonRigidPoseIsRefused) {
  const geometry::RgbdFrame& c = loaded_.cameras[0];
  Eigen::Isometry3d scaled = c.world_from_camera;
  scaled.linear() *= 2.0;
  EXPECT_THAT([&] { geometry::RgbdFrame::from_mats("cam", loaded_.color[0], c.color.order, loaded_.depth[0], 0.001,
                                                   c.intrinsics, scaled); },
              ThrowsMessage<Error>(HasSubstr("cam")));
}

TEST_F(BadFrames, StateOfTheWrongLengthIsRefused) {
  Policy policy(small_golden("model.rmap"), PolicyOptions{});
  std::vector<float> state = loaded_.state;
  state.push_back(0);
  EXPECT_THAT([&] { policy.observe(loaded_.cameras, state.data(), state.size()); },
              ThrowsMessage<Error>(HasSubstr("the state has 29 values, the model expects 28")));
}

TEST_F(BadFrames, NaNInTheStateIsRefused) {
  Policy policy(small_golden("model.rmap"), PolicyOptions{});
  std::vector<float> state = loaded_.state;
  state[3] = kNaN;
  EXPECT_THAT([&] { policy.observe(loaded_.cameras, state.data(), state.size()); },
              ThrowsMessage<Error>(HasSubstr("observe: state[3] is not finite")));
}

TEST_F(BadFrames, WrongNumberOfSuppliedViewsIsRefused) {
  Policy policy(small_golden("model.rmap"), PolicyOptions{});
  const std::vector<ViewImages> two(2, ViewImages{cv::Mat(28, 28, CV_8UC3), cv::Mat(28, 28, CV_32FC3)});
  EXPECT_THAT([&] { policy.observe_views(two, loaded_.state.data(), loaded_.state.size()); },
              ThrowsMessage<Error>(HasSubstr("observe_views: got 2 views, the rig has 3")));
}

TEST_F(BadFrames, SuppliedViewOfTheWrongTypeIsRefused) {
  Policy policy(small_golden("model.rmap"), PolicyOptions{});
  const std::vector<ViewImages> views(3, ViewImages{cv::Mat(28, 28, CV_8UC1), cv::Mat(28, 28, CV_32FC3)});
  EXPECT_THAT([&] { policy.observe_views(views, loaded_.state.data(), loaded_.state.size()); },
              ThrowsMessage<Error>(HasSubstr("rgb must be CV_8UC3 28x28")));
}

// ---- episode files and their images -------------------------------------------------------------

class BadEpisode : public ::testing::Test {
 protected:
  BadEpisode() : dir_(test::scratch_dir()) {}

  // The small golden episode with camera 0 of frame 0 reading `rgb` and `depth` instead.
  io::Episode episode_with_images(const std::string& rgb, const std::string& depth) const {
    io::Episode episode = io::load_episode(small_golden("episode.json"));
    if (!rgb.empty()) episode.frames[0].cameras[0].rgb = rgb;
    if (!depth.empty()) episode.frames[0].cameras[0].depth = depth;
    return episode;
  }
  std::string file(const std::string& name, const std::string& bytes) const {
    test::write_bytes(dir_ + "/" + name, bytes);
    return dir_ + "/" + name;
  }

  std::string dir_;
};

TEST_F(BadEpisode, MissingColourImageIsNamed) {
  const io::Episode episode = episode_with_images(dir_ + "/absent.png", "");
  EXPECT_THAT([&] { io::load_frame(episode, 0); }, ThrowsMessage<Error>(HasSubstr("absent.png does not exist")));
}

TEST_F(BadEpisode, UnreadableColourImageIsNamed) {
  const io::Episode episode = episode_with_images(file("garbage.png", "\x89PNG not really"), "");
  EXPECT_THAT([&] { io::load_frame(episode, 0); }, ThrowsMessage<Error>(HasSubstr("cannot read colour image")));
}

TEST_F(BadEpisode, UnreadableDepthImageIsNamed) {
  const io::Episode episode = episode_with_images("", file("garbage_depth.png", ""));
  EXPECT_THAT([&] { io::load_frame(episode, 0); }, ThrowsMessage<Error>(HasSubstr("cannot read depth image")));
}

TEST_F(BadEpisode, EightBitDepthImageIsRefused) {
  const std::string path = dir_ + "/depth8.png";
  cv::imwrite(path, cv::Mat(240, 320, CV_8UC1, cv::Scalar(9)));
  const io::Episode episode = episode_with_images("", path);
  EXPECT_THAT([&] { io::load_frame(episode, 0); },
              ThrowsMessage<Error>(HasSubstr("must be a 16-bit single-channel PNG")));
}

TEST_F(BadEpisode, MalformedJsonIsRefused) {
  const std::string path = file("episode.json", "{\"frames\": [");
  EXPECT_THAT([&] { io::load_episode(path); }, ThrowsMessage<Error>(HasSubstr("episode.json: malformed JSON")));
}

TEST_F(BadEpisode, FramesWithDifferentStateLengthsAreRefused) {
  nlohmann::json json = io::read_json_file(small_golden("episode.json"));
  json["frames"][1]["state"].erase(0);
  EXPECT_THAT([&] { io::episode_from_json(json, "e.json"); },
              ThrowsMessage<Error>(HasSubstr("e.json: frames[1].state: has 27 values, frame 0 has 28")));
}

TEST_F(BadEpisode, NonFiniteIntrinsicsInTheFileAreRefused) {
  nlohmann::json json = io::read_json_file(small_golden("episode.json"));
  json["frames"][0]["cameras"][0]["K"][0][0] = 0.0;
  EXPECT_THAT([&] { io::episode_from_json(json, "e.json"); },
              ThrowsMessage<Error>(HasSubstr("e.json: frames[0].cameras[0].K: expected [[fx, 0, cx]")));
}

// ---- noise draws and the actions sampled from them ----------------------------------------------

void expect_noise_file_refused(float bad, const std::string& shown) {
  const std::string path = test::small_noise_with(bad, test::scratch_dir());
  EXPECT_THAT([&] { diffusion::RecordedNoise::from_file(path, 16, 14); },
              ThrowsMessage<Error>(HasSubstr(test::small_noise_refusal(path, shown))));
}

TEST(BadNoise, NaNDrawInARecordedFileIsRefusedWithItsPosition) { expect_noise_file_refused(kNaN, "nan"); }
TEST(BadNoise, InfiniteDrawInARecordedFileIsRefusedWithItsPosition) { expect_noise_file_refused(-kInf, "-inf"); }

// A caller's own source is not checked as it draws: predict's check of the actions stops its NaNs.
class NaNNoise final : public diffusion::NoiseSource {
 public:
  void draw(float* out, std::size_t n) override { std::fill(out, out + n, kNaN); }
};

// `policy` after observing the small episode's frame 0.
Policy& observed_first_frame(Policy& policy) {
  const io::Episode episode = io::load_episode(small_golden("episode.json"));
  const io::LoadedFrame frame = io::load_frame(episode, 0);
  policy.observe(frame.cameras, frame.state.data(), frame.state.size());
  return policy;
}

TEST(BadNoise, NaNDrawsFromTheCallersSourceGiveNoActionsButAnError) {
  Policy policy(small_golden("model.rmap"), PolicyOptions{});
  NaNNoise noise;
  EXPECT_THAT([&] { observed_first_frame(policy).predict(noise); },
              ThrowsMessage<Error>(HasSubstr("predict: the sampled action at horizon row 0, dimension 0 is nan")));
}

// The loader takes any non-zero scale; one this small sends dimension 3 past the float range.
TEST_F(BadModelFile, ActionScaleThatOverflowsUnnormalisingIsRefusedByPredictAtItsDimension) {
  const std::string path = rewritten([](nlohmann::json& metadata, std::vector<Entry>&) {
    metadata["model"]["normalizer"]["action"]["scale"][3] = std::numeric_limits<float>::denorm_min();
  });
  Policy policy(path, PolicyOptions{});
  diffusion::GaussianNoise noise(0);
  EXPECT_THAT([&] { observed_first_frame(policy).predict(noise); },
              ThrowsMessage<Error>(HasSubstr("predict: the sampled action at horizon row 0, dimension 3 is ")));
}

// ---- virtual cameras and rigs -------------------------------------------------------------------

TEST(BadVirtualCamera, LookAtEqualToPositionIsRefused) {
  const Eigen::Vector3d p(0.1, 0.2, 0.3);
  EXPECT_THAT([&] { geometry::VirtualCamera::look_at(p, p, Eigen::Vector3d::UnitZ(), 37, 28, 28); },
              ThrowsMessage<Error>(HasSubstr("lookat must differ from position")));
}

TEST(BadVirtualCamera, UpParallelToTheViewFallsBackToTheYAxis) {
  const auto camera = geometry::VirtualCamera::look_at({0, 0, 0}, {0, 0, 2}, {0, 0, 5}, 37, 28, 28);
  EXPECT_EQ(camera.right, Eigen::Vector3d(-1, 0, 0));  // forward x (0, 1, 0)
  EXPECT_EQ(camera.up, Eigen::Vector3d(0, 1, 0));
}

TEST(BadVirtualCamera, UpAndViewBothAlongTheYAxisAreRefused) {
  EXPECT_THAT([&] { geometry::VirtualCamera::look_at({0, 0, 0}, {0, 3, 0}, {0, -1, 0}, 37, 28, 28); },
              ThrowsMessage<Error>(HasSubstr("up is parallel to the viewing direction, and so is the fallback")));
}

TEST(BadVirtualCamera, ZeroFieldOfViewIsRefused) {
  EXPECT_THAT([&] { geometry::VirtualCamera::look_at({0, 0, 0}, {0, 0, 1}, {0, 1, 0}, 0, 28, 28); },
              ThrowsMessage<Error>(HasSubstr("fov must be in (0, 180) degrees, got 0")));
}

TEST(BadVirtualCamera, NaNFieldOfViewIsRefused) {
  EXPECT_THAT([&] { geometry::VirtualCamera::look_at({0, 0, 0}, {0, 0, 1}, {0, 1, 0}, std::nan(""), 28, 28); },
              ThrowsMessage<Error>(HasSubstr("fov must be in (0, 180) degrees")));
}

TEST(BadVirtualCamera, NonFinitePositionIsRefused) {
  EXPECT_THAT([&] { geometry::VirtualCamera::look_at({HUGE_VAL, 0, 0}, {0, 0, 1}, {0, 1, 0}, 37, 28, 28); },
              ThrowsMessage<Error>(HasSubstr("position, lookat and up must be finite")));
}

TEST(BadVirtualCamera, CloudTooWideForTheSortKeyIsRefused) {
  geometry::PointCloud cloud;
  cloud.push_back(-3e38f, 0, 0, 1, 2, 3);
  cloud.push_back(3e38f, 1, 1, 1, 2, 3);
  geometry::VoxelGrid grid(0.005);
  geometry::VoxelCloud voxels;
  EXPECT_THAT([&] { grid.down_sample(cloud, voxels); },
              ThrowsMessage<Error>(HasSubstr("does not fit a 64-bit sort key")));
}

TEST(BadRig, ZeroVoxelSizeIsRefused) {
  nlohmann::json json = io::read_json_file(small_golden("rig.json"));
  json["voxel_size"] = 0;
  EXPECT_THAT([&] { io::rig_from_json(json, "rig.json"); },
              ThrowsMessage<Error>(HasSubstr("rig.json: voxel_size must be positive, got 0")));
}

TEST(BadRig, DuplicateViewNamesAreRefused) {
  nlohmann::json json = io::read_json_file(small_golden("rig.json"));
  json["views"][1]["name"] = json["views"][0]["name"];
  EXPECT_THAT([&] { io::rig_from_json(json, "rig.json"); }, ThrowsMessage<Error>(HasSubstr("appears twice")));
}

}  // namespace
}  // namespace remapdp
