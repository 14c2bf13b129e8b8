// ConditionalUnet1D: Diffusion Policy's FiLM-conditioned 1-D U-Net, the noise predictor of the
// action head (published-semantics.md §2), at batch 1, every size from the model config's "unet" block.
//
// FiLM outside the denoising loop. Each residual block's cond encoder is Linear(Mish(c)) with
// c = [step embedding | global condition]; since Mish acts elementwise, Mish(c) = [Mish(s) | Mish(g)]
// and Linear(Mish(c)) = W_s Mish(s) + (W_g Mish(g) + b). The first term depends on the timestep
// only and is tabulated for every training timestep at load; the second is computed once per
// set_global_condition(). A step adds the two and reads no FiLM matrix. The float sum is split
// where PyTorch's single GEMM is not, so results differ from PyTorch in summation order only.
//
// Activations are position-major [length][channels], the layout of the (horizon, action_dim) input.
// Convolutions run in the requested WeightFormat: kBF16Dot rounds each conv's input to bf16 too,
// which a step needs: widening bf16 weights costs as much arithmetic as the f32 multiply itself.
//
// Each convolution's threads finish the channels they computed before the join: GroupNorm + Mish,
// FiLM, the residual add and the next convolution's input rows (conv1d's epilogue), so a step has
// no serial work between its convolutions and no thread reads what another core just wrote. Two
// workspaces alternate: one holds the rows a convolution reads while its threads write the next's.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <string>
#include <vector>

#include "remapdp/core/aligned_buffer.hpp"
#include "remapdp/core/error.hpp"
#include "remapdp/core/thread_pool.hpp"
#include "remapdp/io/model_config.hpp"
#include "remapdp/io/published_names.hpp"
#include "remapdp/io/weights.hpp"
#include "remapdp/nn/kernels/conv1d.hpp"
#include "remapdp/nn/kernels/conv1d_groupnorm_mish.hpp"
#include "remapdp/nn/kernels/conv1d_phase_times.hpp"
#include "remapdp/nn/layers.hpp"
#include "remapdp/nn/weight_loader.hpp"

namespace remapdp::nn {

class ConditionalUnet1D {
 public:
  static constexpr int kFinalConvGroups = 8;

  // The U-Net of a file whose configuration holds its block ("unet", "horizon",
  // "scheduler.num_train_timesteps"), parsed here.
  ConditionalUnet1D(const io::Weights& weights, WeightFormat format, ThreadPool& pool,
                    const io::UnetNames& names = {})
      : ConditionalUnet1D(weights, io::UnetConfig::parse(io::ConfigReader(weights.model_config())), format, pool,
                          names) {}

  // Reads the U-Net tensors by their published `names` and packs them in `format`.
  ConditionalUnet1D(const io::Weights& weights, const io::UnetConfig& config, WeightFormat format, ThreadPool& pool,
                    const io::UnetNames& names = {})
      : config_(config), format_(format), pool_(pool) {
    const WeightLoader load(weights, packing_in(format_));
    const std::vector<int>& dims = config_.down_dims;
    const int levels = int(dims.size());
    int length = config_.horizon;
    int in = config_.input_dim;
    for (int d = 0; d < levels; ++d) {
      const std::size_t level = std::size_t(d);
      down_.push_back({make_block(load, names.down_block(level, 0), in, dims[d], length),
                       make_block(load, names.down_block(level, 1), dims[d], dims[d], length),
                       d + 1 < levels ? load_conv(load, names.downsample(level), dims[d], dims[d], 3,
                                                  Conv1dKind::kDownsample, length)
                                      : PackedConv1d()});
      if (d + 1 < levels) reserve(down_.back().resample, length);
      in = dims[d];
      if (d + 1 < levels) length /= 2;
    }
    for (int m = 0; m < 2; ++m) mid_.push_back(make_block(load, names.mid_block(m), in, in, length));
    // QUIRK (published): every up level ends in an Upsample (its `is_last` test never holds).
    for (int u = 0; u + 1 < levels; ++u) {
      const std::size_t level = std::size_t(u);
      const int out = dims[std::size_t(levels - 2 - u)];
      up_.push_back({make_block(load, names.up_block(level, 0), 2 * in, out, length),
                     make_block(load, names.up_block(level, 1), out, out, length),
                     load_conv_transpose(load, names.upsample(level), out, length)});
      reserve(up_.back().resample, length);
      in = out;
      length *= 2;
    }
    final_block_ =
        load_conv(load, names.final_block_conv(), dims[0], dims[0], config_.kernel_size, Conv1dKind::kSame, length);
    final_norm_ = load_group_norm(load, names.final_block_norm(), dims[0]);
    final_conv_ = load_conv(load, names.final_projection(), config_.input_dim, dims[0], 1, Conv1dKind::kSame, length);
    reserve(final_block_, length);
    reserve(final_conv_, length);
    allocate();
    tabulate_step_film(load, names);
  }

