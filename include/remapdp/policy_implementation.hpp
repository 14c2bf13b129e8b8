// The implementation of remapdp::Policy (policy.hpp). policy.hpp includes it unless
// REMAPDP_SEPARATE_IMPLEMENTATION is defined; then exactly one file of the program includes it.
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "remapdp/core/error.hpp"
#include "remapdp/core/isa.hpp"
#include "remapdp/core/thread_pool.hpp"
#include "remapdp/diffusion/noise.hpp"
#include "remapdp/diffusion/sampler.hpp"
#include "remapdp/diffusion/scheduler.hpp"
#include "remapdp/geometry/observation_builder.hpp"
#include "remapdp/io/model_config.hpp"
#include "remapdp/io/model_spec.hpp"
#include "remapdp/io/rig_json.hpp"
#include "remapdp/io/weights.hpp"
#include "remapdp/nn/observation_encoder.hpp"
#include "remapdp/nn/unet1d.hpp"
#include "remapdp/policy.hpp"

#ifdef REMAPDP_SEPARATE_IMPLEMENTATION
#define REMAPDP_POLICY_INLINE
#else
#define REMAPDP_POLICY_INLINE inline
#endif

namespace remapdp {
namespace detail {

// What a Policy holds: its mapped weights, networks, workspaces and observation history.
class PolicyEngine {
 public:
  PolicyEngine(const std::string& model_path, const PolicyOptions& options)
      : weights_(io::Weights::open(model_path)),
        config_(io::checked_model_config(weights_)),
        pool_(options.pool ? options.pool : std::make_shared<ThreadPool>(options.threads)),
        context_{pool_.get(), cpu_features().best_isa()},
        builder_(network_rig(options.rig ? *options.rig : model_rig()), options.out_of_view),
        encoder_(weights_, config_, nn::PackingOptions{context_.isa, options.weights}),
        unet_(weights_, config_.unet, options.weights, *pool_),
        trained_(config_.scheduler, config_.horizon, config_.action_dim) {
    map_views_to_keys(model_path);
    for (std::size_t d : config_.lowdim_dims) state_dim_ += d;
    allocate();
  }

  PolicyEngine(const PolicyEngine&) = delete;  // holds views into its own mapped weights
  PolicyEngine& operator=(const PolicyEngine&) = delete;

  int horizon() const { return config_.horizon; }
  int n_obs_steps() const { return config_.n_obs_steps; }
  int n_action_steps() const { return config_.n_action_steps; }
  int action_dim() const { return config_.action_dim; }
  std::size_t state_dim() const { return state_dim_; }
  std::size_t feature_dim() const { return encoder_.feature_dim(); }
  std::size_t weight_bytes() const { return encoder_.weight_bytes() + unet_.weight_bytes(); }
  const geometry::Rig& rig() const { return builder_.rig(); }
  const io::ModelConfig& config() const { return config_; }
  const nlohmann::json& model_config() const { return weights_.model_config(); }
  const StageTimings& timings() const { return timings_; }
  // The views made by the last observe() from camera frames, in the rig's order.
  const std::vector<geometry::RenderedView>& last_views() const { return builder_.views(); }

  // Forgets the observation history (a new episode).
  void reset() { observed_ = 0; }

  // Runs whole control steps on `cameras` (every history slot, then one chunk with `sampler`) and
  // forgets them, so that each workspace is written once before the episode. Its noise is its own
  // (the caller's source is not drawn from); the history is left empty, as reset() leaves it.
  void warm_up(const std::vector<geometry::RgbdFrame>& cameras, const SamplerOptions& sampler = {}) {
    const std::vector<float> state(state_dim_, 0.0f);
    for (std::size_t slot = 0; slot < history_.size(); ++slot) observe(cameras, state.data(), state.size());
    diffusion::GaussianNoise noise(0);
    predict(noise, sampler);
    reset();
  }

  // One control step: the cameras are fused and reprojected, the frame encoded and kept.
  void observe(const std::vector<geometry::RgbdFrame>& cameras, const float* state, std::size_t state_size) {
    const auto start = Clock::now();
    const std::vector<geometry::RenderedView>& views = builder_.build(cameras, pool_.get());
    store_views(views, push_frame(state, state_size));
    timings_.reproject_ms = elapsed_ms(start);
    encode_history();
  }

  // One control step from views the caller made, one per rig view in the rig's order.
  void observe_views(const std::vector<ViewImages>& views, const float* state, std::size_t state_size) {
    require(views.size() == rig().views.size(), "observe_views: got ", views.size(), " views, the rig has ",
            rig().views.size());
    for (std::size_t v = 0; v < views.size(); ++v) check_view(views[v], rig().views[v].name);
    store_views(views, push_frame(state, state_size));
    timings_.reproject_ms = 0;
    encode_history();
  }

