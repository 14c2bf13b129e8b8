// GEMM on the transformer shapes (M = 257 tokens; K, N the layers' widths), one core, against the
// FMA and vdpbf16ps peaks this benchmark measures and against OpenBLAS sgemm in the same run.
//
// OpenBLAS picks its kernels when the library loads, from OPENBLAS_CORETYPE: run this program once
// as the environment has it and once with it unset to see both (docs/performance.md).
#include <benchmark/benchmark.h>

#include <time.h>

#include <algorithm>
#include <chrono>
#include <vector>

#include "bench_support.hpp"
#include "remapdp/nn/kernels/gemm.hpp"

#ifdef REMAPDP_HAVE_OPENBLAS
extern "C" {
// The three OpenBLAS entry points used here (cblas enums are ints: 101 row-major, 111/112 no/trans).
void cblas_sgemm(int order, int trans_a, int trans_b, int m, int n, int k, float alpha, const float* a, int lda,
                 const float* b, int ldb, float beta, float* c, int ldc);
void openblas_set_num_threads(int threads);
char* openblas_get_corename(void);
}
#endif

namespace {

using namespace remapdp;

constexpr std::size_t kTokens = 257;

// CPU time of this thread: the machine is shared, so rates are per second of CPU actually received.
double thread_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

// One core's multiply-add throughput: 12 independent accumulator chains (more than latency x issue
// width) of one instruction, written in asm so the compiler can neither fold nor spill them.
#define REMAPDP_OP12(op)                                                                            \
  op " %[b], %[c], %[a0]\n" op " %[b], %[c], %[a1]\n" op " %[b], %[c], %[a2]\n" op " %[b], %[c], %[a3]\n"     \
  op " %[b], %[c], %[a4]\n" op " %[b], %[c], %[a5]\n" op " %[b], %[c], %[a6]\n" op " %[b], %[c], %[a7]\n"     \
  op " %[b], %[c], %[a8]\n" op " %[b], %[c], %[a9]\n" op " %[b], %[c], %[a10]\n" op " %[b], %[c], %[a11]\n"

// GFLOP/s of `flops_per_op` per instruction, 12 x kPeakIterations instructions timed on this thread's CPU clock.
constexpr long kPeakIterations = 20'000'000;
#define REMAPDP_PEAK_LOOP(Vec, zero, op, flops_per_op)                                                          \
  Vec a0 = zero, a1 = zero, a2 = zero, a3 = zero, a4 = zero, a5 = zero, a6 = zero, a7 = zero, a8 = zero,       \
      a9 = zero, a10 = zero, a11 = zero;                                                                        \
  const Vec b = zero, c = zero;                                                                                 \
  const long iterations = kPeakIterations;                                                                      \
  const double start = thread_seconds();                                                                        \
  for (long i = 0; i < iterations; ++i) {                                                                       \
    asm volatile(REMAPDP_OP12(op)                                                                               \
                 : [a0] "+v"(a0), [a1] "+v"(a1), [a2] "+v"(a2), [a3] "+v"(a3), [a4] "+v"(a4), [a5] "+v"(a5),   \
                   [a6] "+v"(a6), [a7] "+v"(a7), [a8] "+v"(a8), [a9] "+v"(a9), [a10] "+v"(a10), [a11] "+v"(a11) \
                 : [b] "v"(b), [c] "v"(c));                                                                     \
  }                                                                                                             \
  return double(flops_per_op) * 12 * double(iterations) / (thread_seconds() - start) * 1e-9;

REMAPDP_TARGET_AVX512 double avx512_fma_peak_once() {
  REMAPDP_PEAK_LOOP(__m512, _mm512_setzero_ps(), "vfmadd231ps", 32)
}
REMAPDP_TARGET_AVX2 double avx2_fma_peak_once() {
  REMAPDP_PEAK_LOOP(__m256, _mm256_setzero_ps(), "vfmadd231ps", 16)
}
// vdpbf16ps: 16 lanes x 2 multiply-adds, but on Zen 5 about 1.85x the FMA's FLOP rate, not 2x.
REMAPDP_TARGET_AVX512_BF16 double bf16_dot_peak_once() {
  REMAPDP_PEAK_LOOP(__m512, _mm512_setzero_ps(), "vdpbf16ps", 64)
}

// The best of ten runs (40 ms each), measured once per program: on this shared VM single runs
// vary by 25%.
template <double (*once)()>
double best_of_ten() {
  static const double peak = [] {
    double best = 0.0;
    for (int r = 0; r < 10; ++r) best = std::max(best, once());
    return best;
  }();
  return peak;
}
double avx512_peak() { return best_of_ten<avx512_fma_peak_once>(); }
double avx2_peak() { return best_of_ten<avx2_fma_peak_once>(); }
double bf16_dot_peak() { return best_of_ten<bf16_dot_peak_once>(); }

void BM_FmaPeak_Avx512(benchmark::State& state) {
  if (!cpu_features().avx512f) return state.SkipWithError("no AVX-512");
  for (auto _ : state) benchmark::DoNotOptimize(avx512_fma_peak_once());
  state.counters["GFLOP/s"] = avx512_peak();
}
BENCHMARK(BM_FmaPeak_Avx512)->Iterations(1)->Unit(benchmark::kMillisecond);

void BM_Bf16DotPeak(benchmark::State& state) {
  if (!cpu_features().avx512_bf16) return state.SkipWithError("no AVX512-BF16");
  for (auto _ : state) benchmark::DoNotOptimize(bf16_dot_peak_once());
  state.counters["GFLOP/s"] = bf16_dot_peak();
}
BENCHMARK(BM_Bf16DotPeak)->Iterations(1)->Unit(benchmark::kMillisecond);

void BM_FmaPeak_Avx2(benchmark::State& state) {
  if (!cpu_features().avx2_fma) return state.SkipWithError("no AVX2+FMA");
  for (auto _ : state) benchmark::DoNotOptimize(avx2_fma_peak_once());
  state.counters["GFLOP/s"] = avx2_peak();
}
BENCHMARK(BM_FmaPeak_Avx2)->Iterations(1)->Unit(benchmark::kMillisecond);

// The FMA loop on every thread of a pool at once, timed by the wall clock: what the machine gives
// threads that share nothing. of_one_core is their summed rate over one core's peak (2.0 would be
// perfect scaling): a VM's two vCPUs may share a core's FMA units, and then this, not twice one
// core's peak, bounds every 2-thread figure of the encoder.
template <double (*once)(), double (*one_core_peak)()>
void fma_peak_on_pool(benchmark::State& state, int flops_per_op) {
  ThreadPool pool(static_cast<int>(state.range(0)));
  double best = 0.0;
  for (auto _ : state) {
    const auto start = std::chrono::steady_clock::now();
    pool.for_each_thread([](int, int) { once(); });
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    best = std::max(best, double(flops_per_op) * 12 * double(kPeakIterations) * pool.size() / seconds * 1e-9);
  }
  state.counters["GFLOP/s"] = best;
  state.counters["of_one_core"] = best / one_core_peak();
}
void BM_FmaPeak_Avx512_Pool(benchmark::State& state) {
  if (!cpu_features().avx512f) return state.SkipWithError("no AVX-512");
  fma_peak_on_pool<avx512_fma_peak_once, avx512_peak>(state, 32);
}
BENCHMARK(BM_FmaPeak_Avx512_Pool)->Arg(2)->ArgName("threads")->Iterations(10)->Unit(benchmark::kMillisecond)
    ->UseRealTime();
void BM_FmaPeak_Avx2_Pool(benchmark::State& state) {
  if (!cpu_features().avx2_fma) return state.SkipWithError("no AVX2+FMA");
  fma_peak_on_pool<avx2_fma_peak_once, avx2_peak>(state, 16);
}
BENCHMARK(BM_FmaPeak_Avx2_Pool)->Arg(2)->ArgName("threads")->Iterations(10)->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// GFLOP/s per second of this thread's CPU time, and that as a fraction of the measured peak.
void report(benchmark::State& state, std::size_t k, std::size_t n, double cpu_seconds) {
  const double flops = 2.0 * kTokens * k * n;
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(flops));
  const double gflops = flops * double(state.iterations()) / cpu_seconds * 1e-9;
  state.counters["GFLOP/s"] = gflops;
  if (cpu_features().avx512f) state.counters["of_avx512_peak"] = gflops / avx512_peak();
}