  const io::UnetConfig& config() const { return config_; }
  WeightFormat format() const { return format_; }
  // Conv weight bytes one predict_noise() streams (the FiLM matrices are not read per step).
  std::size_t weight_bytes_per_step() const {
    std::size_t bytes = final_block_.weight_bytes() + final_conv_.weight_bytes();
    for (const auto* levels : {&down_, &up_}) {
      for (const Level& level : *levels) {
        bytes += block_bytes(level.first) + block_bytes(level.second) + level.resample.weight_bytes();
      }
    }
    for (const ResidualBlock& b : mid_) bytes += block_bytes(b);
    return bytes;
  }

  // Packed weight bytes held: a step's and FiLM's global part, which each chunk streams once.
  std::size_t weight_bytes() const {
    std::size_t bytes = weight_bytes_per_step();
    for_each_block([&](const ResidualBlock& b) { bytes += b.film_global.weight_bytes(); });
    return bytes;
  }

  // FiLM's global part for the following predict_noise() calls; `cond` holds global_cond_dim floats.
  void set_global_condition(const float* cond) {
    std::copy(cond, cond + config_.global_cond_dim, mish_cond_.begin());
    mish(mish_cond_.data(), mish_cond_.size());
    for_each_block([&](const ResidualBlock& b) {
      conv1d(b.film_global, mish_cond_.data(), 1, film_global_.data() + b.film_offset, conv_ws_[0], pool_);
    });
    has_condition_ = true;
  }

  // The convolutions of the following calls add their phases to `times` (nullptr: not timed);
  // for benchmarks.
  void time_convolutions(Conv1dPhaseTimes* times) {
    for (Conv1dWorkspace& ws : conv_ws_) ws.time_phases(times);
  }

  // eps = U-Net(x, timestep); x and eps are [horizon][input_dim] row-major. Does not allocate.
  void predict_noise(const float* x, int timestep, float* eps) {
    require(has_condition_, "ConditionalUnet1D: set_global_condition() must come before predict_noise()");
    require(timestep >= 0 && timestep < config_.num_train_timesteps, "ConditionalUnet1D: timestep ", timestep,
            " outside [0, ", config_.num_train_timesteps, ")");
    const float* step = film_table_.data() + std::size_t(timestep) * film_width_;
    for (std::size_t j = 0; j < film_width_; ++j) film_now_[j] = step[j] + film_global_[j];

    int length = config_.horizon;
    current_ = 0;
    conv_ws_[0].open(down_.front().first.conv0, length).write(x, std::size_t(config_.input_dim), 0,
                                                           std::size_t(config_.input_dim));
    float* running = act_.running.data();
    for (std::size_t d = 0; d < down_.size(); ++d) {
      const bool last = d + 1 == down_.size();
      run_block(down_[d].first, d == 0 ? x : running, length, act_.between_blocks.data(),
                {&down_[d].second.conv0});
      run_block(down_[d].second, act_.between_blocks.data(), length, skips_[d].data(),
                {last ? &mid_[0].conv0 : &down_[d].resample});
      if (!last) {
        run_resample(down_[d].resample, length, running, {&down_[d + 1].first.conv0});
        length /= 2;
      }
    }
    run_block(mid_[0], skips_.back().data(), length, act_.between_blocks.data(), {&mid_[1].conv0});
    run_block(mid_[1], act_.between_blocks.data(), length, running, up_input(0));
    for (std::size_t u = 0; u < up_.size(); ++u) {
      const ResidualBlock& first = up_[u].first;
      run_block(first, first.in == first.out ? concatenate(running, skip_of(u), length, first.in / 2) : nullptr,
                length, act_.between_blocks.data(), {&up_[u].second.conv0});
      run_block(up_[u].second, act_.between_blocks.data(), length, act_.before_upsample.data(), {&up_[u].resample});
      run_resample(up_[u].resample, length, running, up_input(u + 1));
      length *= 2;
    }
    // QUIRK (published): final_conv's Conv1dBlock keeps its default 8 groups, whatever n_groups says.
    const Conv1dRows final_rows = conv_ws_[1 - current_].open(final_conv_, length);
    convolve(final_block_, conv_ws_[current_], act_.between_blocks.data(),
             {&final_norm_, kFinalConvGroups, nullptr, nullptr, &final_rows, nullptr});
    current_ = 1 - current_;
    conv1d(final_conv_, conv_ws_[current_], eps, pool_);
  }