  // Samples an action chunk conditioned on the last n_obs_steps frames; throws rather than return a
  // non-finite action.
  const ActionChunk& predict(diffusion::NoiseSource& noise, const SamplerOptions& options = {},
                             const PredictControl& control = {}) {
    require(observed_ > 0, "predict: no frame observed yet; call observe() first");
    require(control.held_rows >= 0 && control.held_rows <= config_.n_action_steps, "predict: held_rows must be in [0, ",
            config_.n_action_steps, "] (n_action_steps), got ", control.held_rows);
    require(control.held_rows == 0 || control.held_actions != nullptr, "predict: held_rows ", control.held_rows,
            " without held_actions");
    const auto start = Clock::now();
    for (int i = 0; i < config_.n_obs_steps; ++i) {
      const float* feature = history_feature(static_cast<std::size_t>(i));
      std::copy(feature, feature + feature_dim(), condition_.begin() + static_cast<std::ptrdiff_t>(i * feature_dim()));
    }
    unet_.set_global_condition(condition_.data());
    diffusion::Sampler& sampler = sampler_for(options);
    sampler.sample(noise, [this](const float* x, int t, float* eps) { unet_.predict_noise(x, t, eps); },
                   sample_.data(), sample_control(control));
    unnormalize_actions();
    hold_exactly(control);
    timings_.sample_ms = elapsed_ms(start);
    return chunk_;
  }

  // Feature of history slot i (0 = oldest of the n_obs_steps frames the next predict() uses).
  const float* history_feature(std::size_t i) const { return record_at(i).feature.data(); }

 private:
  using Clock = std::chrono::steady_clock;

  struct FrameRecord {
    std::vector<AlignedBuffer<float>> rgb;        // per rgb key (sorted, if any): (3, H, W) raw 0..255 values
    std::vector<AlignedBuffer<float>> pointmaps;  // per pointmap key: (3, H, W)
    std::vector<float> state;
    std::vector<nn::RgbStatistics> statistics;    // per rgb key
    std::vector<nn::RgbDecisions> decisions;      // what `feature` was encoded with
    std::vector<float> feature;
    bool encoded = false;
  };

  static double elapsed_ms(Clock::time_point start) {
    return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  }

  geometry::Rig model_rig() const {
    const nlohmann::json& model = weights_.model_config();
    require(model.contains("rig"), weights_.path(), ": the model config has no rig");
    return io::rig_from_json(model.at("rig"), weights_.path() + ": rig");
  }

  // The network reads images in the checkpoint's channel order, whatever the rig file says.
  geometry::Rig network_rig(geometry::Rig rig) const {
    rig.channel_order = config_.channel_order == "bgr" ? geometry::ChannelOrder::kBgr : geometry::ChannelOrder::kRgb;
    require(rig.height == config_.image_height && rig.width == config_.image_width, "rig: image_size ", rig.width,
            "x", rig.height, " differs from the model's ", config_.image_width, "x", config_.image_height);
    return rig;
  }

  // Rig view NAME feeds keys pmp_NAME_plane and, if the model has rgb keys, NAME_plane; the
  // encoder takes keys sorted.
  void map_views_to_keys(const std::string& model_path) {
    const auto& views = builder_.rig().views;
    const auto& pointmap_keys = encoder_.pointmap_keys();
    require(views.size() == pointmap_keys.size(), model_path, ": the rig has ", views.size(), " views, the model ",
            pointmap_keys.size(), " pointmap keys");
    for (const geometry::RigView& view : views) {
      const auto key = std::find(pointmap_keys.begin(), pointmap_keys.end(), "pmp_" + view.name + "_plane");
      require(key != pointmap_keys.end(), model_path, ": rig view '", view.name,
              "' feeds no pointmap key (expected 'pmp_", view.name, "_plane')");
      const std::size_t k = static_cast<std::size_t>(key - pointmap_keys.begin());
      require(!encoder_.fuses_rgb() || encoder_.rgb_keys()[k] == view.name + "_plane", model_path,
              ": pointmap key '", *key, "' is paired with rgb key '",
              encoder_.fuses_rgb() ? encoder_.rgb_keys()[k] : "", "', expected '", view.name, "_plane'");
      key_of_view_.push_back(k);
    }
  }

