// The options `predict`, `replay` and `demo` share: how the policy is built, how it samples, its noise.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "remapdp/diffusion/noise.hpp"
#include "remapdp/diffusion/scheduler.hpp"
#include "remapdp/io/model_config.hpp"
#include "remapdp/policy.hpp"

namespace remapdp::cli {

struct SamplingOptions {
  std::string noise, sampler = "ddpm", weights = "f32";
  std::uint64_t seed = 0;
  int steps = 10;
  int threads = ThreadPool::default_thread_count();

  PolicyOptions policy() const {
    PolicyOptions p;
    p.threads = threads;
    p.weights = weight_format(weights);
    return p;
  }
  SamplerOptions sampling() const {
    SamplerOptions s;
    s.kind = sampler == "ddim" ? SamplerKind::kDdim : SamplerKind::kTrained;
    s.steps = steps;
    return s;
  }
  std::string sampler_name() const {
    return sampler == "ddim" ? "DDIM " + std::to_string(steps) + " steps" : "trained scheduler";
  }

  // Noise for `predictions` predict() calls: --noise's draws (refused here if too few), else --seed's.
  std::unique_ptr<diffusion::NoiseSource> noise_for(const Policy& policy, std::size_t predictions) const {
    if (noise.empty()) return std::make_unique<diffusion::GaussianNoise>(seed);
    auto draws = std::make_unique<diffusion::RecordedNoise>(
        diffusion::RecordedNoise::from_file(noise, policy.horizon(), policy.action_dim()));
    diffusion::SchedulerConfig config = policy.config().scheduler;
    if (sampler == "ddim") config = config.ddim(steps);
    const std::size_t per_prediction = static_cast<std::size_t>(diffusion::Scheduler(config).noise_draws());
    require(draws->draws() >= predictions * per_prediction, noise, ": holds ", draws->draws(),
            " draws, too few: ", sampler_name(), " uses ", per_prediction, " per prediction, ",
            predictions * per_prediction, " for ", predictions);
    return draws;
  }
};

inline void add_sampling_options(CLI::App* cmd, SamplingOptions& o) {
  cmd->add_option("--noise", o.noise, "float32 .npy of draws (draws, horizon, action_dim), in the order of "
                   "docs/published-semantics.md §3")
      ->check(CLI::ExistingFile);
  cmd->add_option("--seed", o.seed, "seed of our Gaussian generator when no --noise is given");
  cmd->add_option("--sampler", o.sampler, "ddpm: the checkpoint's trained scheduler; ddim: DDIM with --steps")
      ->check(CLI::IsMember({"ddpm", "ddim"}));
  cmd->add_option("--steps", o.steps, "DDIM steps")->check(CLI::Range(1, 1000));
  cmd->add_option("--threads", o.threads, "worker threads")->check(CLI::Range(1, 256));
  cmd->add_option("--weights", o.weights,
                  "f32 (published), bf16 (matrices stored bf16) or bf16-dot "
                  "(also bf16 activations in every GEMM and conv; AVX512-BF16)")
      ->check(CLI::IsMember({"f32", "bf16", "bf16-dot"}));
}

}  // namespace remapdp::cli
