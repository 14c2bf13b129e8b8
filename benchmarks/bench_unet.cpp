// One denoising step of the published-size ConditionalUnet1D (293 M parameters; 244 M conv weights
// read per step), weight formats f32, bf16 and bf16-dot (args 0, 1, 2), 1 and 2 threads, against
// the weight-streaming limit measured in the same run: conv weight bytes per step / read bandwidth
// of the same threads.
//
// The weights are seeded random values with the published shapes (io::model_tensor_specs), written
// once to $TMPDIR/remapdp_bench_unet_published.rmap (1.17 GB) and reused by later runs.
#include <benchmark/benchmark.h>

#include <immintrin.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "remapdp/core/aligned_buffer.hpp"
#include "remapdp/core/thread_pool.hpp"
#include "remapdp/io/model_spec.hpp"
#include "remapdp/io/weights.hpp"
#include "remapdp/nn/unet1d.hpp"
#include "bench_support.hpp"

namespace {

using namespace remapdp;

// U-Net tensors with PyTorch-like spreads: matrices U(+-1/sqrt(fan_in)), norms near 1, small biases.
void write_published_weights(const std::string& path) {
  const nlohmann::json model = bench::published_model_config();
  io::WeightsWriter writer;
  writer.set_metadata({{"model", model}});
  bench::Uniform uniform{20251214};
  for (const io::TensorSpec& spec : io::model_tensor_specs(model)) {
    if (spec.name.rfind("model.", 0) != 0) continue;
    std::size_t numel = 1;
    for (std::int64_t d : spec.shape) numel *= std::size_t(d);
    const bool matrix = io::is_matrix(spec.name, spec.shape);
    const bool norm = !matrix && spec.name.size() > 6 && spec.name.compare(spec.name.size() - 6, 6, "weight") == 0;
    const float spread = matrix ? 1.0f / std::sqrt(float(numel / std::size_t(spec.shape[0]))) : 0.1f;
    std::vector<float> values(numel);
    for (float& v : values) v = (norm ? 1.0f : 0.0f) + spread * uniform();
    writer.add(spec.name, io::DType::kF32, spec.shape, values.data());
  }
  writer.write(path);
}

std::string published_weights() {
  static const std::string path = [] {
    const std::string p = (std::filesystem::temp_directory_path() / "remapdp_bench_unet_published.rmap").string();
    try {
      io::UnetConfig::parse(io::ConfigReader(io::Weights::open(p).model_config()));
    } catch (const Error&) {
      write_published_weights(p);
    }
    return p;
  }();
  return path;
}

// Sums a buffer with wide loads: what streaming memory costs when nothing else is done.
float read_sum(const float* p, std::size_t n) {
#if defined(__AVX512F__)
  __m512 a = _mm512_setzero_ps(), b = a, c = a, d = a;
  for (std::size_t i = 0; i + 64 <= n; i += 64) {
    a = _mm512_add_ps(a, _mm512_load_ps(p + i));
    b = _mm512_add_ps(b, _mm512_load_ps(p + i + 16));
    c = _mm512_add_ps(c, _mm512_load_ps(p + i + 32));
    d = _mm512_add_ps(d, _mm512_load_ps(p + i + 48));
  }
  alignas(64) float lanes[16];
  _mm512_store_ps(lanes, _mm512_add_ps(_mm512_add_ps(a, b), _mm512_add_ps(c, d)));
  float sum = 0;
  for (float v : lanes) sum += v;
  return sum;
#else
  float s[8] = {};
  for (std::size_t i = 0; i + 8 <= n; i += 8) {
    for (int j = 0; j < 8; ++j) s[j] += p[i + j];
  }
  return s[0] + s[1] + s[2] + s[3] + s[4] + s[5] + s[6] + s[7];
#endif
}

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// CPU time of this thread: on a shared machine, the time a single-threaded run actually ran.
double thread_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

struct Seconds {
  double wall, cpu;
};

// One pass over 256 MiB (8x the L3) split across the pool's threads: its wall and CPU seconds. The
// buffer is an AlignedBuffer, so it sits on the same kind of pages as the packed weights; it is
// written once, as untouched pages would all read the one zero page.
Seconds read_pass(ThreadPool& pool) {
  static AlignedBuffer<float> buffer = [] {
    AlignedBuffer<float> b(std::size_t(1) << 26);
    b.zero();
    return b;
  }();
  const std::size_t parts = std::size_t(pool.size());
  const std::size_t per_part = buffer.size() / parts;  // 2^26 floats: a multiple of 64 for 1 or 2 parts
  float sums[64] = {};
  const auto start = std::chrono::steady_clock::now();
  const double cpu_start = thread_seconds();
  pool.parallel_for(parts, [&](std::size_t begin, std::size_t end) {
    for (std::size_t q = begin; q < end; ++q) sums[q] = read_sum(buffer.data() + q * per_part, per_part);
  });
  const Seconds spent{seconds_since(start), thread_seconds() - cpu_start};
  benchmark::DoNotOptimize(sums);
  return spent;
}

constexpr double kReadPassBytes = double(std::size_t(1) << 28);

void BM_ReadBandwidth(benchmark::State& state) {
  ThreadPool pool(int(state.range(0)));
  double best = 1e30;
  for (auto _ : state) best = std::min(best, read_pass(pool).wall);
  state.counters["best_GB_per_s"] = kReadPassBytes / best / 1e9;
}
BENCHMARK(BM_ReadBandwidth)
    ->ArgName("threads")
    ->Arg(1)
    ->Arg(2)
    ->MinTime(1.0)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

// One Conv1d(k 5) at batch 1, length L, on 1 or 2 threads: `in` x 256 output channels. in 2048
// streams 10 MB per call from memory (the U-Net's case); in 128 (655 kB f32) stays in L2 and shows
// the kernel's arithmetic ceiling. bytes_per_second: packed weight bytes per second.
void BM_Conv1d(benchmark::State& state) {
  const int in = int(state.range(0)), length = int(state.range(1)), out = 256;
  const auto format = static_cast<nn::WeightFormat>(state.range(2));
  if (!nn::weight_format_supported(format, cpu_features().best_isa())) return state.SkipWithError("no AVX512-BF16");
  const std::vector<float> w = bench::uniform_values(std::size_t(in) * out * 5, -0.01f, 0.01f, 7);
  const std::vector<float> x = bench::uniform_values(std::size_t(in) * length, -1.0f, 1.0f, 8);
  std::vector<float> bias(static_cast<std::size_t>(out)), y(std::size_t(out) * length);
  // Enough copies that a pass over them leaves the last-level cache, unless one fits in L2.
  const std::size_t copies = in >= 1024 ? 16 : 1;
  std::vector<nn::PackedConv1d> convs;
  for (std::size_t c = 0; c < copies; ++c) {
    convs.push_back(nn::PackedConv1d::conv(w.data(), bias.data(), out, in, 5, nn::Conv1dKind::kSame, format, length));
  }
  ThreadPool pool(int(state.range(3)));
  nn::Conv1dWorkspace workspace;
  workspace.reserve(convs[0], length);
  std::size_t next = 0;
  for (auto _ : state) {
    nn::conv1d(convs[next], x.data(), length, y.data(), workspace, pool);
    next = (next + 1) % copies;
  }
  benchmark::DoNotOptimize(y.data());
  state.SetBytesProcessed(std::int64_t(convs[0].weight_bytes()) * state.iterations());
}
BENCHMARK(BM_Conv1d)
    ->ArgNames({"in", "L", "format", "threads"})
    ->ArgsProduct({{128, 2048}, {4, 8, 16}, {0, 1, 2}, {1}})
    ->ArgsProduct({{2048}, {4}, {0, 2}, {2}})
    ->UseRealTime()
    ->Unit(benchmark::kMicrosecond);

// The serial work a U-Net step does around each convolution, on the caller's thread, at the
// published levels' shapes (2048 channels x L 4, 1024 x 8, 512 x 16): the GroupNorm(8) + Mish
// epilogue, and the transposition of a convolution's input into padded channel rows (f32) or
// rounded bf16 channel pairs (bf16-dot).
std::vector<float> activation(std::size_t channels, int length) {
  return bench::uniform_values(channels * std::size_t(length), -2.0f, 2.0f, 11);
}

void BM_GroupNormMish(benchmark::State& state) {
  const std::size_t channels = std::size_t(state.range(0));
  const int length = int(state.range(1));
  const std::vector<float> x = activation(channels, length);
  std::vector<float> h(x.size()), gamma(channels, 1.0f), beta(channels, 0.0f), scale(channels), shift(channels);
  for (auto _ : state) {
    std::copy(x.begin(), x.end(), h.begin());
    nn::group_norm_mish(h.data(), std::size_t(length), channels, 8, 1e-5f, gamma.data(), beta.data(), scale.data(),
                        shift.data());
    benchmark::DoNotOptimize(h.data());
  }
}
BENCHMARK(BM_GroupNormMish)
    ->ArgNames({"channels", "L"})
    ->Args({2048, 4})
    ->Args({1024, 8})
    ->Args({512, 16})
    ->Unit(benchmark::kMicrosecond);

void BM_ConvInputRows(benchmark::State& state) {
  const int channels = int(state.range(0)), length = int(state.range(1));
  const auto format = static_cast<nn::WeightFormat>(state.range(2));
  if (!nn::weight_format_supported(format, cpu_features().best_isa())) return state.SkipWithError("no AVX512-BF16");
  const std::vector<float> x = activation(std::size_t(channels), length);
  const std::vector<float> w(std::size_t(channels) * 16 * 5, 0.0f), bias(16, 0.0f);
  const nn::PackedConv1d conv =
      nn::PackedConv1d::conv(w.data(), bias.data(), 16, channels, 5, nn::Conv1dKind::kSame, format, length);
  nn::Conv1dWorkspace workspace;
  workspace.reserve(conv, length);
  const nn::Conv1dRows rows = workspace.open(conv, length);
  for (auto _ : state) {
    rows.write(x.data(), std::size_t(channels), 0, std::size_t(channels));
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_ConvInputRows)
    ->ArgNames({"channels", "L", "format"})
    ->ArgsProduct({{2048}, {4}, {0, 2}})
    ->ArgsProduct({{1024}, {8}, {0, 2}})
    ->ArgsProduct({{512}, {16}, {0, 2}})
    ->Unit(benchmark::kMicrosecond);

// Counters: weight_MB streamed per step; read_GB_per_s, the best read pass of these threads,
// interleaved with the steps (untimed) so both see the same machine; limit_ms = weight bytes / that
// bandwidth; best_ms, the fastest step (the machine is shared); best_over_limit, their ratio. With
// one thread, the cpu_ counters repeat this in thread CPU time (both sides as they ran when scheduled).
// Per step, on average: convolve_ms, the convolutions from dispatch to join, their threads'
// epilogues (GroupNorm, Mish, FiLM, residual adds, the next inputs' rows) included
// (convolve_GB_per_s, the weights they stream); between_ms, the rest, serial on the caller's thread;
// L<n>_ms and L<n>_GB_per_s, the same for the convolutions that run at input length n.
void BM_UnetStep(benchmark::State& state) {
  const auto format = static_cast<nn::WeightFormat>(state.range(0));
  if (!nn::weight_format_supported(format, cpu_features().best_isa())) return state.SkipWithError("no AVX512-BF16");
  ThreadPool pool(int(state.range(1)));
  std::unique_ptr<nn::ConditionalUnet1D> unet;
  {
    const io::Weights weights = io::Weights::open(published_weights());
    unet = std::make_unique<nn::ConditionalUnet1D>(weights, format, pool);
  }
  const io::UnetConfig& c = unet->config();
  std::vector<float> cond(std::size_t(c.global_cond_dim), 0.5f), x(std::size_t(c.horizon) * c.input_dim, 0.1f),
      eps(x.size());
  unet->set_global_condition(cond.data());
  unet->predict_noise(x.data(), 99, eps.data());  // warm-up: first touch of the workspaces
  Seconds read = read_pass(pool), step{1e30, 1e30};
  nn::Conv1dPhaseTimes phases;
  double steps_seconds = 0;
  unet->time_convolutions(&phases);
  int timestep = 99;
  for (auto _ : state) {
    const auto start = std::chrono::steady_clock::now();
    const double cpu_start = thread_seconds();
    unet->predict_noise(x.data(), timestep, eps.data());
    const double wall = seconds_since(start);
    steps_seconds += wall;
    step = {std::min(step.wall, wall), std::min(step.cpu, thread_seconds() - cpu_start)};
    timestep = timestep == 0 ? 99 : timestep - 1;
    state.PauseTiming();
    const Seconds pass = read_pass(pool);
    read = {std::min(read.wall, pass.wall), std::min(read.cpu, pass.cpu)};
    state.ResumeTiming();
  }
  benchmark::DoNotOptimize(eps.data());
  const double bytes = double(unet->weight_bytes_per_step());
  const double limit = bytes / (kReadPassBytes / read.wall);
  state.SetBytesProcessed(std::int64_t(bytes) * state.iterations());
  state.counters["weight_MB"] = bytes / 1e6;
  state.counters["read_GB_per_s"] = kReadPassBytes / read.wall / 1e9;
  state.counters["limit_ms"] = 1e3 * limit;
  state.counters["best_ms"] = 1e3 * step.wall;
  state.counters["best_over_limit"] = step.wall / limit;
  unet->time_convolutions(nullptr);
  const double steps = double(state.iterations());
  const double convolve_seconds = phases.convolve_seconds();
  state.counters["convolve_ms"] = 1e3 * convolve_seconds / steps;
  state.counters["convolve_GB_per_s"] = bytes * steps / convolve_seconds / 1e9;
  state.counters["between_ms"] = 1e3 * (steps_seconds - convolve_seconds) / steps;
  for (const auto& [length, share] : phases.by_length) {
    const std::string level = "L" + std::to_string(length);
    state.counters[level + "_ms"] = 1e3 * share.seconds / steps;
    state.counters[level + "_GB_per_s"] = share.weight_bytes / share.seconds / 1e9;
  }
  if (pool.size() == 1) {
    const double cpu_limit = bytes / (kReadPassBytes / read.cpu);
    state.counters["cpu_read_GB_per_s"] = kReadPassBytes / read.cpu / 1e9;
    state.counters["cpu_best_ms"] = 1e3 * step.cpu;
    state.counters["cpu_best_over_limit"] = step.cpu / cpu_limit;
  }
}
BENCHMARK(BM_UnetStep)
    ->ArgNames({"format", "threads"})
    ->ArgsProduct({{0, 1, 2}, {1, 2}})
    ->MinTime(2.0)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