  void allocate() {
    const std::size_t planes = 3 * encoder_.image_pixels();
    history_.resize(static_cast<std::size_t>(config_.n_obs_steps));
    const std::size_t rgb_keys = encoder_.rgb_keys().size();
    for (FrameRecord& r : history_) {
      r.rgb.resize(rgb_keys);
      r.pointmaps.resize(encoder_.views());
      for (auto& b : r.rgb) b.resize(planes);
      for (auto& b : r.pointmaps) b.resize(planes);
      r.state.resize(state_dim_);
      r.statistics.resize(rgb_keys);
      r.decisions.resize(rgb_keys);
      r.feature.resize(encoder_.feature_dim());
    }
    window_decisions_.resize(rgb_keys);
    condition_.resize(static_cast<std::size_t>(config_.n_obs_steps) * encoder_.feature_dim());
    sample_.resize(static_cast<std::size_t>(config_.horizon * config_.action_dim));
    held_.resize(static_cast<std::size_t>(config_.n_action_steps * config_.action_dim));
    chunk_.n_action_steps = config_.n_action_steps;
    chunk_.horizon = config_.horizon;
    chunk_.action_dim = config_.action_dim;
    chunk_.executed.resize(static_cast<std::size_t>(config_.n_action_steps * config_.action_dim));
    chunk_.trajectory.resize(sample_.size());
    observation_.rgb.resize(rgb_keys);
    observation_.pointmaps.resize(encoder_.views());
    observation_.lowdim.resize(encoder_.lowdim_keys().size());
  }

  // History slot i of the window (0 = oldest); slots before the first frame repeat it.
  std::size_t slot(std::size_t i) const {
    const std::size_t n = static_cast<std::size_t>(config_.n_obs_steps);
    const std::size_t missing = observed_ < n ? n - observed_ : 0;
    const std::size_t age = i < missing ? 0 : i - missing;  // frames after the oldest available
    const std::size_t oldest = observed_ < n ? 0 : observed_ - n;
    return (oldest + age) % n;
  }
  const FrameRecord& record_at(std::size_t i) const { return history_[slot(i)]; }

  FrameRecord& push_frame(const float* state, std::size_t state_size) {
    require(state != nullptr || state_size == 0, "observe: state pointer is null");
    require(state_size == state_dim_, "observe: the state has ", state_size, " values, the model expects ", state_dim_);
    for (std::size_t i = 0; i < state_size; ++i) {
      require(std::isfinite(state[i]), "observe: state[", i, "] is not finite");
    }
    FrameRecord& record = history_[observed_ % history_.size()];
    ++observed_;
    std::copy(state, state + state_size, record.state.begin());
    record.encoded = false;
    return record;
  }

  void check_view(const ViewImages& view, const std::string& name) const {
    const int w = rig().width, h = rig().height;
    require(view.rgb.type() == CV_8UC3 && view.rgb.cols == w && view.rgb.rows == h, "observe_views: view '", name,
            "': rgb must be CV_8UC3 ", w, "x", h);
    require(view.pointmap.type() == CV_32FC3 && view.pointmap.cols == w && view.pointmap.rows == h,
            "observe_views: view '", name, "': pointmap must be CV_32FC3 ", w, "x", h);
  }

  // HxWx3 interleaved images -> the encoder's (3, H, W) planes; rgb as its raw 0..255 values, which
  // the published normaliser is fitted on and applied to (and not at all for a model without rgb keys).
  // Every view into the record's planes, views in parallel (each writes its own key's planes).
  template <typename View>
  void store_views(const std::vector<View>& views, FrameRecord& record) {
    pool_->parallel_for(views.size(), [&](std::size_t begin, std::size_t end) {
      for (std::size_t v = begin; v < end; ++v) store_view(views[v].rgb, views[v].pointmap, v, record);
    });
  }

  void store_view(const cv::Mat& rgb, const cv::Mat& pointmap, std::size_t view, FrameRecord& record) const {
    const std::size_t key = key_of_view_[view];
    const std::size_t pixels = encoder_.image_pixels();
    if (encoder_.fuses_rgb()) to_planes<std::uint8_t>(rgb, record.rgb[key].data(), pixels);
    to_planes<float>(pointmap, record.pointmaps[key].data(), pixels);
  }
  template <typename T>
  static void to_planes(const cv::Mat& image, float* planes, std::size_t pixels) {
    for (int r = 0; r < image.rows; ++r) {
      const T* c = image.ptr<T>(r);
      for (int x = 0; x < image.cols; ++x) {
        const std::size_t at = static_cast<std::size_t>(r * image.cols + x);
        for (std::size_t ch = 0; ch < 3; ++ch) planes[ch * pixels + at] = static_cast<float>(c[3 * x + ch]);
      }
    }
  }

