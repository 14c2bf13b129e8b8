// Conv1d and ConvTranspose1d at batch 1 over short sequences, weights packed once at load.
//
// At batch 1 a convolution is bound by reading its weights: every weight is read once per call,
// for all output positions at once (conv1d_microkernels.hpp), and the blocks of 16 output channels
// are split statically across the thread pool, so results do not depend on the thread count.
// Activations are position-major, [length][channels] row-major, like a (T, D) action sequence.
#pragma once

#include <algorithm>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "remapdp/core/aligned_buffer.hpp"
#include "remapdp/core/bf16.hpp"
#include "remapdp/core/error.hpp"
#include "remapdp/core/isa.hpp"
#include "remapdp/core/thread_pool.hpp"
#include "remapdp/nn/kernels/conv1d_coded_weights.hpp"
#include "remapdp/nn/kernels/conv1d_kernels.hpp"
#include "remapdp/nn/kernels/microkernels.hpp"
#include "remapdp/nn/kernels/packed_matrix.hpp"

namespace remapdp::nn {

// How kBF16Dot weights are kept. kCompact: with each weight's high byte in a 4-bit code
// (conv1d_coded_weights.hpp) wherever the CPU decodes it (AVX512-VBMI2) and a group's 2 or 4
// blocks run side by side (the U-Net's 8- and 4-position levels), else as kPlain: every weight's
// 16 bits. Both give the same bits; kCompact streams 0.75 of the bytes.
enum class Bf16Layout { kCompact, kPlain };

class PackedConv1d {
 public:
  PackedConv1d() = default;

  // `length` is the input length the convolution will mostly run on: it sets how many blocks are
  // interleaved (any length runs, the planned one fastest). `pool` (optional) packs the groups in
  // parallel; `layout` applies to kBF16Dot; `isa` sets the packing, which layouts run and
  // the microkernels every call runs.

  // PyTorch Conv1d weight (out, in, K) row-major and bias (out); kind kSame or kDownsample.
  static PackedConv1d conv(const float* weight, const float* bias, int out_channels, int in_channels, int kernel,
                           Conv1dKind kind, WeightFormat format, int length, ThreadPool* pool = nullptr,
                           Bf16Layout layout = Bf16Layout::kCompact, Isa isa = cpu_features().best_isa()) {
    require(kind != Conv1dKind::kUpsample, "PackedConv1d::conv: use conv_transpose for upsampling");
    require(kind == Conv1dKind::kSame ? (kernel == 1 || kernel == 3 || kernel == 5) : kernel == 3,
            "PackedConv1d: kernel size ", kernel, " is not supported (same: 1, 3 or 5; downsample: 3)");
    PackedConv1d c(kind, out_channels, in_channels, kernel, format, length, layout, isa);
    c.pack(weight, bias, pool, [&](int o, int i, int k) { return (std::size_t(o) * in_channels + i) * kernel + k; });
    return c;
  }
  // PyTorch Linear weight (out, in), rows `row_stride` apart (0: in), and bias: a kernel-1 convolution.
  static PackedConv1d linear(const float* weight, const float* bias, int out_features, int in_features,
                             WeightFormat format, int length, std::size_t row_stride = 0,
                             ThreadPool* pool = nullptr, Bf16Layout layout = Bf16Layout::kCompact,
                             Isa isa = cpu_features().best_isa()) {
    PackedConv1d c(Conv1dKind::kSame, out_features, in_features, 1, format, length, layout, isa);
    const std::size_t stride = row_stride ? row_stride : std::size_t(in_features);
    c.pack(weight, bias, pool, [&](int o, int i, int) { return std::size_t(o) * stride + i; });
    return c;
  }
  // PyTorch ConvTranspose1d(kernel 4, stride 2, padding 1) weight (in, out, 4) and bias (out).
  static PackedConv1d conv_transpose(const float* weight, const float* bias, int in_channels, int out_channels,
                                     WeightFormat format, int length, ThreadPool* pool = nullptr,
                                     Bf16Layout layout = Bf16Layout::kCompact, Isa isa = cpu_features().best_isa()) {
    PackedConv1d c(Conv1dKind::kUpsample, out_channels, in_channels, 4, format, length, layout, isa);
    c.pack(weight, bias, pool, [&](int o, int i, int k) { return (std::size_t(i) * out_channels + o) * 4 + k; });
    return c;
  }

