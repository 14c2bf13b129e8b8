// Scheduler: the reverse-diffusion update x_t -> x_{t-1}, DDPM or DDIM, exactly as diffusers 0.11.1
// (the version Diffusion Policy pins) computes it in float32 with torch.
//
// DDPM (the published sampler): every training timestep, T-1 down to 0, epsilon prediction, x0
// clipped to [-range, range], "fixed_small" variance beta_t (1 - abar_{t-1}) / (1 - abar_t) clamped
// at 1e-20, noise added for t > 0. Its coefficients use betas[t] and alphas[t] directly (0.11.1),
// so DDPM runs only the full schedule, as Diffusion Policy does.
//
// DDIM (the documented fast option): N steps at t = (N-1) r, ..., r, 0 with r = T / N (integer
// division), eta 0 (deterministic: only the initial noise is drawn), set_alpha_to_one so the last
// step uses abar_{-r} = 1, and the direction term uses the unclipped eps (use_clipped_model_output
// false), as Diffusion Policy's DDIM configs do.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

#include "remapdp/core/error.hpp"
#include "remapdp/core/isa.hpp"
#include "remapdp/diffusion/noise_schedule.hpp"
#include "remapdp/io/config_reader.hpp"

namespace remapdp::diffusion {

enum class SchedulerType { kDdpm, kDdim };

struct SchedulerConfig {
  SchedulerType type = SchedulerType::kDdpm;
  int num_train_timesteps = 100;
  int num_inference_steps = 100;
  bool clip_sample = true;
  float clip_sample_range = 1.0f;

  // From the model config's "scheduler" block (docs/model-config.md); only what we implement passes.
  static SchedulerConfig parse(const io::ConfigReader& cfg) {
    SchedulerConfig c;
    const std::string type = cfg.string("scheduler.type");
    require(type == "ddpm" || type == "ddim", "model config: scheduler.type must be ddpm or ddim, got ", type);
    c.type = type == "ddpm" ? SchedulerType::kDdpm : SchedulerType::kDdim;
    const std::string betas = cfg.string("scheduler.beta_schedule");
    require(betas == "squaredcos_cap_v2", "model config: scheduler.beta_schedule must be squaredcos_cap_v2, got ",
            betas);
    const std::string prediction = cfg.string("scheduler.prediction_type");
    require(prediction == "epsilon", "model config: scheduler.prediction_type must be epsilon, got ", prediction);
    if (c.type == SchedulerType::kDdpm && cfg.contains("scheduler.variance_type")) {
      const std::string variance = cfg.string("scheduler.variance_type");
      require(variance == "fixed_small", "model config: scheduler.variance_type must be fixed_small, got ", variance);
    }
    c.num_train_timesteps = cfg.positive_int("scheduler.num_train_timesteps");
    c.num_inference_steps = cfg.positive_int("scheduler.num_inference_steps");
    require(c.num_inference_steps <= c.num_train_timesteps,
            "model config: scheduler.num_inference_steps exceeds num_train_timesteps");
    c.clip_sample = cfg.boolean("scheduler.clip_sample");
    c.clip_sample_range =
        cfg.contains("scheduler.clip_sample_range") ? float(cfg.number("scheduler.clip_sample_range")) : 1.0f;
    return c;
  }

  // The same model sampled by DDIM with `steps` steps.
  SchedulerConfig ddim(int steps) const {
    SchedulerConfig c = *this;
    c.type = SchedulerType::kDdim;
    c.num_inference_steps = steps;
    return c;
  }
};

class Scheduler {
 public:
  explicit Scheduler(const SchedulerConfig& config)
      : config_(config), schedule_(NoiseSchedule::squaredcos_cap_v2(config.num_train_timesteps)) {
    const int T = config.num_train_timesteps;
    const int N = config.num_inference_steps;
    if (config.type == SchedulerType::kDdpm) {
      require(N == T, "DDPM scheduler: num_inference_steps (", N, ") must equal num_train_timesteps (", T,
              "); use DDIM for fewer steps");
    }
    require(N >= 1 && N <= T, "scheduler: num_inference_steps ", N, " must be in [1, ", T, "]");
    const int ratio = T / N;
    for (int i = N - 1; i >= 0; --i) timesteps_.push_back(i * ratio);
    for (int t : timesteps_) steps_.push_back(config.type == SchedulerType::kDdpm ? ddpm_step(t) : ddim_step(t, ratio));
  }