  nn::FrameObservation& observation_of(const FrameRecord& record) {
    for (std::size_t k = 0; k < record.rgb.size(); ++k) observation_.rgb[k] = record.rgb[k].data();
    for (std::size_t k = 0; k < encoder_.views(); ++k) observation_.pointmaps[k] = record.pointmaps[k].data();
    const float* state = record.state.data();
    for (std::size_t k = 0; k < encoder_.lowdim_keys().size(); ++k) {
      observation_.lowdim[k] = state;
      state += config_.lowdim_dims[k];
    }
    return observation_;
  }

  // The published code takes the RGB chain's "max > 1" decisions over all frames of the window,
  // so the newest frame is encoded with the window's decisions, and a cached frame is encoded
  // again only when the window's decisions differ from those it was encoded with.
  void encode_history() {
    const auto start = Clock::now();
    FrameRecord& newest = history_[(observed_ - 1) % history_.size()];
    encoder_.statistics(observation_of(newest), newest.statistics.data());
    const std::size_t window = std::min(observed_, history_.size());
    for (std::size_t k = 0; k < window_decisions_.size(); ++k) {
      nn::RgbStatistics merged;
      for (std::size_t i = 0; i < window; ++i) merged = merged.merged(history_[i].statistics[k]);
      window_decisions_[k] = merged.decisions();
    }
    timings_.frames_reencoded = 0;
    for (std::size_t i = 0; i < window; ++i) {
      FrameRecord& record = history_[i];
      if (record.encoded && record.decisions == window_decisions_) continue;
      if (record.encoded) ++timings_.frames_reencoded;
      encoder_.encode_frame(observation_of(record), window_decisions_.data(), record.feature.data(), context_);
      record.decisions = window_decisions_;
      record.encoded = true;
    }
    timings_.encode_ms = elapsed_ms(start);
  }

  diffusion::Sampler& sampler_for(const SamplerOptions& options) {
    if (options.kind == SamplerKind::kTrained) return trained_;
    require(options.steps >= 1 && options.steps <= trained_.scheduler().config().num_train_timesteps,
            "predict: DDIM steps must be in [1, ", trained_.scheduler().config().num_train_timesteps, "], got ",
            options.steps);
    if (!ddim_ || ddim_steps_ != options.steps) {
      ddim_.emplace(trained_.scheduler().config().ddim(options.steps), config_.horizon, config_.action_dim);
      ddim_steps_ = options.steps;
    }
    return *ddim_;
  }

  // The held rows normalised as training normalised actions (x * scale + offset), as the sampler's span.
  diffusion::SampleControl sample_control(const PredictControl& control) {
    const io::NormalizerConfig& action = config_.normalizer("action");
    const std::size_t dim = static_cast<std::size_t>(config_.action_dim);
    const std::size_t count = static_cast<std::size_t>(control.held_rows) * dim;
    for (std::size_t i = 0; i < count; ++i) {
      require(std::isfinite(control.held_actions[i]), "predict: held action ", i / dim, ", dimension ", i % dim,
              " is not finite");
      held_[i] = control.held_actions[i] * action.scale[i % dim] + action.offset[i % dim];
    }
    return {{executed_offset(), count, held_.data()}, control.cancel};
  }

  // Un-normalising may move a held value by a rounding; the caller gets back exactly what it gave.
  void hold_exactly(const PredictControl& control) {
    const std::size_t count = static_cast<std::size_t>(control.held_rows * config_.action_dim);
    std::copy(control.held_actions, control.held_actions + count, chunk_.executed.begin());
    std::copy(control.held_actions, control.held_actions + count,
              chunk_.trajectory.begin() + static_cast<std::ptrdiff_t>(executed_offset()));
  }

  // Where the executed rows start in the horizon: row n_obs_steps - 1.
  std::size_t executed_offset() const { return static_cast<std::size_t>((config_.n_obs_steps - 1) * config_.action_dim); }

  // (x - offset) / scale per action dimension, as the reference un-normalises.
  void unnormalize_actions() {
    const io::NormalizerConfig& action = config_.normalizer("action");
    for (int t = 0; t < config_.horizon; ++t) {
      for (int d = 0; d < config_.action_dim; ++d) {
        const std::size_t i = static_cast<std::size_t>(t * config_.action_dim + d);
        chunk_.trajectory[i] = (sample_[i] - action.offset[static_cast<std::size_t>(d)]) /
                               action.scale[static_cast<std::size_t>(d)];
        // A robot must never be handed a NaN: refuse the chunk instead.
        require(std::isfinite(chunk_.trajectory[i]), "predict: the sampled action at horizon row ", t,
                ", dimension ", d, " is ", chunk_.trajectory[i], ", not a finite value");
      }
    }
    const auto first = chunk_.trajectory.begin() + static_cast<std::ptrdiff_t>(executed_offset());
    std::copy(first, first + config_.n_action_steps * config_.action_dim, chunk_.executed.begin());
  }