  Conv1dKind kind() const { return kind_; }
  // The ISA the weights were packed for, whose microkernels every call runs.
  Isa isa() const { return isa_; }
  const conv1d_detail::Conv1dKernels& kernels() const { return *kernels_; }
  int in_channels() const { return in_; }
  int out_channels() const { return out_; }
  int kernel() const { return kernel_; }
  WeightFormat format() const { return format_; }
  int padding() const { return kind_ == Conv1dKind::kSame ? kernel_ / 2 : 1; }
  int output_length(int length) const {
    if (kind_ == Conv1dKind::kDownsample) return (length - 1) / 2 + 1;
    return kind_ == Conv1dKind::kUpsample ? 2 * length : length;
  }
  int blocks() const { return (out_ + conv1d_detail::kLanes - 1) / conv1d_detail::kLanes; }
  // Blocks per group: their rows are interleaved, [in][tap][block][16 lanes], a power of two.
  int interleave() const { return interleave_; }
  int groups() const { return (blocks() + interleave_ - 1) / interleave_; }
  // Bytes streamed per call (padding included): the figure that bounds the call's time.
  std::size_t weight_bytes() const {
    return coded_ ? coded_weights_.bytes() : group_elements() * groups() * (is_bf16() ? 2 : 4);
  }
  // kBF16Dot weights kept as 4-bit codes of their high bytes (Bf16Layout::kCompact).
  bool coded() const { return coded_; }
  const conv1d_detail::CodedConv1dWeights& coded_weights() const { return coded_weights_; }
  // Block `block` of the group that holds it, at its first row (weights not coded).
  const void* block_weights(int block) const {
    require(!coded_, "PackedConv1d: coded weights have no plain rows");
    const std::size_t offset = group_elements() * std::size_t(block / interleave_) +
                               std::size_t(block % interleave_) * lane_elements();
    return is_bf16() ? static_cast<const void*>(bf16_.data() + offset)
                     : static_cast<const void*>(f32_.data() + offset);
  }
  // kBF16Dot: input channels the weights hold, padded to whole pairs with zeros.
  int stored_in_channels() const { return format_ == WeightFormat::kBF16Dot ? (in_ + 1) / 2 * 2 : in_; }
  const float* bias() const { return bias_.data(); }

 private:
  PackedConv1d(Conv1dKind kind, int out, int in, int kernel, WeightFormat format, int length, Bf16Layout layout,
               Isa isa)
      : kind_(kind),
        isa_(isa),
        kernels_(&conv1d_detail::conv1d_kernels(isa, kind, kernel)),
        out_(out),
        in_(in),
        kernel_(kernel),
        format_(format) {
    require(out >= 1 && in >= 1, "PackedConv1d: channel counts must be positive, got ", out, " x ", in);
    require(weight_format_supported(format, isa), "PackedConv1d: weight format ", weight_format_name(format),
            " needs AVX512-BF16, which this machine lacks");
    require(length >= 1, "PackedConv1d: planned length must be positive, got ", length);
    const int per_call = kernels_->blocks_per_call(kernels_->chunk_at(0, output_length(length)));
    interleave_ = std::min(per_call, blocks());
    while (interleave_ & (interleave_ - 1)) interleave_ &= interleave_ - 1;  // a power of two
    coded_ = layout == Bf16Layout::kCompact && format == WeightFormat::kBF16Dot &&
             conv1d_detail::codable_group(interleave_) && runs_avx512_vbmi2(isa);
  }