 private:
  struct GroupNorm {
    AlignedBuffer<float> gamma, beta;
  };
  struct ResidualBlock {
    std::string name;  // published: "model.down_modules.0.1"
    int in = 0, out = 0;
    PackedConv1d conv0, conv1, residual;  // residual: 1x1 when in != out, else identity
    GroupNorm norm0, norm1;
    PackedConv1d film_global;             // W_g and the bias; W_s lives in the table
    std::size_t film_offset = 0;          // into film_*_: [scale (out) |] shift (out)
  };
  struct Level {
    ResidualBlock first, second;
    PackedConv1d resample;  // Downsample / Upsample; empty at the last down level
  };

  static PackingOptions packing_in(WeightFormat format) {
    PackingOptions packing;
    packing.format = format;
    return packing;
  }

  // The layers of the published modules `name`, packed in the loader's format on the pool's threads.
  PackedConv1d load_conv(const WeightLoader& load, const std::string& name, int out, int in, int kernel,
                         Conv1dKind kind, int length) {
    const WeightLoader::Floats w = load.floats(name + ".weight", {out, in, kernel});
    const WeightLoader::Floats b = load.floats(name + ".bias", {out});
    return PackedConv1d::conv(w.data, b.data, out, in, kernel, kind, load.packing().format, length, &pool_);
  }
  PackedConv1d load_conv_transpose(const WeightLoader& load, const std::string& name, int channels, int length) {
    const WeightLoader::Floats w = load.floats(name + ".weight", {channels, channels, 4});
    const WeightLoader::Floats b = load.floats(name + ".bias", {channels});
    return PackedConv1d::conv_transpose(w.data, b.data, channels, channels, load.packing().format, length, &pool_);
  }
  PackedConv1d load_linear(const WeightLoader& load, const std::string& name, int out, int in, int length) {
    const WeightLoader::Floats w = load.floats(name + ".weight", {out, in});
    const WeightLoader::Floats b = load.floats(name + ".bias", {out});
    return PackedConv1d::linear(w.data, b.data, out, in, load.packing().format, length, 0, &pool_);
  }
  static GroupNorm load_group_norm(const WeightLoader& load, const std::string& name, int channels) {
    GroupNorm n;
    for (auto [buffer, suffix] : {std::pair{&n.gamma, ".weight"}, std::pair{&n.beta, ".bias"}}) {
      const WeightLoader::Floats v = load.floats(name + suffix, {channels});
      buffer->resize(std::size_t(channels));
      std::copy(v.data, v.data + channels, buffer->begin());
    }
    return n;
  }

  static std::size_t block_bytes(const ResidualBlock& b) {
    return b.conv0.weight_bytes() + b.conv1.weight_bytes() + (b.in != b.out ? b.residual.weight_bytes() : 0);
  }

