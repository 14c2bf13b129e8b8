// The whole policy against the published ReMAP-DP code itself. tools/published/make_published_goldens.py
// ran the published modules (deployment wrapper, reprojection, encoders, U-Net, DDPM) and wrote
// tests/data/published/SIZE: its model config, whose weights `remapdp init-model --seed 7`
// regenerates (the CTest fixture), the published views of every sample-episode frame, the
// recorded noise, and each call's features and actions.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "../support/test_support.hpp"
#include "remapdp/diffusion/noise.hpp"
#include "remapdp/geometry/camera.hpp"
#include "remapdp/geometry/reprojection.hpp"
#include "remapdp/io/episode.hpp"
#include "remapdp/io/npy.hpp"
#include "remapdp/policy.hpp"

namespace remapdp {
namespace {

// Rounding only: the two sides run the same float32 arithmetic in different orders.
constexpr float kFeatureTolerance = 1e-4f;
constexpr float kActionTolerance = 1e-4f;

// From camera frames the views differ only where two voxels have exactly the same depth, which the
// published code orders by a platform-dependent sort (docs/published-semantics.md, "Depth ties"):
// bounds a few times the movement measured when these goldens were made.
struct ModelSize {
  std::string name;
  float feature_tolerance_from_frames, action_tolerance_from_frames;
};
// 28 x 28 views: a splat covers a large share of the picture, and ties 12-33% of the valid pixels.
const ModelSize kSmall{"small", 0.15f, 0.2f};
const ModelSize kPublished{"published", 5e-3f, 1e-2f};

class PublishedParity : public ::testing::TestWithParam<ModelSize> {
 protected:
  PublishedParity() : noise_(diffusion::RecordedNoise::from_file(golden("noise.npy"), 16, 14)) {
    std::ifstream calls(golden("calls.json"));
    calls_ = nlohmann::json::parse(calls).get<std::vector<std::vector<int>>>();
    PolicyOptions options;
    options.threads = 2;
    policy_.emplace(test::test_data("published/" + GetParam().name + "/model.rmap"), options);
  }

  std::string golden(const std::string& name) const {
    return test::source_path("tests/data/published/" + GetParam().name + "/" + name);
  }
  io::NpyArray frame_array(int frame, const std::string& key) const {
    return io::read_npy(golden("views/" + std::to_string(frame) + "/" + key + ".npy"));
  }

  // The published obs of `frame` as views in the rig's order, backed by `storage`.
  std::vector<ViewImages> published_views(int frame, std::vector<io::NpyArray>& storage) const {
    storage.clear();
    storage.reserve(2 * policy_->rig().views.size());
    std::vector<ViewImages> views;
    for (const geometry::RigView& view : policy_->rig().views) {
      storage.push_back(frame_array(frame, view.name + "_plane"));
      storage.push_back(frame_array(frame, "pmp_" + view.name + "_plane"));
      io::NpyArray& rgb = storage[storage.size() - 2];
      io::NpyArray& pmp = storage.back();
      const int h = static_cast<int>(rgb.shape[0]), w = static_cast<int>(rgb.shape[1]);
      views.push_back({cv::Mat(h, w, CV_8UC3, rgb.bytes.data()), cv::Mat(h, w, CV_32FC3, pmp.bytes.data())});
    }
    return views;
  }
  std::vector<float> state(int frame) const {
    const std::string name = golden("views/" + std::to_string(frame) + "/agent_pos.npy");
    return io::read_npy(name).to_vector<float>(name);
  }

  const ActionChunk& predict() {
    noise_.rewind();  // every published call started from the same draws
    return policy_->predict(noise_);
  }
  std::vector<float> history_features() const {
    std::vector<float> out;
    for (int i = 0; i < policy_->n_obs_steps(); ++i) {
      const float* f = policy_->history_feature(static_cast<std::size_t>(i));
      out.insert(out.end(), f, f + policy_->feature_dim());
    }
    return out;
  }
  float difference(const std::vector<float>& ours, const std::string& name) const {
    const std::vector<float> published = io::read_npy(golden(name)).to_vector<float>(golden(name));
    EXPECT_EQ(ours.size(), published.size()) << name;
    if (ours.size() != published.size()) return INFINITY;
    return test::max_abs_difference(ours.data(), published.data(), ours.size());
  }