  bool is_bf16() const { return format_ != WeightFormat::kF32; }
  // Elements of one block's row: 16 lanes, times 2 channels per lane for kBF16Dot.
  std::size_t lane_elements() const {
    return std::size_t(conv1d_detail::kLanes) * (format_ == WeightFormat::kBF16Dot ? 2 : 1);
  }
  std::size_t group_elements() const {
    return std::size_t(stored_in_channels()) * kernel_ * interleave_ * conv1d_detail::kLanes;
  }

  // Per group: zero it (its padding lanes and channels stay zero), then walk the source in
  // (o, i, k) order and scatter into the blocks: a block being filled stays in cache, while
  // gathering 16 rows at once would touch 16 pages per packed vector. Coded groups are packed
  // plain into a scratch group first.
  template <typename Index>
  void pack(const float* weight, const float* bias, ThreadPool* pool, Index index) {
    const std::size_t group_size = group_elements();
    // Not zeroed here: each group's thread zeroes it below, so the packing threads share the
    // kernel's clearing of the freshly faulted pages.
    if (coded_) {
      coded_weights_.resize(std::size_t(groups()), std::size_t(stored_in_channels() / 2 * kernel_), interleave_);
    }
    else if (is_bf16()) bf16_.resize(group_size * groups());
    else f32_.resize(group_size * groups());
    std::vector<std::vector<std::uint8_t>> exceptions(coded_ ? std::size_t(groups()) : 0);
    auto fill = [&](std::size_t first_group, std::size_t end_group) {
      std::vector<std::uint16_t> scratch(coded_ ? group_size : 0);
      for (std::size_t g = first_group; g < end_group; ++g) {
        if (coded_) {
          fill_group(scratch.data(), g, weight, index);
          exceptions[g] = coded_weights_.code_group(g, scratch.data());
        } else if (is_bf16()) {
          fill_group(bf16_.data() + g * group_size, g, weight, index);
        } else {
          fill_group(f32_.data() + g * group_size, g, weight, index);
        }
      }
    };
    if (pool != nullptr) pool->parallel_for(std::size_t(groups()), fill);
    else fill(0, std::size_t(groups()));
    if (coded_) coded_weights_.set_exceptions(exceptions);
    bias_.resize(std::size_t(out_));
    std::copy(bias, bias + out_, bias_.begin());
  }

  static void store(float& packed, float w) { packed = w; }
  static void store(std::uint16_t& packed, float w) { packed = float_to_bf16(w); }

  // Group g's weights into `group` (group_elements() values, float or bf16 bits).
  template <typename T, typename Index>
  void fill_group(T* group, std::size_t g, const float* weight, Index index) const {
    std::fill(group, group + group_elements(), T{0});
    // Channels per lane (2 for kBF16Dot: channel i at half i % 2 of row i / 2).
    const int per_lane = int(lane_elements()) / conv1d_detail::kLanes;
    const std::size_t tap_step = std::size_t(interleave_) * lane_elements();
    const int outputs_per_group = interleave_ * conv1d_detail::kLanes;
    const int end_output = std::min(out_, int(g + 1) * outputs_per_group);
    for (int o = int(g) * outputs_per_group; o < end_output; ++o) {
      const std::size_t base = std::size_t(o / conv1d_detail::kLanes % interleave_) * lane_elements() +
                               std::size_t(o % conv1d_detail::kLanes) * per_lane;
      for (int i = 0; i < in_; ++i) {
        for (int k = 0; k < kernel_; ++k) {
          const std::size_t at = base + (std::size_t(i / per_lane) * kernel_ + k) * tap_step + i % per_lane;
          store(group[at], weight[index(o, i, k)]);
        }
      }
    }
  }

