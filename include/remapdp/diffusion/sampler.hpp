// Sampler: the whole reverse process, x ~ noise, then x <- step(model(x, t)) for every timestep.
#pragma once

#include <cstddef>

#include "remapdp/core/aligned_buffer.hpp"
#include "remapdp/diffusion/noise.hpp"
#include "remapdp/diffusion/scheduler.hpp"

namespace remapdp::diffusion {

class Sampler {
 public:
  // Buffers for a horizon x action_dim sample are allocated here, not per sample.
  Sampler(const SchedulerConfig& config, int horizon, int action_dim)
      : scheduler_(config), size_(std::size_t(horizon) * std::size_t(action_dim)), eps_(size_), noise_(size_) {}

  const Scheduler& scheduler() const { return scheduler_; }
  std::size_t sample_size() const { return size_; }

  // Writes the (normalised) horizon x action_dim sample to x. `model(const float* x, int t,
  // float* eps)` predicts the noise; draws come from `noise` in the order of published-semantics.md §3.
  template <typename Model>
  void sample(NoiseSource& noise, Model&& model, float* x) {
    noise.draw(x, size_);
    const std::vector<int>& timesteps = scheduler_.timesteps();
    for (std::size_t i = 0; i < timesteps.size(); ++i) {
      model(static_cast<const float*>(x), timesteps[i], eps_.data());
      if (scheduler_.adds_noise(i)) noise.draw(noise_.data(), size_);
      scheduler_.step(i, eps_.data(), noise_.data(), x, size_);
    }
  }

 private:
  Scheduler scheduler_;
  std::size_t size_;
  AlignedBuffer<float> eps_, noise_;
};

}  // namespace remapdp::diffusion