  diffusion::RecordedNoise noise_;
  std::vector<std::vector<int>> calls_;
  std::optional<Policy> policy_;
};

TEST_P(PublishedParity, PublishedViewsGiveThePublishedFeaturesAndActions) {
  std::vector<io::NpyArray> storage;
  for (std::size_t call = 0; call < calls_.size(); ++call) {
    policy_->reset();
    for (int frame : calls_[call]) {
      const std::vector<float> s = state(frame);
      policy_->observe_views(published_views(frame, storage), s.data(), s.size());
    }
    const ActionChunk& chunk = predict();
    const std::string prefix = "call_" + std::to_string(call);
    EXPECT_LE(difference(history_features(), prefix + "_features.npy"), kFeatureTolerance) << prefix;
    EXPECT_LE(difference(chunk.executed, prefix + "_action.npy"), kActionTolerance) << prefix;
    EXPECT_LE(difference(chunk.trajectory, prefix + "_horizon.npy"), kActionTolerance) << prefix;
  }
}

// Pixels whose colour or point differs from the published view, and how many of them are not depth
// ties: there the published point's depth in the view differs from our winner's.
struct ViewDifference {
  std::size_t valid = 0, differing = 0, not_ties = 0;
};

ViewDifference compare_view(const geometry::RenderedView& ours, const geometry::VirtualCamera& camera,
                            const io::NpyArray& rgb, const io::NpyArray& pmp) {
  const auto* published_rgb = reinterpret_cast<const std::uint8_t*>(rgb.bytes.data());
  const auto* published_pmp = reinterpret_cast<const float*>(pmp.bytes.data());
  ViewDifference d;
  for (int y = 0; y < ours.rgb.rows; ++y) {
    for (int x = 0; x < ours.rgb.cols; ++x) {
      const std::size_t at = 3 * static_cast<std::size_t>(y * ours.rgb.cols + x);
      const std::uint8_t* c = ours.rgb.ptr<std::uint8_t>(y) + 3 * x;
      const float* p = ours.pointmap.ptr<float>(y) + 3 * x;
      const float* q = published_pmp + at;
      const bool published_valid = q[0] != 0 || q[1] != 0 || q[2] != 0;
      d.valid += published_valid;
      if (std::equal(c, c + 3, published_rgb + at) && std::equal(p, p + 3, q)) continue;
      ++d.differing;
      const bool ours_valid = ours.valid.at<std::uint8_t>(y, x) != 0;
      const double published_depth = camera.to_camera(Eigen::Vector3d(q[0], q[1], q[2])).z();
      // The points are float32 roundings of the voxel means, so equal depths agree to 1e-6 m.
      if (!ours_valid || !published_valid || std::fabs(published_depth - ours.depth.at<float>(y, x)) > 1e-5) {
        ++d.not_ties;
      }
    }
  }
  return d;
}

TEST_P(PublishedParity, CameraFramesGiveThePublishedViewsOutsideDepthTies) {
  const io::Episode episode = io::load_episode(test::source_path("examples/data/sample_episode/episode.json"));
  const geometry::Rig& rig = policy_->rig();
  for (std::size_t frame = 0; frame < episode.frames.size(); ++frame) {
    const io::LoadedFrame loaded = io::load_frame(episode, frame);
    policy_->observe(loaded.cameras, loaded.state.data(), loaded.state.size());
    for (std::size_t v = 0; v < rig.views.size(); ++v) {
      const geometry::RigView& view = rig.views[v];
      const auto camera = geometry::VirtualCamera::look_at(view.position, view.lookat, view.up, rig.fov_deg,
                                                           rig.width, rig.height);
      const int f = static_cast<int>(frame);
      const ViewDifference d = compare_view(policy_->last_views()[v], camera, frame_array(f, view.name + "_plane"),
                                            frame_array(f, "pmp_" + view.name + "_plane"));
      // Printed for docs/published-semantics.md's "Depth ties" table (ctest -V shows it).
      std::printf("frame %zu view %s: %zu of %zu valid pixels differ, %zu of them not depth ties\n", frame,
                  view.name.c_str(), d.differing, d.valid, d.not_ties);
      EXPECT_EQ(d.not_ties, 0u) << "frame " << frame << " view " << view.name;
    }
  }
}

TEST_P(PublishedParity, CameraFramesGiveThePublishedFeaturesAndActionsUpToDepthTies) {
  const io::Episode episode = io::load_episode(test::source_path("examples/data/sample_episode/episode.json"));
  for (std::size_t call = 0; call < calls_.size(); ++call) {
    policy_->reset();
    for (int frame : calls_[call]) {
      const io::LoadedFrame loaded = io::load_frame(episode, static_cast<std::size_t>(frame));
      policy_->observe(loaded.cameras, loaded.state.data(), loaded.state.size());
    }
    const ActionChunk& chunk = predict();
    const std::string prefix = "call_" + std::to_string(call);
    const float features = difference(history_features(), prefix + "_features.npy");
    const float actions = difference(chunk.executed, prefix + "_action.npy");
    std::printf("%s: features differ by up to %.3g, actions by up to %.3g\n", prefix.c_str(), features, actions);
    EXPECT_LE(features, GetParam().feature_tolerance_from_frames) << prefix;
    EXPECT_LE(actions, GetParam().action_tolerance_from_frames) << prefix;
  }
}

// The published dataset class's training samples of episode 1 of a ReplayBuffer the published code
// wrote (zarr-python, blosc), through the published predict_action, 100 recorded draws a step.
TEST(PublishedReplay, ReplayGivesThePublishedActionsOfEveryTrainingSample) {
  const std::string data = test::source_path("tests/data/published/small/");
  const std::string out = test::test_data("published/small/replay_actions.npy");
  const test::CliResult result = test::run_cli_interleaved(
      "replay --model " + test::test_data("published/small/model.rmap") + " --dataset " + data + "replay.zarr" +
      " --episode-index 1 --from 0 --control-steps 3 --threads 2 --noise " + data + "replay_noise.npy --out " + out);
  ASSERT_EQ(result.status, 0) << result.output;
  const std::vector<float> ours = io::read_npy(out).to_vector<float>(out);
  const std::vector<float> published =
      io::read_npy(data + "replay_actions.npy").to_vector<float>(data + "replay_actions.npy");
  ASSERT_EQ(ours.size(), published.size());
  EXPECT_LE(test::max_abs_difference(ours.data(), published.data(), ours.size()), kActionTolerance);
}

INSTANTIATE_TEST_SUITE_P(Sizes, PublishedParity, ::testing::Values(kSmall, kPublished),
                         [](const ::testing::TestParamInfo<ModelSize>& info) { return info.param.name; });

}  // namespace
}  // namespace remapdp