  Conv1dKind kind_ = Conv1dKind::kSame;
  Isa isa_ = Isa::kScalar;
  const conv1d_detail::Conv1dKernels* kernels_ = &conv1d_detail::conv1d_kernels(Isa::kScalar, Conv1dKind::kSame, 1);
  int out_ = 0, in_ = 0, kernel_ = 1, interleave_ = 1;
  WeightFormat format_ = WeightFormat::kF32;
  bool coded_ = false;
  AlignedBuffer<float> f32_;
  AlignedBuffer<std::uint16_t> bf16_;
  conv1d_detail::CodedConv1dWeights coded_weights_;
  AlignedBuffer<float> bias_;
};

namespace conv1d_detail {

// First padded input row a chunk of outputs starting at `first` reads.
inline int first_input(const PackedConv1d& conv, int first) {
  if (conv.kind() == Conv1dKind::kUpsample) return UpsampleTaps::first_input(first);
  return conv.kind() == Conv1dKind::kDownsample ? ConvTaps<3, 2>::first_input(first) : first;
}

}  // namespace conv1d_detail

// Told the time of each conv1d call on a workspace that is asked to time them (benchmarks:
// Conv1dPhaseTimes in conv1d_phase_times.hpp). Two clock reads per call more, on the caller's thread.
struct Conv1dCallTimer {
  virtual void add(int length, std::size_t weight_bytes, double seconds) = 0;

 protected:
  ~Conv1dCallTimer() = default;
};

namespace conv1d_detail {

// Channels [first, end) of x ([length][x_channels]) as rows at + first, ... of [pad | length | pad].
inline void write_float_rows(const float* x, std::size_t x_channels, int length, std::size_t first, std::size_t end,
                             std::size_t at, int pad, std::size_t stride, float* rows) {
  for (std::size_t i = first; i < end; ++i) {
    float* row = rows + (at + i) * stride;
    for (int p = 0; p < pad; ++p) row[p] = row[stride - 1 - p] = 0.0f;
    for (int l = 0; l < length; ++l) row[pad + l] = x[std::size_t(l) * x_channels + i];
  }
}
// The same as rows of bf16 channel pairs. Each position's channels are rounded in one vector pass
// into `staging` ([length][2 pairs], as the GEMMs round their activations; a zero completes an odd
// last pair), then transposed: rounding channel by channel down the strided columns of x is slow.
inline void write_pair_rows(const float* x, std::size_t x_channels, int length, std::size_t first, std::size_t end,
                            std::size_t at, int pad, std::size_t stride, std::size_t pairs, std::uint16_t* staging,
                            std::uint32_t* rows, const kernels::GemmKernels& rounding) {
  for (int l = 0; l < length; ++l) {
    rounding.round_row_to_bf16(x + std::size_t(l) * x_channels + first, end - first,
                               staging + std::size_t(l) * 2 * pairs + at + first);
  }
  for (std::size_t j = (at + first) / 2; j < (at + end + 1) / 2; ++j) {
    std::uint32_t* row = rows + j * stride;
    for (int p = 0; p < pad; ++p) row[p] = row[stride - 1 - p] = 0;
    for (int l = 0; l < length; ++l) {
      const std::uint16_t* pair = staging + (std::size_t(l) * pairs + j) * 2;
      row[pad + l] = std::uint32_t{pair[0]} | std::uint32_t{pair[1]} << 16;
    }
  }
}

}  // namespace conv1d_detail

// A convolution's input as its microkernels read it: one row per input channel of [pad | length |
// pad] floats, or per pair of channels of bf16 pairs for kBF16Dot. A view into a workspace's
// buffers (Conv1dWorkspace::open); threads may write disjoint channel ranges of it at once.
class Conv1dRows {
 public:
  int length() const { return length_; }
  int pad() const { return pad_; }
  std::size_t channels() const { return channels_; }
  bool pairs() const { return pair_rows_ != nullptr; }
  std::size_t stride() const { return std::size_t(length_) + 2 * std::size_t(pad_); }

