// The whole policy against the PyTorch reference (tests/policy/make_policy_goldens.py): the same
// frames, the same noise draws -> the same actions, features and horizon.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "../support/test_support.hpp"
#include "remapdp/core/isa.hpp"
#include "remapdp/diffusion/noise.hpp"
#include "remapdp/io/episode.hpp"
#include "remapdp/io/npy.hpp"
#include "remapdp/nn/kernels/packed_matrix.hpp"
#include "remapdp/policy.hpp"

namespace remapdp {
namespace {

using ::testing::HasSubstr;

std::string golden(const std::string& name) { return test::test_data("policy/small/" + name); }

// Max abs difference within `tolerance` x max(1, scale of the reference).
void expect_close(const std::vector<float>& ours, const std::string& golden_file, float tolerance) {
  const std::vector<float> reference = io::read_npy(golden_file).to_vector<float>(golden_file);
  ASSERT_EQ(ours.size(), reference.size()) << golden_file;
  const float scale = std::max(1.0f, test::max_abs(reference.data(), reference.size()));
  EXPECT_LE(test::max_abs_difference(ours.data(), reference.data(), ours.size()), tolerance * scale) << golden_file;
}

std::vector<float> history_features(const Policy& policy) {
  std::vector<float> out;
  for (int i = 0; i < policy.n_obs_steps(); ++i) {
    const float* f = policy.history_feature(static_cast<std::size_t>(i));
    out.insert(out.end(), f, f + policy.feature_dim());
  }
  return out;
}

class PolicyParity : public ::testing::Test {
 protected:
  PolicyParity()
      : episode_(io::load_episode(golden("episode.json"))),
        noise_(diffusion::RecordedNoise::from_file(golden("noise.npy"), 16, 14)) {
    PolicyOptions options;
    options.threads = 2;
    policy_.emplace(golden("model.rmap"), options);
  }

  void observe(std::size_t frame) {
    const io::LoadedFrame loaded = io::load_frame(episode_, frame);
    policy_->observe(loaded.cameras, loaded.state.data(), loaded.state.size());
  }
  const ActionChunk& predict(const SamplerOptions& options = {}) {
    noise_.rewind();  // every reference call starts from the same draws
    return policy_->predict(noise_, options);
  }
  void expect_call(int call, const ActionChunk& chunk) {
    const std::string prefix = "call_" + std::to_string(call);
    expect_close(history_features(*policy_), golden(prefix + "_features.npy"), 1e-4f);
    expect_close(chunk.executed, golden(prefix + "_action.npy"), 1e-4f);
    expect_close(chunk.trajectory, golden(prefix + "_horizon.npy"), 1e-4f);
  }