  int film_channels(int out) const { return config_.cond_predict_scale ? 2 * out : out; }
  int cond_dim() const { return config_.step_embed_dim + config_.global_cond_dim; }

  ResidualBlock make_block(const WeightLoader& load, const std::string& name, int in, int out, int length) {
    const io::ResidualBlockNames names{name};
    ResidualBlock b;
    b.name = name;
    b.in = in;
    b.out = out;
    b.conv0 = load_conv(load, names.conv(0), out, in, config_.kernel_size, Conv1dKind::kSame, length);
    b.norm0 = load_group_norm(load, names.norm(0), out);
    b.conv1 = load_conv(load, names.conv(1), out, out, config_.kernel_size, Conv1dKind::kSame, length);
    b.norm1 = load_group_norm(load, names.norm(1), out);
    if (in != out) b.residual = load_conv(load, names.residual_conv(), out, in, 1, Conv1dKind::kSame, length);
    const int film = film_channels(out);
    const WeightLoader::Floats w = load.floats(names.cond_encoder() + ".weight", {film, cond_dim()});
    const WeightLoader::Floats bias = load.floats(names.cond_encoder() + ".bias", {film});
    b.film_global = PackedConv1d::linear(w.data + config_.step_embed_dim, bias.data, film, config_.global_cond_dim,
                                         load.packing().format, 1, std::size_t(cond_dim()), &pool_);
    b.film_offset = film_width_;
    film_width_ += std::size_t(film);
    reserve(b.conv0, length);
    reserve(b.conv1, length);
    if (in != out) reserve(b.residual, length);
    reserve(b.film_global, 1);
    max_channels_ = std::max({max_channels_, std::size_t(in), std::size_t(out)});
    return b;
  }

  void reserve(const PackedConv1d& conv, int length) {
    for (Conv1dWorkspace& ws : conv_ws_) ws.reserve(conv, length);
  }

  template <typename Fn>
  void for_each_block(Fn&& fn) const {
    for (const Level& level : down_) {
      fn(level.first);
      fn(level.second);
    }
    for (const ResidualBlock& b : mid_) fn(b);
    for (const Level& level : up_) {
      fn(level.first);
      fn(level.second);
    }
  }

  void allocate() {
    const std::size_t elements = std::size_t(config_.horizon) * 2 * max_channels_;
    for (AlignedBuffer<float>* a : {&act_.running, &act_.between_blocks, &act_.concatenated, &act_.before_upsample,
                                    &act_.block_hidden, &act_.block_residual}) {
      a->resize(elements);
    }
    skips_.resize(down_.size());
    for (AlignedBuffer<float>& s : skips_) s.resize(elements);
    norm_scale_.resize(max_channels_);
    norm_shift_.resize(max_channels_);
    mish_cond_.resize(std::size_t(config_.global_cond_dim));
    film_global_.resize(film_width_);
    film_now_.resize(film_width_);
  }

  // Sinusoidal embedding of timestep t, in float32 as PyTorch computes it: [sin(t f_i) | cos(t f_i)],
  // f_i = exp(-i ln(10000) / (half - 1)).
  void sinusoidal_embedding(int t, float* out) const {
    const int half = config_.step_embed_dim / 2;
    const float scale = -float(std::log(10000.0) / (half - 1));
    for (int i = 0; i < half; ++i) {
      const float arg = float(t) * std::exp(float(i) * scale);
      out[i] = std::sin(arg);
      out[half + i] = std::cos(arg);
    }
  }