  // Channels [first, end) of x, a [length][x_channels] activation, as input channels [at + first,
  // at + end). Bf16 pairs are written whole: at + first even, and end - first too unless at + end
  // is the last channel.
  void write(const float* x, std::size_t x_channels, std::size_t first, std::size_t end, std::size_t at = 0) const {
    require(first <= end && end <= x_channels && at + end <= channels_, "Conv1dRows: channels [", first, ", ", end,
            ") of ", x_channels, " at ", at, " do not fit ", channels_, " input channels");
    if (!pairs()) {
      return conv1d_detail::write_float_rows(x, x_channels, length_, first, end, at, pad_, stride(), float_rows_);
    }
    require((at + first) % 2 == 0 && ((end - first) % 2 == 0 || at + end == channels_),
            "Conv1dRows: bf16 channel pairs are written whole, from an even channel");
    conv1d_detail::write_pair_rows(x, x_channels, length_, first, end, at, pad_, stride(), (channels_ + 1) / 2,
                                   staging_, pair_rows_, *rounding_);
  }

  // Row 0 as a convolution padded by `padding` <= pad() reads it: from its first padding column.
  const float* float_rows(int padding) const { return float_rows_ + (pad_ - padding); }
  const std::uint32_t* pair_rows(int padding) const { return pair_rows_ + (pad_ - padding); }

 private:
  friend class Conv1dWorkspace;
  int length_ = 0, pad_ = 0;
  std::size_t channels_ = 0;
  float* float_rows_ = nullptr;
  std::uint32_t* pair_rows_ = nullptr;
  std::uint16_t* staging_ = nullptr;  // the rounded input, [length][2 pairs]
  const kernels::GemmKernels* rounding_ = nullptr;  // rounds it, by the convolution's ISA
};

// Scratch of conv1d calls: the rows of the input they read, sized by reserve() for every
// convolution and length the workspace will serve.
class Conv1dWorkspace {
 public:
  // The following calls add their phases to `times` (nullptr, the default: not timed).
  void time_phases(Conv1dCallTimer* times) { phase_times_ = times; }
  Conv1dCallTimer* phase_times() const { return phase_times_; }

  void reserve(const PackedConv1d& conv, int length) {
    const Sizes sizes = sizes_for(conv, length);
    padded_.resize(std::max(padded_.size(), sizes.floats));
    pairs_.resize(std::max(pairs_.size(), sizes.pairs));
    staging_.resize(std::max(staging_.size(), sizes.staging));
  }

  // The rows of `conv`'s input at `length`, to be written before conv1d reads them from here.
  // The previous rows' view no longer holds.
  Conv1dRows open(const PackedConv1d& conv, int length) {
    require(length >= 1, "Conv1dWorkspace: input length must be positive, got ", length);
    const bool pairs = conv.format() == WeightFormat::kBF16Dot;
    const Sizes sizes = sizes_for(conv, length);
    require(padded_.size() >= sizes.floats && pairs_.size() >= sizes.pairs && staging_.size() >= sizes.staging,
            "Conv1dWorkspace: not reserved for ", conv.in_channels(), " channels x length ", length,
            pairs ? " in bf16 pairs" : "");
    rows_ = Conv1dRows();
    rows_.length_ = length;
    rows_.pad_ = conv.padding();
    rows_.channels_ = std::size_t(conv.in_channels());
    if (pairs) {
      rows_.pair_rows_ = pairs_.data();
      rows_.staging_ = staging_.data();
      rows_.rounding_ = &kernels::gemm_kernels(conv.isa());
    } else {
      rows_.float_rows_ = padded_.data();
    }
    return rows_;
  }
  const Conv1dRows& rows() const { return rows_; }

 private:
  // Elements of each buffer the rows of conv's input at `length` take (0: a buffer the format
  // does not use).
  struct Sizes {
    std::size_t floats, pairs, staging;
  };
  static Sizes sizes_for(const PackedConv1d& conv, int length) {
    const std::size_t padded = std::size_t(length) + 2 * std::size_t(conv.padding());
    const std::size_t stored = std::size_t(conv.stored_in_channels());
    if (conv.format() != WeightFormat::kBF16Dot) return {std::size_t(conv.in_channels()) * padded, 0, 0};
    return {0, stored / 2 * padded, stored * std::size_t(length)};
  }

