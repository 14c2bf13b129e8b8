// The options `predict`, `replay` and `demo` share: how the policy is built, how it samples, its noise.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "remapdp/diffusion/noise.hpp"
#include "remapdp/diffusion/scheduler.hpp"
#include "remapdp/io/model_config.hpp"
#include "remapdp/policy.hpp"

namespace remapdp::cli {

struct SamplingOptions {
  static constexpr int kDefaultDdimSteps = 10;

  std::string noise, sampler = "ddpm", weights = "f32";
  std::uint64_t seed = 0;
  std::optional<int> steps;  // given only with --sampler ddim
  int threads = ThreadPool::default_thread_count();

  PolicyOptions policy() const {
    PolicyOptions p;
    p.threads = threads;
    p.weights = weight_format(weights);
    return p;
  }
  bool ddim() const { return sampler == "ddim"; }
  int ddim_steps() const { return steps.value_or(kDefaultDdimSteps); }
  SamplerOptions sampling() const {
    SamplerOptions s;
    s.kind = ddim() ? SamplerKind::kDdim : SamplerKind::kTrained;
    s.steps = ddim_steps();
    return s;
  }
  std::string sampler_name() const {
    return ddim() ? "DDIM " + std::to_string(ddim_steps()) + " steps" : "trained scheduler";
  }
  // The sampler as --json reports it: the kind, and the denoising steps it runs.
  nlohmann::json sampler_json(const Policy& policy) const {
    return {{"sampler", sampler},
            {"steps", ddim() ? ddim_steps() : policy.config().scheduler.num_inference_steps}};
  }

  // Options that would do nothing in this combination are refused, naming the fix.
  void check() const {
    require(!steps || ddim(), "--steps ", *steps, " sets DDIM's denoising steps, but --sampler is ", sampler,
            ", whose steps the checkpoint fixes; add --sampler ddim or drop --steps");
  }

  // Noise for `predictions` predict() calls: --noise's draws (refused here if too few), else --seed's.
  std::unique_ptr<diffusion::NoiseSource> noise_for(const Policy& policy, std::size_t predictions) const {
    if (noise.empty()) return std::make_unique<diffusion::GaussianNoise>(seed);
    auto draws = std::make_unique<diffusion::RecordedNoise>(
        diffusion::RecordedNoise::from_file(noise, policy.horizon(), policy.action_dim()));
    diffusion::SchedulerConfig config = policy.config().scheduler;
    if (ddim()) config = config.ddim(ddim_steps());
    const std::size_t per_prediction = static_cast<std::size_t>(diffusion::Scheduler(config).noise_draws());
    require(draws->draws() >= predictions * per_prediction, noise, ": holds ", draws->draws(),
            " draws, too few: ", sampler_name(), " uses ", per_prediction, " per prediction, ",
            predictions * per_prediction, " for ", predictions);
    return draws;
  }
};

// The options that add_sampler_options adds (noise and seed: add_sampling_options only).
struct SamplingFlags {
  CLI::Option *sampler = nullptr, *steps = nullptr, *threads = nullptr, *weights = nullptr;
  CLI::Option *noise = nullptr, *seed = nullptr;

  std::vector<CLI::Option*> how_the_policy_runs() const { return {sampler, steps, threads, weights}; }
};

// --sampler, --steps, --threads, --weights: how the policy runs.
inline SamplingFlags add_sampler_options(CLI::App* cmd, SamplingOptions& o) {
  SamplingFlags flags;
  flags.sampler =
      cmd->add_option("--sampler", o.sampler,
                      "ddpm: the checkpoint's trained scheduler and its steps (default); ddim: DDIM with --steps")
          ->check(CLI::IsMember({"ddpm", "ddim"}));
  flags.steps =
      cmd->add_option("--steps", o.steps, "denoising steps of --sampler ddim (default 10)")->check(CLI::Range(1, 1000));
  flags.threads = cmd->add_option("--threads", o.threads, "worker threads")->check(CLI::Range(1, 256));
  flags.weights = cmd->add_option("--weights", o.weights,
                                  "weight format the kernels run: f32 (published), bf16 (matrices stored bf16) or "
                                  "bf16-dot (also bf16 activations in every GEMM and conv; AVX512-BF16)")
                      ->check(CLI::IsMember({"f32", "bf16", "bf16-dot"}));
  return flags;
}

// The sampler's options and its noise: --noise or --seed.
inline SamplingFlags add_sampling_options(CLI::App* cmd, SamplingOptions& o) {
  SamplingFlags flags = add_sampler_options(cmd, o);
  flags.noise = cmd->add_option("--noise", o.noise,
                                "recorded noise: float32 .npy of draws (draws, horizon, action_dim), in the order of "
                                "docs/published-semantics.md §3")
                    ->check(CLI::ExistingFile);
  flags.seed = cmd->add_option("--seed", o.seed, "random seed of the Gaussian noise (default 0; not with --noise)")
                   ->excludes(flags.noise);
  return flags;
}

}  // namespace remapdp::cli
