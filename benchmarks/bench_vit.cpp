// The observation encoder's transformers at the published sizes (seeded untrained weights made by
// tools::write_seeded_model from examples/data/published_model_config.json): one DINOv2 view, one
// PointMap ViT view, one layer's attention, the fusion stage of one view and a whole frame (3
// views), with 1 and 2 threads; and the row kernels (softmax, GELU, LayerNorm, residual add).
#include <benchmark/benchmark.h>

#include <time.h>

#include <array>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "bench_support.hpp"
#include "remapdp/io/weights.hpp"
#include "remapdp/nn/observation_encoder.hpp"
#include "seeded_model.hpp"

namespace {

using namespace remapdp;

// The published encoder with a tiny U-Net (not benchmarked here), written once per program.
const io::Weights& published_encoder_weights() {
  static const io::Weights weights = [] {
    nlohmann::json model = bench::published_model_config();
    model["unet"]["down_dims"] = {8, 16, 32};
    model["unet"]["n_groups"] = 4;
    const std::string path = "/tmp/remapdp_bench_vit_" + std::to_string(::getpid()) + ".rmap";
    tools::write_seeded_model(model, 1, io::DType::kF32, path);
    io::Weights w = io::Weights::open(path, io::Weights::Load::kRead);
    std::remove(path.c_str());
    return w;
  }();
  return weights;
}

const io::ModelConfig& published_encoder_config() {
  static const io::ModelConfig config = io::ModelConfig::parse(published_encoder_weights().model_config());
  return config;
}

void set_rates(benchmark::State& state, double flops_per_iteration) {
  state.SetItemsProcessed(state.iterations());
  state.counters["GFLOP/s"] =
      benchmark::Counter(flops_per_iteration * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
}

// A pool of the thread count in argument `arg` (none for 1).
std::unique_ptr<ThreadPool> pool_for(const benchmark::State& state, int arg = 0) {
  const auto threads = static_cast<int>(state.range(arg));
  return threads > 1 ? std::make_unique<ThreadPool>(threads) : nullptr;
}

// Weight formats by argument: 0 f32, 1 bf16 (widened), 2 bf16-dot (vdpbf16ps, AVX512-BF16 only).
nn::PackingOptions packing_for(benchmark::State& state, int arg) {
  const auto format = static_cast<nn::WeightFormat>(state.range(arg));
  if (!nn::weight_format_supported(format, cpu_features().best_isa())) state.SkipWithError("no AVX512-BF16");
  return nn::PackingOptions{cpu_features().best_isa(), format};
}

// Forward passes of one view's transformer (DINOv2 or the PointMap ViT) on an image of values in
// [lo, hi].
template <typename Vit>
void run_view(benchmark::State& state, const Vit& vit, const nn::PackingOptions& packing, float lo, float hi) {
  const nn::VitShape& s = vit.shape();
  nn::VitWorkspace ws(s, packing);
  const auto image = bench::uniform_values(3 * s.image_height * s.image_width, lo, hi, 3);
  nn::Tensor tokens{s.patches(), s.width};
  AlignedBuffer<std::uint16_t> rounded((s.patches() + 1) * (s.hidden + 1));
  const auto pool = pool_for(state);
  const nn::Context ctx{pool.get(), cpu_features().best_isa(), &rounded};
  for (auto _ : state) vit.forward(image.data(), tokens.matrix(), ws, ctx);
  set_rates(state, s.flops());
  state.SetLabel(nn::weight_format_name(packing.format));
}

void BM_DinoV2View(benchmark::State& state) {
  const nn::PackingOptions packing = packing_for(state, 1);
  if (state.error_occurred()) return;
  const io::Weights& weights = published_encoder_weights();
  run_view(state, nn::load_dinov2(nn::WeightLoader(weights, packing), "xy_plane", published_encoder_config()),
           packing, -2.0f, 2.0f);
}
BENCHMARK(BM_DinoV2View)->ArgsProduct({{1, 2}, {0, 2}})->ArgNames({"threads", "format"})
    ->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_PointMapViTView(benchmark::State& state) {
  const nn::PackingOptions packing = packing_for(state, 1);
  if (state.error_occurred()) return;
  const io::Weights& weights = published_encoder_weights();
  run_view(state,
           nn::load_pointmap_vit(nn::WeightLoader(weights, packing), "pmp_xy_plane", published_encoder_config()),
           packing, -1.0f, 1.0f);
}
BENCHMARK(BM_PointMapViTView)->ArgsProduct({{1, 2}, {0, 2}})->ArgNames({"threads", "format"})
    ->Unit(benchmark::kMillisecond)->UseRealTime();

// One layer's multi-head attention (both products and the softmax, qkv given), DINOv2's 257
// tokens x 6 heads and the fusion stage's 512 x 4 (head width 64); f32 or bf16-dot products.
void BM_Attention(benchmark::State& state) {
  const auto tokens = static_cast<std::size_t>(state.range(0));
  const auto heads = static_cast<std::size_t>(state.range(1));
  const nn::PackingOptions packing = packing_for(state, 2);
  if (state.error_occurred()) return;
  const std::size_t width = 64 * heads;
  const auto qkv = bench::uniform_values(tokens * 3 * width, -2.0f, 2.0f, 3);
  nn::Tensor out{tokens, width};
  nn::AttentionWorkspace ws(tokens, heads, 64, packing);
  const auto pool = pool_for(state, 3);
  const nn::Context ctx{pool.get()};
  for (auto _ : state)
    nn::multi_head_attention(nn::ConstMatrixRef(qkv.data(), tokens, 3 * width), heads, 0.125f, out.matrix(), ws, ctx);
  set_rates(state, 4.0 * double(tokens) * double(tokens) * double(width));
  state.SetLabel(nn::weight_format_name(packing.format));
}
BENCHMARK(BM_Attention)->ArgsProduct({{257}, {6}, {0, 2}, {1, 2}})->ArgsProduct({{512}, {4}, {0, 2}, {1, 2}})
    ->ArgNames({"tokens", "heads", "format", "threads"})->Unit(benchmark::kMicrosecond)->UseRealTime();

// The transformer's row kernels on this machine's best ISA, 64 rows of `width` values (widths of
// the PointMap ViT, DINOv2, the fusion tokens and DINOv2's hidden layer): kernel 0 softmax, 1 GELU,
// 2 LayerNorm, 3 scaled residual add. Items are values.
void BM_RowKernel(benchmark::State& state) {
  const int kernel = static_cast<int>(state.range(0));
  const auto width = static_cast<std::size_t>(state.range(1));
  constexpr std::size_t kRows = 64;
  const Isa isa = cpu_features().best_isa();
  auto x = bench::uniform_values(kRows * width, -2.0f, 2.0f, 5);
  const auto y = bench::uniform_values(kRows * width, -2.0f, 2.0f, 6);
  const auto gamma = bench::uniform_values(width, 0.5f, 1.5f, 7);
  const auto beta = bench::uniform_values(width, -0.5f, 0.5f, 8);
  std::vector<float> out(kRows * width);
  for (auto _ : state) {
    for (std::size_t r = 0; r < kRows; ++r) {
      float* row = x.data() + r * width;
      switch (kernel) {
        case 0: nn::kernels::softmax_row(isa, row, width, 0.125f); break;
        case 1: nn::kernels::gelu_row(isa, row, width); break;
        case 2:
          nn::kernels::layer_norm_row(isa, row, out.data() + r * width, width, gamma.data(), beta.data(), 1e-5f);
          break;
        default: nn::kernels::residual_add_row(isa, row, y.data() + r * width, gamma.data(), width);
      }
    }
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(kRows * width));
  constexpr std::array<const char*, 4> kNames = {"softmax", "gelu", "layer_norm", "residual_add"};
  state.SetLabel(std::string(isa_name(isa)) + " " + kNames[static_cast<std::size_t>(kernel)]);
}
BENCHMARK(BM_RowKernel)->ArgsProduct({{0, 1, 2, 3}, {128, 384, 512, 1536}})->ArgNames({"kernel", "width"})
    ->Unit(benchmark::kMicrosecond);

// The fusion stage of one view: both projections, the 2 post-norm layers over 512 tokens, the mean.
void BM_FusionView(benchmark::State& state) {
  const nn::PackingOptions packing = packing_for(state, 1);
  if (state.error_occurred()) return;
  const io::Weights& weights = published_encoder_weights();
  const nn::WeightLoader loader(weights, packing);
  const io::ModelConfig& config = published_encoder_config();
  const auto height = std::size_t(config.image_height), width = std::size_t(config.image_width);
  const nn::VitShape rgb = nn::VitShape::of(config.dino, height, width);
  const nn::VitShape pmp = nn::VitShape::of(config.pointmap_vit, height, width);
  const nn::FusionShape s = nn::Fusion::shape_of(config.fusion, rgb.patches(), rgb.width, pmp.patches(), pmp.width);
  const nn::Fusion fusion(loader, s);
  nn::FusionWorkspace ws(s, packing);
  const auto rgb_tokens = bench::uniform_values(s.rgb_tokens * s.rgb_width, -2.0f, 2.0f, 3);
  const auto pmp_tokens = bench::uniform_values(s.pmp_tokens * s.pmp_width, -2.0f, 2.0f, 3);
  std::vector<float> feature(fusion.width());
  AlignedBuffer<std::uint16_t> rounded(s.block.tokens * (s.block.hidden + 1));
  const auto pool = pool_for(state);
  const nn::Context ctx{pool.get(), cpu_features().best_isa(), &rounded};
  for (auto _ : state)
    fusion.forward(nn::ConstMatrixRef(rgb_tokens.data(), s.rgb_tokens, s.rgb_width),
                   nn::ConstMatrixRef(pmp_tokens.data(), s.pmp_tokens, s.pmp_width), feature.data(), ws, ctx);
  set_rates(state, s.flops());
  state.SetLabel(nn::weight_format_name(packing.format));
}
BENCHMARK(BM_FusionView)->ArgsProduct({{1, 2}, {0, 2}})->ArgNames({"threads", "format"})
    ->Unit(benchmark::kMillisecond)->UseRealTime();

// One whole frame: 3 x (RGB chain + DINOv2 + normaliser + PointMap ViT + fusion) + low-dim.
void BM_EncodeFrame(benchmark::State& state) {
  const nn::PackingOptions packing = packing_for(state, 1);
  if (state.error_occurred()) return;
  nn::ObservationEncoder encoder(published_encoder_weights(), packing);
  const std::size_t pixels = encoder.image_pixels();
  const auto rgb = bench::uniform_values(3 * pixels, 0.0f, 1.0f, 3);
  const auto pointmap = bench::uniform_values(3 * pixels, -0.6f, 1.5f, 3);
  const auto lowdim = bench::uniform_values(28, -1.0f, 1.0f, 3);
  nn::FrameObservation frame;
  for (std::size_t v = 0; v < encoder.views(); ++v) {
    frame.rgb.push_back(rgb.data());
    frame.pointmaps.push_back(pointmap.data());
  }
  frame.lowdim.push_back(lowdim.data());
  std::vector<nn::RgbStatistics> stats(encoder.views());
  encoder.statistics(frame, stats.data());
  std::vector<nn::RgbDecisions> decisions;
  for (const auto& s : stats) decisions.push_back(s.decisions());
  std::vector<float> feature(encoder.feature_dim());
  const auto pool = pool_for(state);
  const nn::Context ctx{pool.get()};
  for (auto _ : state) encoder.encode_frame(frame, decisions.data(), feature.data(), ctx);
  state.SetItemsProcessed(state.iterations());
  state.SetLabel(nn::weight_format_name(packing.format));
}
BENCHMARK(BM_EncodeFrame)->Args({1, 0})->Args({2, 0})->Args({2, 1})->Args({2, 2})->ArgNames({"threads", "format"})
    ->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