  const SchedulerConfig& config() const { return config_; }
  const NoiseSchedule& schedule() const { return schedule_; }
  // The timesteps in the order they run, e.g. 99, 98, ..., 0.
  const std::vector<int>& timesteps() const { return timesteps_; }
  // Whether step `index` (into timesteps()) consumes a noise draw.
  bool adds_noise(std::size_t index) const { return steps_[index].noisy; }
  // Draws a whole sample consumes: the initial x, then one per noisy step.
  int noise_draws() const {
    int draws = 1;
    for (std::size_t i = 0; i < steps_.size(); ++i) draws += adds_noise(i) ? 1 : 0;
    return draws;
  }

  // x <- x_{t-1} for step `index`, from eps = model(x, t) and, when adds_noise(index), a draw z.
  REMAPDP_EXACT_FLOAT void step(std::size_t index, const float* eps, const float* noise, float* x,
                                std::size_t n) const {
    REMAPDP_EXACT_FLOAT_BODY
    const Step& s = steps_[index];
    const float lo = -config_.clip_sample_range, hi = config_.clip_sample_range;
    for (std::size_t j = 0; j < n; ++j) {
      const float scaled_eps = s.sqrt_one_minus_abar * eps[j];
      float x0 = (x[j] - scaled_eps) / s.sqrt_abar;
      if (config_.clip_sample) x0 = std::min(std::max(x0, lo), hi);
      const float from_x0 = s.x0_coeff * x0;
      const float from_rest = s.rest_coeff * (s.rest_is_eps ? eps[j] : x[j]);
      float prev = from_x0 + from_rest;
      if (s.noisy) {
        const float scaled_noise = s.noise_std * noise[j];
        prev = prev + scaled_noise;
      }
      x[j] = prev;
    }
  }

 private:
  // prev = x0_coeff x0 + rest_coeff (eps for DDIM, x for DDPM) [+ noise_std z].
  struct Step {
    float sqrt_one_minus_abar, sqrt_abar, x0_coeff, rest_coeff, noise_std;
    bool rest_is_eps, noisy;
  };

  // Scalars in float32, one rounding per torch operation, in diffusers' order.
  REMAPDP_EXACT_FLOAT Step ddpm_step(int t) const {
    REMAPDP_EXACT_FLOAT_BODY
    const float abar = schedule_.alphas_cumprod[std::size_t(t)];
    const float abar_prev = t > 0 ? schedule_.alphas_cumprod[std::size_t(t - 1)] : 1.0f;
    const float beta_prod = 1.0f - abar;
    const float beta_prod_prev = 1.0f - abar_prev;
    const float beta = schedule_.betas[std::size_t(t)];
    Step s{};
    s.sqrt_one_minus_abar = std::sqrt(beta_prod);
    s.sqrt_abar = std::sqrt(abar);
    const float x0_numerator = std::sqrt(abar_prev) * beta;
    s.x0_coeff = x0_numerator / beta_prod;
    const float x_numerator = std::sqrt(schedule_.alphas[std::size_t(t)]) * beta_prod_prev;
    s.rest_coeff = x_numerator / beta_prod;
    s.rest_is_eps = false;
    s.noisy = t > 0;
    if (s.noisy) {
      const float ratio = (1.0f - abar_prev) / (1.0f - abar);
      s.noise_std = std::sqrt(std::max(ratio * beta, 1e-20f));
    }
    return s;
  }

  REMAPDP_EXACT_FLOAT Step ddim_step(int t, int ratio) const {
    REMAPDP_EXACT_FLOAT_BODY
    const float abar = schedule_.alphas_cumprod[std::size_t(t)];
    const float abar_prev = t - ratio >= 0 ? schedule_.alphas_cumprod[std::size_t(t - ratio)] : 1.0f;
    Step s{};
    s.sqrt_one_minus_abar = std::sqrt(1.0f - abar);
    s.sqrt_abar = std::sqrt(abar);
    s.x0_coeff = std::sqrt(abar_prev);
    s.rest_coeff = std::sqrt(1.0f - abar_prev);
    s.rest_is_eps = true;
    s.noisy = false;
    return s;
  }

  SchedulerConfig config_;
  NoiseSchedule schedule_;
  std::vector<int> timesteps_;
  std::vector<Step> steps_;
};

}  // namespace remapdp::diffusion