// C (257 x N) = A (257 x K) W^T + b, as nn::Linear runs it; args K, N and the weight format
// (0 f32, 1 bf16 widened, 2 bf16-dot: activations rounded to bf16, vdpbf16ps). The iterations
// cycle through `copies` packed copies of W: 1 keeps W in cache, more than the last-level cache
// holds gives each call's panels cold, as a model's layers find them.
void time_gemm(benchmark::State& state, std::size_t copies) {
  const std::size_t k = static_cast<std::size_t>(state.range(0));
  const std::size_t n = static_cast<std::size_t>(state.range(1));
  const nn::WeightFormat format = static_cast<nn::WeightFormat>(state.range(2));
  if (!nn::weight_format_supported(format, cpu_features().best_isa())) return state.SkipWithError("no AVX512-BF16");
  const auto a = bench::uniform_values(kTokens * k, -1.0f, 1.0f, 7);
  const auto w = bench::uniform_values(n * k, -1.0f, 1.0f, 7);
  const auto bias = bench::uniform_values(n, -1.0f, 1.0f, 7);
  std::vector<float> c(kTokens * n);
  std::vector<nn::PackedMatrix> b;
  for (std::size_t i = 0; i < copies; ++i) {
    b.push_back(nn::PackedMatrix::from_weight(nn::ConstMatrixRef(w.data(), n, k), cpu_features().best_isa(), format));
  }
  AlignedBuffer<std::uint16_t> rounded(kTokens * (k + 1));
  std::size_t next = 0;
  const double start = thread_seconds();
  for (auto _ : state) {
    nn::gemm(nn::ConstMatrixRef(a.data(), kTokens, k), b[next], bias.data(), nn::MatrixRef(c.data(), kTokens, n),
             nullptr, false, &rounded);
    benchmark::DoNotOptimize(c.data());
    next = (next + 1) % copies;
  }
  report(state, k, n, thread_seconds() - start);
  if (format == nn::WeightFormat::kBF16Dot)
    state.counters["of_bf16_dot_peak"] = state.counters["GFLOP/s"].value / bf16_dot_peak();
  state.SetLabel(std::string(isa_name(b[0].isa())) + " " + nn::weight_format_name(format));
}