  // film_table_[t] = W_s Mish(diffusion_step_encoder(t)) for every block, every training timestep.
  void tabulate_step_film(const WeightLoader& load, const io::UnetNames& names) {
    const int T = config_.num_train_timesteps;
    const int dsed = config_.step_embed_dim;
    const PackedConv1d enc1 = load_linear(load, names.step_encoder_first_linear(), 4 * dsed, dsed, T);
    const PackedConv1d enc3 = load_linear(load, names.step_encoder_second_linear(), dsed, 4 * dsed, T);
    std::vector<float> embedding(std::size_t(T) * dsed), hidden(std::size_t(T) * 4 * dsed), step(std::size_t(T) * dsed);
    for (int t = 0; t < T; ++t) sinusoidal_embedding(t, embedding.data() + std::size_t(t) * dsed);
    Conv1dWorkspace ws;  // load-time only
    ws.reserve(enc1, T);
    ws.reserve(enc3, T);
    conv1d(enc1, embedding.data(), T, hidden.data(), ws, pool_);
    mish(hidden.data(), hidden.size());
    conv1d(enc3, hidden.data(), T, step.data(), ws, pool_);
    mish(step.data(), step.size());  // the cond encoder's Mish, step half

    film_table_.resize(std::size_t(T) * film_width_);
    std::vector<float> zero(film_width_, 0.0f), rows;
    for_each_block([&](const ResidualBlock& b) {
      const int film = film_channels(b.out);
      const WeightLoader::Floats w =
          load.floats(io::ResidualBlockNames{b.name}.cond_encoder() + ".weight", {film, cond_dim()});
      const PackedConv1d film_step = PackedConv1d::linear(w.data, zero.data(), film, dsed, load.packing().format, T,
                                                          std::size_t(cond_dim()), &pool_);
      ws.reserve(film_step, T);
      rows.resize(std::size_t(T) * film);
      conv1d(film_step, step.data(), T, rows.data(), ws, pool_);
      for (int t = 0; t < T; ++t) {
        std::copy(rows.begin() + std::size_t(t) * film, rows.begin() + std::size_t(t + 1) * film,
                  film_table_.begin() + std::size_t(t) * film_width_ + b.film_offset);
      }
    });
  }

  // The convolution a block's output feeds, and where that input's channels come from: [0, out)
  // the output, then [out, 2 out) `skip` when set (the up levels' torch.cat((x, skip), dim=1)).
  struct NextInput {
    const PackedConv1d* conv;
    const float* skip = nullptr;
  };
  // The input of up level u's first block (past the last: final_conv's first convolution).
  NextInput up_input(std::size_t u) const {
    if (u == up_.size()) return {&final_block_};
    return {&up_[u].first.conv0, skip_of(u)};
  }
  const float* skip_of(std::size_t u) const { return skips_[down_.size() - 1 - u].data(); }

  // torch.cat((x, skip), dim=1) in float: only an identity residual reads it (the convolutions
  // read the rows their producers' epilogues wrote).
  float* concatenate(const float* x, const float* skip, int length, int half) {
    float* both = act_.concatenated.data();
    for (std::size_t l = 0; l < std::size_t(length); ++l) {
      std::copy(x + l * half, x + (l + 1) * half, both + 2 * half * l);
      std::copy(skip + l * half, skip + (l + 1) * half, both + 2 * half * l + half);
    }
    return both;
  }

  // What a convolution's threads do to the channels they computed, in this order; each part is
  // skipped when null.
  struct Epilogue {
    const GroupNorm* norm;
    int groups;              // of norm
    const float* film;       // [scale (out) |] shift (out)
    const float* residual;   // added, [length][out]
    const Conv1dRows* rows;  // the next convolution's input, written from the result
    const float* skip;       // the rest of that input (NextInput::skip)
  };