  io::Episode episode_;
  diffusion::RecordedNoise noise_;
  std::optional<Policy> policy_;
};

TEST_F(PolicyParity, ControlLoopMatchesReferenceAtEveryCall) {
  for (int call = 0; call < 3; ++call) {
    observe(static_cast<std::size_t>(call));
    expect_call(call, predict());
  }
}

TEST_F(PolicyParity, FirstCallRepeatsTheOnlyFrame) {
  observe(0);
  EXPECT_EQ(std::vector<float>(policy_->history_feature(0), policy_->history_feature(0) + policy_->feature_dim()),
            std::vector<float>(policy_->history_feature(1), policy_->history_feature(1) + policy_->feature_dim()));
}

TEST_F(PolicyParity, ResetStartsANewHistory) {
  observe(2);
  observe(0);
  policy_->reset();
  observe(0);
  expect_call(0, predict());
}


// Views of episode frame `frame` as the reference made them; `rgb_stem` picks other rgb images.
std::vector<ViewImages> golden_views(int frame, std::vector<io::NpyArray>& storage, const std::string& rgb_stem = "") {
  std::vector<ViewImages> views;
  storage.clear();
  storage.reserve(6);
  for (const std::string name : {"xy", "xz", "yz"}) {
    const std::string stem = golden("views_f" + std::to_string(frame) + "_" + name);
    storage.push_back(io::read_npy(rgb_stem.empty() ? stem + "_rgb.npy" : golden(rgb_stem + name + "_rgb.npy")));
    storage.push_back(io::read_npy(stem + "_pointmap.npy"));
    io::NpyArray& rgb = storage[storage.size() - 2];
    io::NpyArray& pmp = storage.back();
    const int h = static_cast<int>(rgb.shape[0]), w = static_cast<int>(rgb.shape[1]);
    views.push_back({cv::Mat(h, w, CV_8UC3, rgb.bytes.data()), cv::Mat(h, w, CV_32FC3, pmp.bytes.data())});
  }
  return views;
}

// The published code takes the RGB chain's "max > 1" decisions over both frames of a batch; here
// a dark first frame stays below 1 alone, and a bright second frame flips the decision.
TEST_F(PolicyParity, CachedFrameIsReencodedWhenTheBatchDecisionFlips) {
  PolicyOptions options;
  options.threads = 2;
  Policy policy(golden("decisions_model.rmap"), options);
  std::vector<io::NpyArray> storage;
  const auto& states = episode_.frames;
  policy.observe_views(golden_views(0, storage, "views_dark_"), states[0].state.data(), states[0].state.size());
  noise_.rewind();
  const std::vector<float> first = policy.predict(noise_).trajectory;
  expect_close(first, golden("decisions_call_0_horizon.npy"), 1e-4f);

  policy.observe_views(golden_views(1, storage), states[1].state.data(), states[1].state.size());
  EXPECT_EQ(policy.timings().frames_reencoded, 1);
  noise_.rewind();
  const ActionChunk& second = policy.predict(noise_);
  expect_close(history_features(policy), golden("decisions_call_1_features.npy"), 1e-4f);
  expect_close(second.trajectory, golden("decisions_call_1_horizon.npy"), 1e-4f);
}

TEST_F(PolicyParity, SuppliedViewsGiveTheSameActions) {
  std::vector<io::NpyArray> storage;
  for (int call = 0; call < 3; ++call) {
    const std::vector<float>& state = episode_.frames[static_cast<std::size_t>(call)].state;
    policy_->observe_views(golden_views(call, storage), state.data(), state.size());
    expect_call(call, predict());
  }
}

TEST_F(PolicyParity, DdimTenStepsMatchesReference) {
  observe(1);
  observe(2);
  SamplerOptions ddim;
  ddim.kind = SamplerKind::kDdim;
  ddim.steps = 10;
  const ActionChunk& chunk = predict(ddim);
  expect_close(chunk.executed, golden("ddim10_action.npy"), 1e-4f);
  expect_close(chunk.trajectory, golden("ddim10_horizon.npy"), 1e-4f);
}

// Fast mode (`weights` and DDIM-10) against the float32 reference: the largest error of each action
// dimension over the horizon, in normalised units (action * scale + offset with the model's action
// normaliser, where every dimension spans about [-1, 1]), so that no dimension hides under another's.
std::vector<float> fast_mode_error_per_dimension(nn::WeightFormat weights, const io::Episode& episode,
                                                 diffusion::RecordedNoise& noise) {
  PolicyOptions options;
  options.threads = 2;
  options.weights = weights;
  Policy policy(golden("model.rmap"), options);
  for (std::size_t f : {1, 2}) {
    const io::LoadedFrame loaded = io::load_frame(episode, f);
    policy.observe(loaded.cameras, loaded.state.data(), loaded.state.size());
  }
  SamplerOptions ddim;
  ddim.kind = SamplerKind::kDdim;
  ddim.steps = 10;
  noise.rewind();
  const std::vector<float>& ours = policy.predict(noise, ddim).trajectory;
  const std::string file = golden("ddim10_horizon.npy");
  const std::vector<float> reference = io::read_npy(file).to_vector<float>(file);
  const auto scale = policy.model_config().at("normalizer").at("action").at("scale").get<std::vector<float>>();
  EXPECT_EQ(ours.size(), reference.size()) << file;
  std::vector<float> error(scale.size(), 0.0f);
  for (std::size_t i = 0; i < std::min(ours.size(), reference.size()); ++i) {
    const std::size_t d = i % scale.size();
    error[d] = std::max(error[d], std::fabs((ours[i] - reference[i]) * scale[d]));  // the offsets cancel
  }
  return error;
}

void expect_every_dimension_within(const std::vector<float>& error, float tolerance) {
  for (std::size_t d = 0; d < error.size(); ++d) EXPECT_LE(error[d], tolerance) << "action dimension " << d;
}

TEST_F(PolicyParity, FastModeWithBf16WeightsStaysNearTheReferenceInEveryDimension) {
  // Three times the worst dimension's error when this bound was set (its commit has the figures).
  expect_every_dimension_within(fast_mode_error_per_dimension(nn::WeightFormat::kBF16, episode_, noise_), 0.15f);
}

TEST_F(PolicyParity, FastModeWithBf16DotStaysNearTheReferenceInEveryDimension) {
  if (!nn::weight_format_supported(nn::WeightFormat::kBF16Dot, cpu_features().best_isa())) {
    GTEST_SKIP() << "no AVX512-BF16";
  }
  // Three times the worst dimension's error when this bound was set, as for bf16.
  expect_every_dimension_within(fast_mode_error_per_dimension(nn::WeightFormat::kBF16Dot, episode_, noise_), 0.18f);
}

TEST_F(PolicyParity, SameInputsGiveBitIdenticalActionsForAnyThreadCount) {
  observe(1);
  observe(2);
  const std::vector<float> reference = predict().trajectory;
  for (int threads : {1, 3}) {
    PolicyOptions options;
    options.threads = threads;
    Policy other(golden("model.rmap"), options);
    for (std::size_t f : {1, 2}) {
      const io::LoadedFrame loaded = io::load_frame(episode_, f);
      other.observe(loaded.cameras, loaded.state.data(), loaded.state.size());
    }
    noise_.rewind();
    EXPECT_EQ(other.predict(noise_).trajectory, reference) << threads << " threads";
  }
}

// warm_up runs and forgets whole steps: afterwards the history is empty and the same calls give
// the same bits as on a fresh policy.
TEST_F(PolicyParity, WarmUpLeavesNoTrace) {
  PolicyOptions options;
  options.threads = 2;
  Policy warmed(golden("model.rmap"), options);
  SamplerOptions ddim;
  ddim.kind = SamplerKind::kDdim;
  warmed.warm_up(io::load_frame(episode_, 2).cameras, ddim);
  EXPECT_THAT([&] { warmed.predict(noise_); }, ::testing::ThrowsMessage<Error>(HasSubstr("no frame observed")));
  for (std::size_t f : {0, 1}) {
    const io::LoadedFrame loaded = io::load_frame(episode_, f);
    warmed.observe(loaded.cameras, loaded.state.data(), loaded.state.size());
    observe(f);
    noise_.rewind();
    const std::vector<float> expected = warmed.predict(noise_).trajectory;
    EXPECT_EQ(predict().trajectory, expected) << "frame " << f;
    EXPECT_EQ(history_features(warmed), history_features(*policy_)) << "frame " << f;
  }
}

TEST_F(PolicyParity, PredictBeforeAnyFrameIsRefused) {
  EXPECT_THAT([&] { predict(); }, ::testing::ThrowsMessage<Error>(HasSubstr("no frame observed")));
}

TEST_F(PolicyParity, StateOfTheWrongLengthIsRefused) {
  const io::LoadedFrame loaded = io::load_frame(episode_, 0);
  EXPECT_THAT([&] { policy_->observe(loaded.cameras, loaded.state.data(), 27); },
              ::testing::ThrowsMessage<Error>(HasSubstr("the state has 27 values, the model expects 28")));
}

TEST_F(PolicyParity, DdimStepsOutsideTheTrainedRangeAreRefused) {
  observe(0);
  SamplerOptions ddim;
  ddim.kind = SamplerKind::kDdim;
  ddim.steps = 0;
  EXPECT_THAT([&] { predict(ddim); }, ::testing::ThrowsMessage<Error>(HasSubstr("DDIM steps must be in [1, 100]")));
}

TEST_F(PolicyParity, ThreadCountZeroIsRefused) {
  PolicyOptions options;
  options.threads = 0;
  EXPECT_THAT([&] { Policy(golden("model.rmap"), options); },
              ::testing::ThrowsMessage<Error>(HasSubstr("thread count must be at least 1")));
}

}  // namespace
}  // namespace remapdp
