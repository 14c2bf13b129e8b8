// DINOv2, PointMap ViT, fusion, the RGB chain and the whole observation encoder against the
// PyTorch reference (golden data from make_encoder_goldens.py).
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <new>
#include <utility>

#include "nn_test_util.hpp"
#include "remapdp/nn/observation_encoder.hpp"

// Counts heap allocations while `counting` is set, to show encode calls never allocate.
static std::atomic<bool> counting{false};
static std::atomic<long> allocations{0};
void* operator new(std::size_t size) {
  if (counting) ++allocations;
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"  // malloc/free back the replaced operators
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
#pragma GCC diagnostic pop

namespace remapdp::nn {
namespace {

using test::Golden;
using test::scaled_max_diff;

constexpr double kParity = 1e-4;  // max abs difference relative to the output's scale

std::string case_dir(const std::string& name) { return test::test_data("nn_encoder/" + name + "/"); }
Golden golden(const std::string& c, const std::string& name) { return test::load(case_dir(c) + name + ".npy"); }

// Frame f's slice of a golden array with frames on the first axis.
const float* frame_of(const Golden& g, std::size_t f) { return g.values.data() + f * (g.values.size() / g.shape[0]); }
ConstMatrixRef frame_matrix(const Golden& g, std::size_t f) {
  return ConstMatrixRef(frame_of(g, f), g.shape[1], g.shape.back());
}

struct Case {
  std::string name;
  io::Weights weights;
  io::ModelConfig config;
  explicit Case(const std::string& n)
      : name(n),
        weights(io::Weights::open(case_dir(n) + "model.rmap")),
        config(io::ModelConfig::parse(weights.model_config())) {}
};

TEST(DinoV2, PublishedSizeMatchesPyTorch) {
  const Case c("published_view");
  const DinoV2 dino = load_dinov2(WeightLoader(c.weights, {}), "xy_plane", c.config);
  VitWorkspace ws(dino.shape(), PackingOptions{});
  const Golden image = golden(c.name, "view0_rgb_chain");
  const Golden want = golden(c.name, "view0_rgb_tokens");
  Tensor tokens{dino.shape().patches(), dino.shape().width};
  for (std::size_t f = 0; f < 2; ++f) {
    dino.forward(frame_of(image, f), tokens.matrix(), ws, Context{});
    Golden frame{std::vector<float>(frame_of(want, f), frame_of(want, f) + tokens.numel()), {}};
    EXPECT_LE(scaled_max_diff(tokens.matrix(), frame), kParity) << "frame " << f;
  }
}

TEST(PointMapViT, MatchesPyTorchPostNormEncoder) {
  const Case c("published_view");
  const WeightLoader loader(c.weights, {});
  const PointMapViT vit = load_pointmap_vit(loader, "pmp_xy_plane", c.config);
  VitWorkspace ws(vit.shape(), PackingOptions{});
  const Golden raw = golden(c.name, "pmp_xy_plane");
  const Golden want = golden(c.name, "view0_pointmap_tokens");
  const Normalizer norm = Normalizer::of(c.config.normalizer("pmp_xy_plane"));
  std::vector<float> image(raw.values.size() / 2);
  Tensor tokens{vit.shape().patches(), vit.shape().width};
  norm.apply_planes(frame_of(raw, 0), image.size() / 3, image.data());
  vit.forward(image.data(), tokens.matrix(), ws, Context{});
  Golden frame{std::vector<float>(frame_of(want, 0), frame_of(want, 0) + tokens.numel()), {}};
  EXPECT_LE(scaled_max_diff(tokens.matrix(), frame), kParity);
}

TEST(Fusion, MatchesPyTorchOnTheReferenceTokens) {
  const Case c("published_view");
  const WeightLoader loader(c.weights, {});
  const Golden rgb = golden(c.name, "view0_rgb_tokens");
  const Golden pmp = golden(c.name, "view0_pointmap_tokens");
  const Golden want = golden(c.name, "view0_fused");
  const Fusion fusion(loader, Fusion::shape_of(c.config.fusion, rgb.shape[1], rgb.shape[2], pmp.shape[1],
                                               pmp.shape[2]));
  FusionWorkspace ws(fusion.shape(), PackingOptions{});
  std::vector<float> feature(2 * fusion.width());
  for (std::size_t f = 0; f < 2; ++f)
    fusion.forward(frame_matrix(rgb, f), frame_matrix(pmp, f), feature.data() + f * fusion.width(), ws, Context{});
  EXPECT_LE(scaled_max_diff(ConstMatrixRef(feature.data(), 2, fusion.width()), want), kParity);
}

// A case's raw inputs (files `prefix`<key>.npy), keys in the encoder's order.
struct Inputs {
  std::vector<Golden> rgb, pointmaps, lowdim;
  Inputs(const std::string& c, const ObservationEncoder& enc, const std::string& prefix = "") {
    for (const auto& k : enc.rgb_keys()) rgb.push_back(golden(c, prefix + k));
    for (const auto& k : enc.pointmap_keys()) pointmaps.push_back(golden(c, prefix + k));
    for (const auto& k : enc.lowdim_keys()) lowdim.push_back(golden(c, prefix + k));
  }
  std::size_t frames() const { return rgb[0].shape[0]; }
  FrameObservation frame(std::size_t f) const {
    FrameObservation o;
    for (const Golden& g : rgb) o.rgb.push_back(frame_of(g, f));
    for (const Golden& g : pointmaps) o.pointmaps.push_back(frame_of(g, f));
    for (const Golden& g : lowdim) o.lowdim.push_back(frame_of(g, f));
    return o;
  }
  std::vector<FrameObservation> all() const {
    std::vector<FrameObservation> out;
    for (std::size_t f = 0; f < frames(); ++f) out.push_back(frame(f));
    return out;
  }
};

Tensor encode_batch(const Case& c, ThreadPool* pool = nullptr, const std::string& prefix = "") {
  ObservationEncoder enc(c.weights);
  const Inputs in(c.name, enc, prefix);
  Tensor features{in.frames(), enc.feature_dim()};
  enc.encode_batch(in.all(), features.matrix(), Context{pool});
  return features;
}

// Fused views and normalised low-dim columns compared separately, each against its own scale.
void expect_features_match(const Tensor& got, const Golden& want, std::size_t fused_width) {
  const std::size_t width = want.shape[1];
  for (auto [first, count] : {std::pair{std::size_t{0}, fused_width}, std::pair{fused_width, width - fused_width}}) {
    Golden part{{}, {want.shape[0], count}};
    for (std::size_t r = 0; r < want.shape[0]; ++r)
      part.values.insert(part.values.end(), want.values.begin() + r * width + first,
                         want.values.begin() + r * width + first + count);
    EXPECT_LE(scaled_max_diff(got.matrix().middle_cols(first, count), part), kParity) << "columns from " << first;
  }
}

TEST(ObservationEncoder, PublishedViewBatchMatchesPyTorch) {
  const Case c("published_view");
  expect_features_match(encode_batch(c), golden(c.name, "features"), 256);
}

TEST(ObservationEncoder, PublishedViewOnRealReprojectedViewsMatchesPyTorch) {
  const Case c("published_view");
  expect_features_match(encode_batch(c, nullptr, "real_"), golden(c.name, "real_features"), 256);
}

TEST(ObservationEncoder, ThreeViewsInSortedKeyOrderMatchPyTorch) {
  const Case c("three_views");
  const ObservationEncoder enc(c.weights);
  EXPECT_EQ(enc.rgb_keys(), (std::vector<std::string>{"xy_plane", "xz_plane", "yz_plane"}));
  EXPECT_EQ(enc.pointmap_keys(), (std::vector<std::string>{"pmp_xy_plane", "pmp_xz_plane", "pmp_yz_plane"}));
  EXPECT_EQ(enc.feature_dim(), 3u * 256u + 28u);
  expect_features_match(encode_batch(c), golden(c.name, "features"), 3 * 256);
}

TEST(ObservationEncoder, RgbChainIsBitExactWithPyTorch) {
  const Case c("three_views");
  ObservationEncoder enc(c.weights);
  const Inputs in(c.name, enc);
  for (std::size_t v = 0; v < enc.views(); ++v) {
    const WeightLoader loader(c.weights, {});
    const std::string prefix = "obs_encoder.key_model_map." + enc.rgb_keys()[v] + ".";
    const auto mean = loader.values(prefix + "mean", {1, 3, 1, 1});
    const auto std_ = loader.values(prefix + "std", {1, 3, 1, 1});
    const RgbChain chain(Normalizer::of(c.config.normalizer(enc.rgb_keys()[v])), {mean[0], mean[1], mean[2]},
                         {std_[0], std_[1], std_[2]});
    RgbStatistics batch;
    for (std::size_t f = 0; f < in.frames(); ++f)
      batch = batch.merged(chain.statistics(frame_of(in.rgb[v], f), enc.image_pixels()));
    const Golden want = golden(c.name, "view" + std::to_string(v) + "_rgb_chain");
    std::vector<float> got(want.values.size());
    const std::size_t per_frame = got.size() / in.frames();
    for (std::size_t f = 0; f < in.frames(); ++f)
      chain.apply(frame_of(in.rgb[v], f), enc.image_pixels(), batch.decisions(), got.data() + f * per_frame);
    EXPECT_EQ(std::memcmp(got.data(), want.values.data(), got.size() * sizeof(float)), 0) << "view " << v;
  }
}

TEST(ObservationEncoder, FramesEncodedOnceWithCombinedDecisionsEqualTheBatch) {
  const Case c("three_views");
  ObservationEncoder enc(c.weights);
  const Inputs in(c.name, enc);
  std::vector<RgbStatistics> combined(enc.views());
  std::vector<RgbStatistics> frame(enc.views());
  for (std::size_t f = 0; f < in.frames(); ++f) {
    enc.statistics(in.frame(f), frame.data());
    for (std::size_t v = 0; v < enc.views(); ++v) combined[v] = combined[v].merged(frame[v]);
  }
  std::vector<RgbDecisions> decisions;
  for (const RgbStatistics& s : combined) decisions.push_back(s.decisions());
  Tensor one_by_one{in.frames(), enc.feature_dim()};
  for (std::size_t f = 0; f < in.frames(); ++f)
    enc.encode_frame(in.frame(f), decisions.data(), one_by_one.matrix().row(f), Context{});
  const Tensor batch = encode_batch(c);
  EXPECT_EQ(std::memcmp(one_by_one.data(), batch.data(), batch.numel() * sizeof(float)), 0);
}

// 2 threads cut a view between them, 3 take a view each, 4 split every operation.
TEST(ObservationEncoder, FeaturesAreBitIdenticalForOneToFourThreads) {
  const Case c("three_views");
  const Tensor one = encode_batch(c);
  for (int threads : {2, 3, 4}) {
    ThreadPool pool(threads);
    const Tensor many = encode_batch(c, &pool);
    EXPECT_EQ(std::memcmp(one.data(), many.data(), one.numel() * sizeof(float)), 0) << threads << " threads";
  }
}

TEST(ObservationEncoder, EncodingAfterConstructionNeverTouchesTheHeap) {
  const Case c("three_views");
  for (WeightFormat format : {WeightFormat::kF32, WeightFormat::kBF16, WeightFormat::kBF16Dot}) {
    if (!weight_format_supported(format, cpu_features().best_isa())) continue;
    ObservationEncoder enc(c.weights, PackingOptions{cpu_features().best_isa(), format});
    const Inputs in(c.name, enc);
    const std::vector<FrameObservation> frames = in.all();
    Tensor features{in.frames(), enc.feature_dim()};
    ThreadPool pool(2);
    std::vector<RgbStatistics> stats(enc.views());
    const std::vector<RgbDecisions> decisions(enc.views());
    allocations = 0;
    counting = true;
    enc.encode_batch(frames, features.matrix(), Context{&pool});
    enc.statistics(frames[0], stats.data());
    enc.encode_frame(frames[0], decisions.data(), features.matrix().row(0), Context{});
    counting = false;
    EXPECT_EQ(allocations.load(), 0) << weight_format_name(format);
  }
}

// Fused-view columns of `format` against PyTorch's float32 features, on their own scale.
double bf16_feature_error(WeightFormat format) {
  const Case c("published_view");
  ObservationEncoder enc(c.weights, PackingOptions{cpu_features().best_isa(), format});
  const Inputs in(c.name, enc, "real_");
  Tensor features{in.frames(), enc.feature_dim()};
  enc.encode_batch(in.all(), features.matrix(), Context{});
  const Golden want = golden(c.name, "real_features");
  Golden fused{{}, {want.shape[0], 256}};
  for (std::size_t r = 0; r < want.shape[0]; ++r)
    fused.values.insert(fused.values.end(), want.values.begin() + r * want.shape[1],
                        want.values.begin() + r * want.shape[1] + 256);
  return scaled_max_diff(features.matrix().middle_cols(0, 256), fused);
}

TEST(ObservationEncoder, Bf16WeightsStayCloseToFloat32) {
  const double diff = bf16_feature_error(WeightFormat::kBF16);
  EXPECT_LE(diff, 1e-2);
  EXPECT_GT(diff, 1e-6);  // the weights really are rounded
}

TEST(ObservationEncoder, Bf16DotStaysCloseToFloat32) {
  if (!weight_format_supported(WeightFormat::kBF16Dot, cpu_features().best_isa())) GTEST_SKIP() << "no AVX512-BF16";
  const double diff = bf16_feature_error(WeightFormat::kBF16Dot);
  EXPECT_LE(diff, 1e-2);
  EXPECT_GT(diff, 1e-6);
}

TEST(RgbChain, NormalisedMaximumExactlyOneTakesPyTorchsBranch) {
  const std::string c = "exact_one";
  const Golden image = golden(c, "image");
  const Golden scale = golden(c, "scale");
  const Golden offset = golden(c, "offset");
  const Golden want = golden(c, "chain");
  const std::size_t pixels = image.shape[2] * image.shape[3];
  const float pixel = frame_of(image, 1)[5 * image.shape[3] + 7];
  ASSERT_GT(std::fma(pixel, scale.values[0], offset.values[0]), 1.0f) << "a fused multiply-add would exceed 1.0";
  const RgbChain chain(Normalizer{scale.values, offset.values}, kImagenetMean, kImagenetStd);
  const RgbStatistics stats =
      chain.statistics(frame_of(image, 0), pixels).merged(chain.statistics(frame_of(image, 1), pixels));
  EXPECT_EQ(stats.normalized_max, 1.0f);
  EXPECT_FALSE(stats.decisions().divide_input);
  EXPECT_TRUE(stats.decisions().divide_imagenet);
  std::vector<float> got(want.values.size());
  for (std::size_t f = 0; f < 2; ++f)
    chain.apply(frame_of(image, f), pixels, stats.decisions(), got.data() + f * 3 * pixels);
  EXPECT_EQ(std::memcmp(got.data(), want.values.data(), got.size() * sizeof(float)), 0);
}

}  // namespace
}  // namespace remapdp::nn
