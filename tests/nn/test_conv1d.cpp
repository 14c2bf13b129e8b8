// Conv1d / ConvTranspose1d kernels: PyTorch parity, a float64 restatement of the definition, and
// bit-identity across ISAs, weight formats and thread counts.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <mutex>
#include <random>
#include <string>
#include <tuple>
#include <vector>

#include "../support/test_support.hpp"
#include "remapdp/io/npy.hpp"
#include "remapdp/nn/kernels/conv1d.hpp"
#include "remapdp/nn/kernels/conv1d_phase_times.hpp"

namespace remapdp::nn {
namespace {

std::string conv1d_golden(const std::string& name) {
  return test::test_data("conv1d/" + name + ".npy");
}

struct Conv1dCase {
  Conv1dKind kind;
  int in, out, kernel, length;
  std::vector<float> weight, bias, x;
};

Conv1dCase random_case(Conv1dKind kind, int in, int out, int kernel, int length, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal;
  Conv1dCase c{kind, in, out, kernel, length, {}, {}, {}};
  c.weight.resize(std::size_t(in) * out * kernel);
  c.bias.resize(std::size_t(out));
  c.x.resize(std::size_t(in) * length);
  for (auto* v : {&c.weight, &c.bias, &c.x}) {
    for (float& f : *v) f = normal(rng);
  }
  return c;
}

PackedConv1d pack(const Conv1dCase& c, WeightFormat format, ThreadPool* pool = nullptr,
                  Bf16Layout layout = Bf16Layout::kCompact, Isa isa = cpu_features().best_isa()) {
  if (c.kind == Conv1dKind::kUpsample) {
    return PackedConv1d::conv_transpose(c.weight.data(), c.bias.data(), c.in, c.out, format, c.length, pool, layout,
                                        isa);
  }
  return PackedConv1d::conv(c.weight.data(), c.bias.data(), c.out, c.in, c.kernel, c.kind, format, c.length, pool,
                            layout, isa);
}

std::vector<float> run(const PackedConv1d& conv, const Conv1dCase& c, int threads) {
  ThreadPool pool(threads);
  Conv1dWorkspace workspace;
  workspace.reserve(conv, c.length);
  std::vector<float> y(std::size_t(conv.output_length(c.length)) * c.out);
  conv1d(conv, c.x.data(), c.length, y.data(), workspace, pool);
  return y;
}

// PyTorch's definitions, summed in double: the independent statement of what the kernels compute.
std::vector<double> definition(const Conv1dCase& c, const std::vector<float>& weight) {
  const bool up = c.kind == Conv1dKind::kUpsample;
  const int stride = c.kind == Conv1dKind::kSame ? 1 : 2;
  const int pad = c.kind == Conv1dKind::kSame ? c.kernel / 2 : 1;
  const int out_length = up ? 2 * c.length : (c.length + 2 * pad - c.kernel) / stride + 1;
  std::vector<double> y(std::size_t(out_length) * c.out);
  for (int o = 0; o < c.out; ++o) {
    for (int m = 0; m < out_length; ++m) {
      double sum = c.bias[std::size_t(o)];
      for (int i = 0; i < c.in; ++i) {
        for (int k = 0; k < c.kernel; ++k) {
          if (up) {  // m = 2 l - 1 + k
            const int twice = m + 1 - k;
            if (twice < 0 || twice % 2 != 0 || twice / 2 >= c.length) continue;
            sum += double(weight[(std::size_t(i) * c.out + o) * 4 + k]) * c.x[std::size_t(twice / 2) * c.in + i];
          } else {
            const int l = stride * m + k - pad;
            if (l < 0 || l >= c.length) continue;
            sum += double(weight[(std::size_t(o) * c.in + i) * c.kernel + k]) * c.x[std::size_t(l) * c.in + i];
          }
        }
      }
      y[std::size_t(m) * c.out + o] = sum;
    }
  }
  return y;
}

double max_abs(const std::vector<float>& v) {
  double m = 0;
  for (float f : v) m = std::max(m, std::fabs(double(f)));
  return m;
}

std::vector<Conv1dCase> random_cases() {
  return {random_case(Conv1dKind::kSame, 21, 14, 5, 16, 1), random_case(Conv1dKind::kSame, 64, 48, 3, 8, 2),
          random_case(Conv1dKind::kSame, 17, 33, 1, 100, 3), random_case(Conv1dKind::kSame, 8, 16, 5, 1, 4),
          random_case(Conv1dKind::kSame, 30, 20, 5, 23, 5), random_case(Conv1dKind::kDownsample, 40, 24, 3, 16, 6),
          random_case(Conv1dKind::kDownsample, 16, 16, 3, 7, 7), random_case(Conv1dKind::kUpsample, 32, 40, 4, 4, 8),
          random_case(Conv1dKind::kUpsample, 24, 16, 4, 13, 9)};
}

TEST(Conv1d, MatchesTorchConvAndConvTransposeOnEveryGoldenCase) {
  const std::pair<const char*, Conv1dKind> cases[] = {
      {"same_k5", Conv1dKind::kSame},         {"same_k3", Conv1dKind::kSame},    {"same_k1", Conv1dKind::kSame},
      {"same_k5_long", Conv1dKind::kSame},    {"downsample", Conv1dKind::kDownsample},
      {"upsample", Conv1dKind::kUpsample}};
  for (const auto& [name, kind] : cases) {
    const io::NpyArray w = io::read_npy(conv1d_golden(std::string(name) + ".weight"));
    const io::NpyArray x = io::read_npy(conv1d_golden(std::string(name) + ".x"));
    const std::vector<float> expected = io::read_npy(conv1d_golden(std::string(name) + ".y")).to_vector<float>();
    Conv1dCase c{kind, int(x.shape[1]), int(kind == Conv1dKind::kUpsample ? w.shape[1] : w.shape[0]), int(w.shape[2]),
           int(x.shape[0]), w.to_vector<float>(), io::read_npy(conv1d_golden(std::string(name) + ".bias")).to_vector<float>(),
           x.to_vector<float>()};
    const std::vector<float> y = run(pack(c, WeightFormat::kF32), c, 2);
    ASSERT_EQ(y.size(), expected.size()) << name;
    const double tolerance = 1e-6 * max_abs(expected) * std::sqrt(double(c.in * c.kernel));
    for (std::size_t j = 0; j < y.size(); ++j) ASSERT_NEAR(y[j], expected[j], tolerance) << name << " element " << j;
  }
}

TEST(Conv1d, MatchesTheDefinitionInDoubleForOddSizesAndLengths) {
  for (const Conv1dCase& c : random_cases()) {
    const std::vector<float> y = run(pack(c, WeightFormat::kF32), c, 1);
    const std::vector<double> expected = definition(c, c.weight);
    ASSERT_EQ(y.size(), expected.size());
    for (std::size_t j = 0; j < y.size(); ++j) {
      ASSERT_NEAR(y[j], expected[j], 8e-6 * std::sqrt(double(c.in * c.kernel))) << "in " << c.in << " element " << j;
    }
  }
}

TEST(Conv1d, RunsAnyLengthWhateverLengthItWasPackedFor) {
  for (Conv1dKind kind : {Conv1dKind::kSame, Conv1dKind::kDownsample, Conv1dKind::kUpsample}) {
    Conv1dCase c = random_case(kind, 12, 100, kind == Conv1dKind::kUpsample ? 4 : (kind == Conv1dKind::kSame ? 5 : 3), 4, 12);
    const PackedConv1d conv = pack(c, WeightFormat::kF32);  // packed for length 4
    for (int length : {1, 3, 4, 9, 16, 21}) {
      Conv1dCase run_case = random_case(kind, c.in, c.out, c.kernel, length, 13 + unsigned(length));
      run_case.weight = c.weight;
      run_case.bias = c.bias;
      const std::vector<float> y = run(conv, run_case, 2);
      const std::vector<double> expected = definition(run_case, run_case.weight);
      ASSERT_EQ(y.size(), expected.size());
      for (std::size_t j = 0; j < y.size(); ++j) ASSERT_NEAR(y[j], expected[j], 1e-4) << "length " << length;
    }
  }
}

TEST(Conv1d, Bf16WeightsGiveExactlyTheF32ResultOfTheRoundedWeights) {
  for (Conv1dCase c : random_cases()) {
    const std::vector<float> from_bf16 = run(pack(c, WeightFormat::kBF16), c, 1);
    for (float& w : c.weight) w = bf16_to_float(float_to_bf16(w));
    EXPECT_EQ(from_bf16, run(pack(c, WeightFormat::kF32), c, 1)) << "in " << c.in << " out " << c.out;
  }
}

// vdpbf16ps multiplies bf16 weights and inputs exactly and sums in float32: the double definition
// on the rounded operands, to float32 summation error (odd channel counts test the zero pair).
TEST(Conv1d, Bf16DotMatchesTheDefinitionOnBf16RoundedWeightsAndInputs) {
  if (!weight_format_supported(WeightFormat::kBF16Dot, cpu_features().best_isa())) GTEST_SKIP() << "no AVX512-BF16";
  for (Conv1dCase c : random_cases()) {
    const PackedConv1d conv = pack(c, WeightFormat::kBF16Dot);
    const std::vector<float> y = run(conv, c, 2);
    for (auto* v : {&c.weight, &c.x}) {
      for (float& f : *v) f = bf16_to_float(float_to_bf16(f));
    }
    const std::vector<double> expected = definition(c, c.weight);
    ASSERT_EQ(y.size(), expected.size());
    for (std::size_t j = 0; j < y.size(); ++j) {
      ASSERT_NEAR(y[j], expected[j], 8e-6 * std::sqrt(double(c.in * c.kernel))) << "in " << c.in << " element " << j;
    }
    EXPECT_EQ(run(conv, c, 1), y) << "1 vs 2 threads, in " << c.in;
    EXPECT_EQ(run(conv, c, 3), y) << "3 vs 2 threads, in " << c.in;
    EXPECT_THROW(pack(c, WeightFormat::kBF16Dot, nullptr, Bf16Layout::kCompact, Isa::kAvx2), Error);
  }
}

void expect_every_isa_gives_the_same_bits(const std::vector<Conv1dCase>& cases) {
  for (const Conv1dCase& c : cases) {
    for (WeightFormat format : {WeightFormat::kF32, WeightFormat::kBF16}) {
      const std::vector<float> reference = run(pack(c, format, nullptr, Bf16Layout::kCompact, Isa::kScalar), c, 1);
      for (Isa isa : test::available_isas()) {
        EXPECT_EQ(run(pack(c, format, nullptr, Bf16Layout::kCompact, isa), c, 1), reference)
            << isa_name(isa) << " in " << c.in;
      }
    }
  }
}

TEST(Conv1d, EveryIsaGivesTheSameBits) { expect_every_isa_gives_the_same_bits(random_cases()); }

// Packed for one or two outputs, blocks are interleaved and run side by side (AVX2: 4 or 2 in one
// pass; AVX-512: up to 16 or 8), as the U-Net's FiLM layers run; 7, 5 and 17 blocks leave single
// blocks over.
TEST(Conv1d, EveryIsaGivesTheSameBitsWithBlocksSideBySide) {
  expect_every_isa_gives_the_same_bits({random_case(Conv1dKind::kSame, 40, 100, 1, 1, 12),
                                        random_case(Conv1dKind::kSame, 33, 70, 3, 2, 13),
                                        random_case(Conv1dKind::kSame, 19, 260, 1, 1, 14)});
}

TEST(Conv1d, OneTwoAndThreeThreadsGiveTheSameBits) {
  const Conv1dCase c = random_case(Conv1dKind::kSame, 70, 100, 5, 16, 11);
  const PackedConv1d conv = pack(c, WeightFormat::kF32);
  const std::vector<float> one = run(conv, c, 1);
  EXPECT_EQ(run(conv, c, 2), one);
  EXPECT_EQ(run(conv, c, 3), one);
}

// Packing on a pool splits the groups between threads, each zeroing its own padding first (the
// plain layouts, byte for byte; the coded one below).
TEST(Conv1d, PackingOnAPoolGivesTheSameWeights) {
  ThreadPool pool(3);
  std::vector<WeightFormat> formats = {WeightFormat::kF32, WeightFormat::kBF16};
  if (weight_format_supported(WeightFormat::kBF16Dot, cpu_features().best_isa())) {
    formats.push_back(WeightFormat::kBF16Dot);
  }
  for (const Conv1dCase& c : random_cases()) {
    for (WeightFormat format : formats) {
      const PackedConv1d serial = pack(c, format, nullptr, Bf16Layout::kPlain);
      const PackedConv1d parallel = pack(c, format, &pool, Bf16Layout::kPlain);
      ASSERT_EQ(parallel.weight_bytes(), serial.weight_bytes());
      EXPECT_EQ(std::memcmp(parallel.block_weights(0), serial.block_weights(0), serial.weight_bytes()), 0)
          << weight_format_name(format) << " in " << c.in << " out " << c.out;
    }
  }
}

// Cases whose groups are 4 or 2 blocks (planned for 4 or 8 outputs), which kBF16Dot codes where it
// can: each kind and kernel size, last groups of fewer blocks (100 and 40 outputs), odd input
// channels.
std::vector<Conv1dCase> coded_cases() {
  return {random_case(Conv1dKind::kSame, 70, 100, 5, 4, 51),
          random_case(Conv1dKind::kSame, 17, 80, 1, 4, 52),
          random_case(Conv1dKind::kSame, 64, 64, 3, 4, 53),
          random_case(Conv1dKind::kDownsample, 33, 64, 3, 8, 54),
          random_case(Conv1dKind::kUpsample, 24, 64, 4, 2, 55),
          random_case(Conv1dKind::kSame, 70, 50, 5, 8, 61),
          random_case(Conv1dKind::kSame, 17, 40, 1, 8, 62),
          random_case(Conv1dKind::kSame, 40, 40, 3, 8, 63),
          random_case(Conv1dKind::kDownsample, 33, 40, 3, 16, 64),
          random_case(Conv1dKind::kUpsample, 24, 40, 4, 4, 65)};
}

// Weights over 60 octaves, zeros of both signs and the largest finite bf16: most units hold
// high bytes outside their group's table (groups of 4 blocks at length 4, of 2 at 8).
Conv1dCase wide_range_case(int length) {
  Conv1dCase c = random_case(Conv1dKind::kSame, 96, 64, 5, length, 56);
  std::mt19937 rng(57);
  std::uniform_int_distribution<int> octave(-50, 10);
  for (std::size_t i = 0; i < c.weight.size(); ++i) c.weight[i] = std::ldexp(c.weight[i], octave(rng));
  c.weight[0] = 0.0f;
  c.weight[1] = -0.0f;
  c.weight[2] = 3.38e38f;
  return c;
}

std::vector<float> run_at_length(const PackedConv1d& conv, Conv1dCase c, int length, int threads) {
  c.x = random_case(c.kind, c.in, c.out, c.kernel, length, 60 + unsigned(length)).x;
  c.length = length;
  return run(conv, c, threads);
}

// The coded layout decodes to the plain layout's vectors, so every output has the plain bits: at
// the planned length and others (chunks of 8, 4, 2 and 1 outputs, several chunks), on 1-3
// threads, whether or not a group's weights need exceptions.
TEST(Conv1d, CompactBf16DotWeightsGiveThePlainLayoutsBits) {
  if (!cpu_features().avx512_bf16 || !cpu_features().avx512_vbmi2) GTEST_SKIP() << "no AVX512-BF16 and VBMI2";
  std::vector<Conv1dCase> cases = coded_cases();
  cases.push_back(wide_range_case(4));
  cases.push_back(wide_range_case(8));
  for (const Conv1dCase& c : cases) {
    const PackedConv1d plain = pack(c, WeightFormat::kBF16Dot, nullptr, Bf16Layout::kPlain);
    const PackedConv1d compact = pack(c, WeightFormat::kBF16Dot);
    ASSERT_FALSE(plain.coded());
    ASSERT_TRUE(compact.coded()) << "in " << c.in << " out " << c.out;
    for (int length : {1, 2, 3, 4, 5, 8, 9, 17}) {
      const std::vector<float> expected = run_at_length(plain, c, length, 1);
      for (int threads : {1, 2, 3}) {
        EXPECT_EQ(run_at_length(compact, c, length, threads), expected)
            << "in " << c.in << " out " << c.out << " length " << length << ", " << threads << " threads";
      }
    }
  }
  for (int length : {4, 8}) {
    EXPECT_GT(pack(wide_range_case(length), WeightFormat::kBF16Dot).coded_weights().exception_count(), 10000u);
  }
}

// Weights of one scale, as a layer's are: 12 bits a weight and next to no exceptions, in groups of
// 4 and of 2 blocks. Groups of other sizes, and the formats read as floats, stay plain.
TEST(Conv1d, CompactBf16DotStreamsThreeQuartersOfThePlainBytes) {
  if (!cpu_features().avx512_bf16 || !cpu_features().avx512_vbmi2) GTEST_SKIP() << "no AVX512-BF16 and VBMI2";
  for (int length : {4, 8}) {
    const Conv1dCase c = random_case(Conv1dKind::kSame, 256, 256, 5, length, 58);
    const PackedConv1d compact = pack(c, WeightFormat::kBF16Dot);
    const PackedConv1d plain = pack(c, WeightFormat::kBF16Dot, nullptr, Bf16Layout::kPlain);
    ASSERT_TRUE(compact.coded()) << "length " << length;
    EXPECT_EQ(compact.coded_weights().blocks(), 16 / length);
    EXPECT_LE(double(compact.weight_bytes()), 0.751 * double(plain.weight_bytes())) << "length " << length;
    EXPECT_LE(double(compact.coded_weights().exception_count()), 1e-3 * double(c.weight.size()));
    EXPECT_FALSE(pack(c, WeightFormat::kBF16).coded());
    EXPECT_THROW(compact.block_weights(0), Error);
  }
  EXPECT_FALSE(pack(random_case(Conv1dKind::kSame, 256, 256, 5, 16, 59), WeightFormat::kBF16Dot).coded());
}

// Groups are coded in parallel when packing on a pool; their exception streams join in order.
TEST(Conv1d, CompactBf16DotPackedOnAPoolGivesTheSameResults) {
  if (!cpu_features().avx512_bf16 || !cpu_features().avx512_vbmi2) GTEST_SKIP() << "no AVX512-BF16 and VBMI2";
  ThreadPool pool(3);
  for (const Conv1dCase& c : {coded_cases()[0], coded_cases()[5], wide_range_case(4), wide_range_case(8)}) {
    const PackedConv1d serial = pack(c, WeightFormat::kBF16Dot);
    const PackedConv1d parallel = pack(c, WeightFormat::kBF16Dot, &pool);
    EXPECT_EQ(parallel.weight_bytes(), serial.weight_bytes());
    EXPECT_EQ(parallel.coded_weights().exception_count(), serial.coded_weights().exception_count());
    EXPECT_EQ(run(parallel, c, 2), run(serial, c, 2)) << "in " << c.in;
  }
}

// Benchmarks time a workspace's calls, in all and by input length; the timing is off by default
// and changes no result.
TEST(Conv1d, AWorkspaceTimesItsCallsOnlyWhenAsked) {
  const Conv1dCase c = random_case(Conv1dKind::kSame, 64, 96, 5, 16, 5);
  const PackedConv1d conv = pack(c, WeightFormat::kF32);
  ThreadPool pool(2);
  Conv1dWorkspace workspace;
  workspace.reserve(conv, c.length);
  std::vector<float> y(std::size_t(c.length) * c.out);
  EXPECT_EQ(workspace.phase_times(), nullptr);
  Conv1dPhaseTimes times;
  workspace.time_phases(&times);
  for (int call = 0; call < 3; ++call) conv1d(conv, c.x.data(), c.length, y.data(), workspace, pool);
  const std::vector<float> x_half(c.x.begin(), c.x.begin() + std::ptrdiff_t(c.x.size() / 2));
  conv1d(conv, x_half.data(), c.length / 2, y.data(), workspace, pool);
  EXPECT_EQ(times.calls(), 4u);
  EXPECT_GT(times.convolve_seconds(), 0.0);
  ASSERT_EQ(times.by_length.size(), 2u);
  const Conv1dPhaseTimes::Share& full = times.by_length.at(c.length);
  const Conv1dPhaseTimes::Share& half = times.by_length.at(c.length / 2);
  EXPECT_EQ(full.calls, 3u);
  EXPECT_EQ(half.calls, 1u);
  EXPECT_EQ(full.weight_bytes, 3.0 * double(conv.weight_bytes()));
  EXPECT_EQ(half.weight_bytes, double(conv.weight_bytes()));
  EXPECT_GT(full.seconds, 0.0);
  EXPECT_GT(half.seconds, 0.0);
  conv1d(conv, c.x.data(), c.length, y.data(), workspace, pool);
  EXPECT_EQ(y, run(conv, c, 2));
  workspace.time_phases(nullptr);
  conv1d(conv, c.x.data(), c.length, y.data(), workspace, pool);
  EXPECT_EQ(times.calls(), 5u);
}

struct Share {
  std::size_t first, end;
  bool operator<(const Share& o) const { return first < o.first; }
};

// Runs conv on c.x with an epilogue that records each share and copies what y holds in it then.
std::vector<Share> run_with_epilogue(const PackedConv1d& conv, const Conv1dCase& c, int threads, std::size_t align,
                                     std::vector<float>& y, std::vector<float>& seen) {
  ThreadPool pool(threads);
  Conv1dWorkspace workspace;
  workspace.reserve(conv, c.length);
  workspace.open(conv, c.length).write(c.x.data(), std::size_t(c.in), 0, std::size_t(c.in));
  const std::size_t out = std::size_t(c.out), length = std::size_t(conv.output_length(c.length));
  y.assign(length * out, 0.0f);
  seen.assign(y.size(), 0.0f);
  std::mutex mutex;
  std::vector<Share> shares;
  conv1d(conv, workspace, y.data(), pool, align, [&](std::size_t first, std::size_t end) {
    for (std::size_t l = 0; l < length; ++l) {
      std::copy(y.begin() + l * out + first, y.begin() + l * out + end, seen.begin() + l * out + first);
    }
    std::lock_guard<std::mutex> lock(mutex);
    shares.push_back({first, end});
  });
  std::sort(shares.begin(), shares.end());
  return shares;
}

// Each thread finishes its own channels before the join: its shares tile the output in whole
// multiples of the alignment, and each sees its channels computed. Where the aligned units do not
// split evenly (8 units of 64 channels for 3 threads; 48 channels, 11 units of 3 blocks of 16, for
// 2), the caller gets the whole output after the join.
TEST(Conv1d, EpiloguesGetComputedChannelsInAlignedSharesThatTileTheOutput) {
  const Conv1dCase c = random_case(Conv1dKind::kSame, 40, 512, 5, 16, 21);
  const PackedConv1d conv = pack(c, WeightFormat::kF32);
  const std::vector<float> expected = run(conv, c, 1);
  std::vector<float> y, seen;
  for (auto [threads, align, shares_wanted] : {std::tuple{1, 64, 1}, std::tuple{2, 64, 2}, std::tuple{4, 64, 4},
                                               std::tuple{3, 64, 1}, std::tuple{2, 48, 1}}) {
    const std::vector<Share> shares = run_with_epilogue(conv, c, threads, std::size_t(align), y, seen);
    ASSERT_EQ(shares.size(), std::size_t(shares_wanted)) << threads << " threads, align " << align;
    for (std::size_t s = 0; s < shares.size(); ++s) {
      EXPECT_EQ(shares[s].first, s == 0 ? 0 : shares[s - 1].end);
      EXPECT_EQ(shares[s].first % std::size_t(align), 0u);
    }
    EXPECT_EQ(shares.back().end, 512u);
    EXPECT_EQ(y, expected) << threads << " threads, align " << align;
    EXPECT_EQ(seen, expected) << threads << " threads, align " << align;
  }
}

// The U-Net's producers write the next input in pieces: two sources side by side (the up levels'
// concatenation), by channel ranges; and a 1x1 residual reads the rows written for a kernel-5 conv.
TEST(Conv1d, RowsWrittenInPiecesAndReadWithLessPaddingGiveTheWholeInputsResult) {
  std::vector<WeightFormat> formats = {WeightFormat::kF32, WeightFormat::kBF16};
  if (weight_format_supported(WeightFormat::kBF16Dot, cpu_features().best_isa())) {
    formats.push_back(WeightFormat::kBF16Dot);
  }
  const int half = 24, length = 8;
  const Conv1dCase wide = random_case(Conv1dKind::kSame, 2 * half, 32, 5, length, 31);
  const Conv1dCase narrow = random_case(Conv1dKind::kSame, 2 * half, 32, 1, length, 32);
  std::vector<float> left(std::size_t(half) * length), right(left.size());
  for (int l = 0; l < length; ++l) {
    for (int i = 0; i < half; ++i) {
      left[std::size_t(l * half + i)] = wide.x[std::size_t(l * 2 * half + i)];
      right[std::size_t(l * half + i)] = wide.x[std::size_t(l * 2 * half + half + i)];
    }
  }
  Conv1dCase narrow_on_wide_x = narrow;
  narrow_on_wide_x.x = wide.x;
  ThreadPool pool(2);
  for (WeightFormat format : formats) {
    const PackedConv1d k5 = pack(wide, format), k1 = pack(narrow_on_wide_x, format);
    Conv1dWorkspace workspace;
    workspace.reserve(k5, length);
    const Conv1dRows rows = workspace.open(k5, length);
    for (std::size_t first : {0, 10}) {
      const std::size_t end = first == 0 ? 10 : std::size_t(half);
      rows.write(left.data(), std::size_t(half), first, end);
      rows.write(right.data(), std::size_t(half), first, end, std::size_t(half));
    }
    std::vector<float> y(std::size_t(length) * 32);
    conv1d(k5, workspace, y.data(), pool);
    EXPECT_EQ(y, run(k5, wide, 2)) << weight_format_name(format);
    conv1d(k1, workspace, y.data(), pool);
    EXPECT_EQ(y, run(k1, narrow_on_wide_x, 2)) << weight_format_name(format);
  }
}

TEST(Conv1d, RefusesRowsThatAreNotItsInput) {
  const Conv1dCase c = random_case(Conv1dKind::kSame, 40, 32, 5, 8, 41);
  const PackedConv1d conv = pack(c, WeightFormat::kF32);
  const PackedConv1d wider = pack(random_case(Conv1dKind::kSame, 48, 32, 5, 8, 42), WeightFormat::kF32);
  const PackedConv1d k1 = pack(random_case(Conv1dKind::kSame, 40, 32, 1, 8, 43), WeightFormat::kF32);
  ThreadPool pool(1);
  Conv1dWorkspace workspace;
  workspace.reserve(wider, 8);
  std::vector<float> y(8 * 32);
  workspace.open(wider, 8);
  EXPECT_THROW(conv1d(conv, workspace, y.data(), pool), Error);  // rows of 48 channels, not 40
  workspace.open(k1, 8);
  EXPECT_THROW(conv1d(conv, workspace, y.data(), pool), Error);  // padded by 0, not 2
  const Conv1dRows rows = workspace.open(conv, 8);
  EXPECT_THROW(rows.write(c.x.data(), 40, 0, 40, 8), Error);  // channels 8..48 of 40
  Conv1dWorkspace unreserved;
  EXPECT_THROW(unreserved.open(conv, 8), Error);
  if (weight_format_supported(WeightFormat::kBF16Dot, cpu_features().best_isa())) {
    const PackedConv1d dot = pack(c, WeightFormat::kBF16Dot);
    Conv1dWorkspace pairs;
    pairs.reserve(dot, 8);
    const Conv1dRows pair_rows = pairs.open(dot, 8);
    EXPECT_THROW(pair_rows.write(c.x.data(), 40, 1, 11), Error);  // from the middle of a pair
    EXPECT_THROW(conv1d(conv, pairs, y.data(), pool), Error);      // f32 weights on bf16 pairs
  }
}

TEST(Conv1d, RejectsKernelSizesItHasNoMicrokernelFor) {
  const std::vector<float> w(4 * 4 * 7), b(4);
  EXPECT_THROW(PackedConv1d::conv(w.data(), b.data(), 4, 4, 7, Conv1dKind::kSame, WeightFormat::kF32, 16), Error);
  EXPECT_THROW(PackedConv1d::conv(w.data(), b.data(), 4, 4, 5, Conv1dKind::kDownsample, WeightFormat::kF32, 16), Error);
}

}  // namespace
}  // namespace remapdp::nn