  AlignedBuffer<float> padded_;
  AlignedBuffer<std::uint32_t> pairs_;
  AlignedBuffer<std::uint16_t> staging_;
  Conv1dRows rows_;
  Conv1dCallTimer* phase_times_ = nullptr;
};

namespace conv1d_detail {

// One dot microkernel call, over `count` blocks from `block` on (a coded group, all of its blocks).
inline void run_dot(const PackedConv1d& conv, int chunk, int count, int block, const std::uint32_t* x,
                    std::size_t in_pairs, std::size_t stride, float* acc) {
  if (conv.coded()) {
    const std::size_t g = std::size_t(block / conv.interleave());
    const CodedConv1dWeights& w = conv.coded_weights();
    return conv.kernels().coded_kernel(chunk, conv.interleave())(w.units(g), w.table(g), w.exceptions(g), x,
                                                                 in_pairs, stride, acc);
  }
  conv.kernels().dot_kernel(chunk, count)(conv.block_weights(block), std::size_t(conv.interleave()), x, in_pairs,
                                          stride, acc);
}

// Groups a thread's share is counted in so that it holds whole multiples of `align` output
// channels, or 0 where the epilogue had better run after the join: where no whole groups make
// such a multiple, or where so coarse a unit leaves the threads' shares unequal (fused only when
// the units split evenly or each thread gets 8 or more, within an eighth of each other).
inline std::size_t epilogue_unit(const PackedConv1d& conv, std::size_t align, std::size_t threads) {
  const std::size_t group_channels = std::size_t(conv.interleave()) * kLanes;
  if (align <= group_channels) return group_channels % align == 0 ? 1 : 0;
  if (align % group_channels != 0) return 0;
  const std::size_t unit = align / group_channels;
  const std::size_t units = (std::size_t(conv.groups()) + unit - 1) / unit;
  return units % threads == 0 || units >= 8 * threads ? unit : 0;
}

// Blocks [begin, end) of conv at every output position into y, each block's outputs + bias.
inline void convolve_blocks(const PackedConv1d& conv, const Conv1dRows& rows, std::size_t begin, std::size_t end,
                            float* y) {
  const bool dot = conv.format() == WeightFormat::kBF16Dot;
  const bool bf16 = conv.format() == WeightFormat::kBF16;
  const std::size_t out = std::size_t(conv.out_channels());
  const std::size_t group = std::size_t(conv.interleave());
  const std::size_t stride = rows.stride();
  const std::size_t in_pairs = std::size_t(conv.stored_in_channels() / 2);
  const int out_length = conv.output_length(rows.length());
  const Conv1dKernels& kernels = conv.kernels();
  alignas(64) float acc[16 * kLanes];
  for (int first = 0; first < out_length;) {
    // A coded group's blocks run side by side, whatever the chunk: threads get whole groups.
    const int chunk = conv.coded() ? std::min(coded_max_chunk(int(group)), kernels.chunk_at(first, out_length))
                                   : kernels.chunk_at(first, out_length);
    const std::size_t side = std::min<std::size_t>(std::size_t(kernels.blocks_per_call(chunk)), group);
    const std::size_t first_row = std::size_t(first_input(conv, first));
    for (std::size_t b = begin; b < end;) {
      const bool side_by_side = conv.coded() || (b + side <= end && b % side == 0);
      const std::size_t count = side_by_side ? side : 1;
      if (dot) {
        run_dot(conv, chunk, int(count), int(b), rows.pair_rows(conv.padding()) + first_row, in_pairs, stride, acc);
      } else {
        kernels.plain_kernel(bf16, chunk, int(count))(conv.block_weights(int(b)), group, rows.float_rows(conv.padding()) + first_row,
               std::size_t(conv.in_channels()), stride, acc);
      }
      for (std::size_t n = 0, stored = std::min(count, end - b); n < stored; ++n, ++b) {
        const std::size_t o0 = b * kLanes;
        const std::size_t lanes = std::min<std::size_t>(kLanes, out - o0);
        for (int c = 0; c < chunk; ++c) {
          float* row = y + std::size_t(first + c) * out + o0;
          const float* sum = acc + (n * chunk + c) * kLanes;
          for (std::size_t lane = 0; lane < lanes; ++lane) row[lane] = sum[lane] + conv.bias()[o0 + lane];
        }
      }
    }
    first += chunk;
  }
}

}  // namespace conv1d_detail

// y[l][o] = bias[o] + conv(x)[l][o] for the x whose rows `input` holds (written into its open()
// view); y is [output_length][out_channels]. Before the join, each thread calls epilogue(first,
// end) on the output channels it computed: disjoint ranges covering [0, out_channels), each whole
// multiples of `align` channels (the last may end at out_channels), so that a thread can normalise,
// activate and lay out the next convolution's input from what its own cache holds. Where the
// blocks do not split into such shares evenly enough (conv1d_detail::epilogue_unit), the caller
// runs epilogue(0, out_channels) after the join instead. The microkernels are those of the ISA the
// convolution was packed for; every ISA gives the same bits, as does every thread count.
template <typename Epilogue>
void conv1d(const PackedConv1d& conv, const Conv1dWorkspace& input, float* y, ThreadPool& pool, std::size_t align,
            Epilogue&& epilogue) {
  using namespace conv1d_detail;
  const Conv1dRows& rows = input.rows();
  const bool dot = conv.format() == WeightFormat::kBF16Dot;
  require(rows.channels() == std::size_t(conv.in_channels()) && rows.pairs() == dot && rows.pad() >= conv.padding(),
          "conv1d: the workspace holds rows of ", rows.channels(), " channels", rows.pairs() ? " in bf16 pairs" : "",
          " padded by ", rows.pad(), ", not this convolution's input (", conv.in_channels(), " channels",
          dot ? " in bf16 pairs" : "", ", padding ", conv.padding(), ")");
  require(align >= 1, "conv1d: epilogue channel alignment must be positive");
  const std::size_t out = std::size_t(conv.out_channels());
  const std::size_t group = std::size_t(conv.interleave());
  const std::size_t blocks = std::size_t(conv.blocks()), groups = std::size_t(conv.groups());
  const std::size_t fused_unit = epilogue_unit(conv, align, std::size_t(pool.size()));
  const std::size_t unit = fused_unit != 0 ? fused_unit : 1;
  using Clock = std::chrono::steady_clock;
  Conv1dCallTimer* times = input.phase_times();
  const Clock::time_point dispatch = times != nullptr ? Clock::now() : Clock::time_point{};
  // Threads get whole units of groups; a microkernel call runs up to `group` blocks of one group
  // side by side.
  pool.parallel_for((groups + unit - 1) / unit, [&](std::size_t begin, std::size_t end) {
    const std::size_t first_group = begin * unit, end_group = std::min(groups, end * unit);
    convolve_blocks(conv, rows, first_group * group, std::min(blocks, end_group * group), y);
    if (fused_unit != 0) epilogue(first_group * group * kLanes, std::min(out, end_group * group * kLanes));
  });
  if (fused_unit == 0) epilogue(std::size_t{0}, out);
  if (times != nullptr)
    times->add(rows.length(), conv.weight_bytes(), std::chrono::duration<double>(Clock::now() - dispatch).count());
}

// The same, nothing done before the join.
inline void conv1d(const PackedConv1d& conv, const Conv1dWorkspace& input, float* y, ThreadPool& pool) {
  conv1d(conv, input, y, pool, 1, [](std::size_t, std::size_t) {});
}

// y = conv(x), x [length][in_channels]: its rows written into `workspace` on the caller's thread.
inline void conv1d(const PackedConv1d& conv, const float* x, int length, float* y, Conv1dWorkspace& workspace,
                   ThreadPool& pool) {
  const std::size_t in = std::size_t(conv.in_channels());
  workspace.open(conv, length).write(x, in, 0, in);
  conv1d(conv, workspace, y, pool);
}

}  // namespace remapdp::nn
