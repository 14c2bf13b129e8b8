// Whole remapdp::Policy calls at the published size: construction, observe() (reprojection and
// encoding of one new frame), predict() (DDPM 100 or DDIM 10) and one control step (observe a new
// frame + predict), and the first such step of a fresh policy with and without Policy::warm_up;
// weights f32, bf16 and bf16-dot, 1 and 2 threads. Counters carry Policy::timings().
//
//   REMAPDP_POLICY_MODEL=M.rmap REMAPDP_POLICY_EPISODE=episode.json bench_policy
//
// Without REMAPDP_POLICY_MODEL a seeded published-size model is written once to
// /tmp/remapdp_bench_policy_published.rmap (1.3 GB); the episode defaults to the bundled sample.
// benchmarks/compare_peers.py runs this program beside the published PyTorch code and ONNX Runtime
// on the same weights.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "bench_support.hpp"
#include "remapdp/core/isa.hpp"
#include "remapdp/diffusion/noise.hpp"
#include "remapdp/io/episode.hpp"
#include "remapdp/nn/kernels/packed_matrix.hpp"
#include "remapdp/policy.hpp"
#include "seeded_model.hpp"

namespace {

using namespace remapdp;

std::string env_or(const char* name, const std::string& fallback) {
  const char* value = std::getenv(name);
  return value && *value ? value : fallback;
}

std::string model_path() {
  const std::string given = env_or("REMAPDP_POLICY_MODEL", "");
  if (!given.empty()) return given;
  const std::string path = "/tmp/remapdp_bench_policy_published.rmap";
  if (!std::ifstream(path)) {
    tools::write_seeded_model(bench::published_model_config(), 1, io::DType::kF32, path);
  }
  return path;
}

struct Setup {
  io::Episode episode;
  std::vector<io::LoadedFrame> frames;
};

const Setup& setup() {
  static const Setup s = [] {
    Setup r{io::load_episode(env_or("REMAPDP_POLICY_EPISODE", bench::source_data("sample_episode/episode.json"))),
            {}};
    for (std::size_t f = 0; f < r.episode.frames.size(); ++f) r.frames.push_back(io::load_frame(r.episode, f));
    return r;
  }();
  return s;
}

PolicyOptions options_for(nn::WeightFormat format, int threads) {
  PolicyOptions o;
  o.threads = threads;
  o.weights = format;
  o.rig = setup().episode.rig;
  return o;
}

// One policy alive at a time (each holds about 1.3 GB of packed weights); benchmarks are
// registered grouped by (format, threads), BM_PolicyLoad first, so each is built once.
std::unique_ptr<Policy>& cached_policy(nn::WeightFormat format, int threads, bool rebuild) {
  static std::unique_ptr<Policy> policy;
  static std::pair<nn::WeightFormat, int> key{};
  if (rebuild || !policy || key != std::make_pair(format, threads)) {
    policy.reset();
    policy = std::make_unique<Policy>(model_path(), options_for(format, threads));
    key = {format, threads};
  }
  return policy;
}

Policy& policy_for(nn::WeightFormat format, int threads) { return *cached_policy(format, threads, false); }

std::size_t frame_counter = 0;

void observe_next(Policy& policy) {
  const io::LoadedFrame& frame = setup().frames[frame_counter++ % setup().frames.size()];
  policy.observe(frame.cameras, frame.state.data(), frame.state.size());
}

void fill_history(Policy& policy) {
  for (int i = 0; i < policy.n_obs_steps(); ++i) observe_next(policy);
}

// Mean of Policy::timings() over the iterations, in ms: a kAvgIterations counter divides its
// value by the iteration count, so each iteration adds to it.
void add_stage_counter(benchmark::State& state, const char* name, double ms) {
  benchmark::Counter& counter = state.counters[name];
  counter.value += ms;
  counter.flags = benchmark::Counter::kAvgIterations;
}

void BM_PolicyLoad(benchmark::State& state, nn::WeightFormat format, int threads) {
  for (auto _ : state) benchmark::DoNotOptimize(cached_policy(format, threads, true)->feature_dim());
}

void add_observe_counters(benchmark::State& state, const Policy& policy) {
  add_stage_counter(state, "reproject_ms", policy.timings().reproject_ms);
  add_stage_counter(state, "encode_ms", policy.timings().encode_ms);
  add_stage_counter(state, "reencoded", policy.timings().frames_reencoded);
}

// The cached policy of (format, threads), warmed up with `sampler` (Policy::warm_up), with a full history.
Policy& ready_to_predict(nn::WeightFormat format, int threads, const SamplerOptions& sampler) {
  Policy& policy = policy_for(format, threads);
  policy.warm_up(setup().frames[0].cameras, sampler);
  fill_history(policy);
  return policy;
}

void BM_Observe(benchmark::State& state, nn::WeightFormat format, int threads) {
  Policy& policy = policy_for(format, threads);
  fill_history(policy);
  for (auto _ : state) {
    observe_next(policy);
    add_observe_counters(state, policy);
  }
}

void BM_Predict(benchmark::State& state, nn::WeightFormat format, int threads, SamplerOptions sampler) {
  diffusion::GaussianNoise noise(5);
  Policy& policy = ready_to_predict(format, threads, sampler);
  for (auto _ : state) {
    benchmark::DoNotOptimize(policy.predict(noise, sampler).executed.data());
    add_stage_counter(state, "sample_ms", policy.timings().sample_ms);
  }
}

// One control step: a new frame observed (older frames come from the cache), then a chunk.
void BM_Call(benchmark::State& state, nn::WeightFormat format, int threads, SamplerOptions sampler) {
  diffusion::GaussianNoise noise(5);
  Policy& policy = ready_to_predict(format, threads, sampler);
  for (auto _ : state) {
    observe_next(policy);
    benchmark::DoNotOptimize(policy.predict(noise, sampler).executed.data());
    add_observe_counters(state, policy);
    add_stage_counter(state, "sample_ms", policy.timings().sample_ms);
  }
}

// The first call (a new frame, then a chunk) of a freshly built policy, with or without
// Policy::warm_up before it; only the call is timed.
void BM_FirstCall(benchmark::State& state, nn::WeightFormat format, int threads, SamplerOptions sampler, bool warm) {
  diffusion::GaussianNoise noise(5);
  for (auto _ : state) {
    Policy& policy = *cached_policy(format, threads, true);
    if (warm) policy.warm_up(setup().frames[0].cameras, sampler);
    const auto start = std::chrono::steady_clock::now();
    observe_next(policy);
    benchmark::DoNotOptimize(policy.predict(noise, sampler).executed.data());
    state.SetIterationTime(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    add_observe_counters(state, policy);
    add_stage_counter(state, "sample_ms", policy.timings().sample_ms);
  }
}

void register_all() {
  const SamplerOptions ddpm{SamplerKind::kTrained, 100}, ddim{SamplerKind::kDdim, 10};
  for (nn::WeightFormat format : {nn::WeightFormat::kF32, nn::WeightFormat::kBF16, nn::WeightFormat::kBF16Dot}) {
    if (!nn::weight_format_supported(format, cpu_features().best_isa())) continue;
    const std::string fname = nn::weight_format_name(format);
    for (int threads : {1, 2}) {
      const std::string suffix = std::string("/") + fname + "/threads:" + std::to_string(threads);
      const auto unit = [](benchmark::internal::Benchmark* b, int iterations) {
        b->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(iterations);
      };
      unit(benchmark::RegisterBenchmark(("BM_PolicyLoad" + suffix).c_str(), BM_PolicyLoad, format, threads), 1);
      unit(benchmark::RegisterBenchmark(("BM_Observe" + suffix).c_str(), BM_Observe, format, threads), 4);
      unit(benchmark::RegisterBenchmark(("BM_Predict" + suffix + "/ddpm100").c_str(), BM_Predict, format, threads,
                                        ddpm), 1);
      unit(benchmark::RegisterBenchmark(("BM_Predict" + suffix + "/ddim10").c_str(), BM_Predict, format, threads,
                                        ddim), 3);
      unit(benchmark::RegisterBenchmark(("BM_Call" + suffix + "/ddpm100").c_str(), BM_Call, format, threads, ddpm), 1);
      unit(benchmark::RegisterBenchmark(("BM_Call" + suffix + "/ddim10").c_str(), BM_Call, format, threads, ddim), 3);
      for (bool warm : {false, true}) {
        const std::string name = "BM_FirstCall" + suffix + "/ddim10/" + (warm ? "warmed_up" : "cold");
        benchmark::RegisterBenchmark(name.c_str(), BM_FirstCall, format, threads, ddim, warm)
            ->Unit(benchmark::kMillisecond)->UseManualTime()->Iterations(1);
      }
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  register_all();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