void BM_Gemm(benchmark::State& state) { time_gemm(state, 1); }

// The same with W cold: copies enough for 128 MiB of packed weights, four times a Zen 5 CCD's L3.
void BM_GemmColdWeights(benchmark::State& state) {
  const std::size_t bytes = std::size_t(state.range(0)) * std::size_t(state.range(1)) *
                            (state.range(2) == 0 ? sizeof(float) : sizeof(std::uint16_t));
  time_gemm(state, std::max<std::size_t>(2, (std::size_t(128) << 20) / bytes));
}

#ifdef REMAPDP_HAVE_OPENBLAS
void BM_OpenBlasSgemm(benchmark::State& state) {
  const std::size_t k = static_cast<std::size_t>(state.range(0));
  const std::size_t n = static_cast<std::size_t>(state.range(1));
  const auto a = bench::uniform_values(kTokens * k, -1.0f, 1.0f, 7);
  const auto w = bench::uniform_values(n * k, -1.0f, 1.0f, 7);
  std::vector<float> c(kTokens * n);
  openblas_set_num_threads(1);
  const double start = thread_seconds();
  for (auto _ : state) {
    cblas_sgemm(101, 111, 112, int(kTokens), int(n), int(k), 1.0f, a.data(), int(k), w.data(), int(k), 0.0f, c.data(),
                int(n));
    benchmark::DoNotOptimize(c.data());
  }
  report(state, k, n, thread_seconds() - start);
  state.SetLabel(std::string("openblas ") + openblas_get_corename());
}
#endif

// The (K, N) pairs of the encoder's layers: DINOv2 qkv, proj, fc1, fc2; PointMap ViT in_proj,
// linear1, linear2; fusion rgb_proj, in_proj, linear1, linear2; and the rest of the grid.
void transformer_shapes(benchmark::internal::Benchmark* b, bool with_format) {
  const int shapes[][2] = {{384, 1152}, {384, 384},  {384, 1536}, {1536, 384}, {128, 384},  {128, 512},
                           {512, 128},  {384, 256},  {256, 768},  {256, 1024}, {1024, 256}, {768, 768}};
  for (const auto& s : shapes) {
    if (with_format) {
      for (int format : {0, 1, 2}) b->Args({s[0], s[1], format});
    } else {
      b->Args({s[0], s[1]});
    }
  }
}

BENCHMARK(BM_Gemm)->Apply([](auto* b) { transformer_shapes(b, true); })->ArgNames({"K", "N", "format"})
    ->Unit(benchmark::kMicrosecond);
// DINOv2's four layers (qkv, proj, fc1, fc2), float32 and bf16-dot.
BENCHMARK(BM_GemmColdWeights)
    ->ArgNames({"K", "N", "format"})
    ->ArgsProduct({{384}, {1152, 384, 1536}, {0, 2}})
    ->Args({1536, 384, 0})
    ->Args({1536, 384, 2})
    ->Unit(benchmark::kMicrosecond);
#ifdef REMAPDP_HAVE_OPENBLAS
BENCHMARK(BM_OpenBlasSgemm)->Apply([](auto* b) { transformer_shapes(b, false); })->ArgNames({"K", "N"})
    ->Unit(benchmark::kMicrosecond);
#endif

}  // namespace

BENCHMARK_MAIN();