  io::Weights weights_;
  io::ModelConfig config_;
  std::shared_ptr<ThreadPool> pool_;
  nn::Context context_;
  geometry::ObservationBuilder builder_;
  nn::ObservationEncoder encoder_;
  nn::ConditionalUnet1D unet_;
  diffusion::Sampler trained_;
  std::optional<diffusion::Sampler> ddim_;
  int ddim_steps_ = 0;

  std::size_t state_dim_ = 0;
  std::vector<std::size_t> key_of_view_;  // rig view v feeds rgb/pointmap key key_of_view_[v]

  std::vector<FrameRecord> history_;  // ring of n_obs_steps frames
  std::size_t observed_ = 0;          // frames observed since reset()
  std::vector<nn::RgbDecisions> window_decisions_;
  nn::FrameObservation observation_;
  AlignedBuffer<float> condition_;
  AlignedBuffer<float> sample_;
  AlignedBuffer<float> held_;  // n_action_steps x action_dim, normalised
  ActionChunk chunk_;
  StageTimings timings_;
};

}  // namespace detail

REMAPDP_POLICY_INLINE Policy::Policy(const std::string& model_path, PolicyOptions options)
    : engine_(std::make_unique<detail::PolicyEngine>(model_path, options)) {}
REMAPDP_POLICY_INLINE Policy::~Policy() = default;
REMAPDP_POLICY_INLINE Policy::Policy(Policy&&) noexcept = default;
REMAPDP_POLICY_INLINE Policy& Policy::operator=(Policy&&) noexcept = default;

REMAPDP_POLICY_INLINE int Policy::horizon() const { return engine_->horizon(); }
REMAPDP_POLICY_INLINE int Policy::n_obs_steps() const { return engine_->n_obs_steps(); }
REMAPDP_POLICY_INLINE int Policy::n_action_steps() const { return engine_->n_action_steps(); }
REMAPDP_POLICY_INLINE int Policy::action_dim() const { return engine_->action_dim(); }
REMAPDP_POLICY_INLINE std::size_t Policy::state_dim() const { return engine_->state_dim(); }
REMAPDP_POLICY_INLINE std::size_t Policy::feature_dim() const { return engine_->feature_dim(); }
REMAPDP_POLICY_INLINE std::size_t Policy::weight_bytes() const { return engine_->weight_bytes(); }
REMAPDP_POLICY_INLINE const geometry::Rig& Policy::rig() const { return engine_->rig(); }
REMAPDP_POLICY_INLINE const io::ModelConfig& Policy::config() const { return engine_->config(); }
REMAPDP_POLICY_INLINE const nlohmann::json& Policy::model_config() const { return engine_->model_config(); }
REMAPDP_POLICY_INLINE const StageTimings& Policy::timings() const { return engine_->timings(); }
REMAPDP_POLICY_INLINE const std::vector<geometry::RenderedView>& Policy::last_views() const {
  return engine_->last_views();
}
REMAPDP_POLICY_INLINE void Policy::reset() { engine_->reset(); }
REMAPDP_POLICY_INLINE void Policy::warm_up(const std::vector<geometry::RgbdFrame>& cameras,
                                           const SamplerOptions& sampler) {
  engine_->warm_up(cameras, sampler);
}
REMAPDP_POLICY_INLINE void Policy::observe(const std::vector<geometry::RgbdFrame>& cameras, const float* state,
                                           std::size_t state_size) {
  engine_->observe(cameras, state, state_size);
}
REMAPDP_POLICY_INLINE void Policy::observe_views(const std::vector<ViewImages>& views, const float* state,
                                                 std::size_t state_size) {
  engine_->observe_views(views, state, state_size);
}
REMAPDP_POLICY_INLINE const ActionChunk& Policy::predict(diffusion::NoiseSource& noise,
                                                         const SamplerOptions& options, const PredictControl& control) {
  return engine_->predict(noise, options, control);
}
REMAPDP_POLICY_INLINE const float* Policy::history_feature(std::size_t i) const {
  return engine_->history_feature(i);
}

}  // namespace remapdp

#undef REMAPDP_POLICY_INLINE