  // y = conv(the rows in `input`), then `e` on each thread's channels.
  void convolve(const PackedConv1d& conv, const Conv1dWorkspace& input, float* y, const Epilogue& e) {
    const std::size_t out = std::size_t(conv.out_channels());
    const std::size_t length = std::size_t(conv.output_length(input.rows().length()));
    const std::size_t align = e.norm != nullptr ? out / std::size_t(e.groups) : 1;
    conv1d(conv, input, y, pool_, align, [&](std::size_t first, std::size_t end) {
      if (e.norm != nullptr) {
        group_norm_mish(y, length, out, std::size_t(e.groups), 1e-5f, e.norm->gamma.data(), e.norm->beta.data(),
                        norm_scale_.data(), norm_shift_.data(), first, end);
      }
      for (std::size_t l = 0; l < length; ++l) {
        float* row = y + l * out;
        if (e.film != nullptr && config_.cond_predict_scale) {
          for (std::size_t c = first; c < end; ++c) row[c] = e.film[c] * row[c] + e.film[out + c];
        } else if (e.film != nullptr) {
          for (std::size_t c = first; c < end; ++c) row[c] += e.film[c];
        }
        if (e.residual != nullptr) {
          for (std::size_t c = first; c < end; ++c) row[c] += e.residual[l * out + c];
        }
      }
      if (e.rows != nullptr) {
        e.rows->write(y, out, first, end);
        if (e.skip != nullptr) e.rows->write(e.skip, out, first, end, out);
      }
    });
  }

  // y = block(x), from x's rows for b.conv0 in the current workspace, leaving next's input rows
  // there; x itself is read only by an identity residual. y must not alias x, the block's hidden or
  // its residual.
  void run_block(const ResidualBlock& b, const float* x, int length, float* y, const NextInput& next) {
    float* h = act_.block_hidden.data();
    Conv1dWorkspace& input = conv_ws_[current_];
    Conv1dWorkspace& hidden = conv_ws_[1 - current_];
    const Conv1dRows h_rows = hidden.open(b.conv1, length);
    convolve(b.conv0, input, h,
             {&b.norm0, config_.n_groups, film_now_.data() + b.film_offset, nullptr, &h_rows, nullptr});
    const float* residual = x;
    if (b.in != b.out) {
      conv1d(b.residual, input, act_.block_residual.data(), pool_);  // reads conv0's rows, padded more
      residual = act_.block_residual.data();
    }
    const Conv1dRows next_rows = input.open(*next.conv, length);
    convolve(b.conv1, hidden, y, {&b.norm1, config_.n_groups, nullptr, residual, &next_rows, next.skip});
  }

  // y = resample(x) from x's rows in the current workspace; then the other one, holding next's
  // input rows, is current.
  void run_resample(const PackedConv1d& conv, int length, float* y, const NextInput& next) {
    const Conv1dRows rows = conv_ws_[1 - current_].open(*next.conv, conv.output_length(length));
    convolve(conv, conv_ws_[current_], y, {nullptr, 0, nullptr, nullptr, &rows, next.skip});
    current_ = 1 - current_;
  }

  io::UnetConfig config_;
  WeightFormat format_;
  ThreadPool& pool_;
  std::vector<Level> down_, up_;
  std::vector<ResidualBlock> mid_;
  PackedConv1d final_block_, final_conv_;
  GroupNorm final_norm_;

  std::size_t film_width_ = 0;     // FiLM outputs of all blocks together
  std::size_t max_channels_ = 0;
  AlignedBuffer<float> film_table_;   // [num_train_timesteps][film_width_]
  AlignedBuffer<float> film_global_;  // W_g Mish(g) + b
  AlignedBuffer<float> film_now_;     // the sum for the current step
  AlignedBuffer<float> mish_cond_;
  bool has_condition_ = false;

  Conv1dWorkspace conv_ws_[2];
  int current_ = 0;  // the workspace holding the rows the next convolution reads
  // A step's activations, [length][channels] each; the skips are the down levels' outputs.
  struct Activations {
    AlignedBuffer<float> running;          // from level to level: the resamples' and the middle's output
    AlignedBuffer<float> between_blocks;   // a level's first block's output, its second block's input
    AlignedBuffer<float> concatenated;     // an up level's [input | skip], for an identity residual
    AlignedBuffer<float> before_upsample;  // an up level's second block's output
    AlignedBuffer<float> block_hidden;     // inside run_block: the first convolution's output
    AlignedBuffer<float> block_residual;   // inside run_block: the 1x1 residual convolution's output
  } act_;
  std::vector<AlignedBuffer<float>> skips_;
  AlignedBuffer<float> norm_scale_, norm_shift_;
};

}  // namespace remapdp::nn
