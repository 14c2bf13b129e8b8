// NoiseSchedule: the betas, alphas and cumulative alphas of a diffusion process, in float32.
#pragma once

#include <cmath>
#include <vector>

#include "remapdp/core/error.hpp"

namespace remapdp::diffusion {

struct NoiseSchedule {
  std::vector<float> betas;
  std::vector<float> alphas;          // 1 - beta
  std::vector<float> alphas_cumprod;  // abar_t = prod_{s <= t} alpha_s

  int num_train_timesteps() const { return static_cast<int>(betas.size()); }

  // diffusers' "squaredcos_cap_v2": beta_i = min(1 - abar((i+1)/T) / abar(i/T), max_beta) with
  // abar(t) = cos((t + 0.008) / 1.008 * pi / 2)^2, in double, then stored as float32.
  static NoiseSchedule squaredcos_cap_v2(int num_train_timesteps, double max_beta = 0.999) {
    require(num_train_timesteps >= 1, "squaredcos_cap_v2: num_train_timesteps must be >= 1, got ",
            num_train_timesteps);
    const double pi = std::acos(-1.0);
    const auto alpha_bar = [pi](double t) {
      const double c = std::cos((t + 0.008) / 1.008 * pi / 2);
      return c * c;
    };
    NoiseSchedule s;
    const double T = num_train_timesteps;
    for (int i = 0; i < num_train_timesteps; ++i) {
      const double beta = std::min(1 - alpha_bar((i + 1) / T) / alpha_bar(i / T), max_beta);
      s.betas.push_back(static_cast<float>(beta));
      s.alphas.push_back(1.0f - s.betas.back());
    }
    // torch.cumprod on a CPU float32 tensor accumulates in double and rounds each output.
    double product = 1.0;
    for (float alpha : s.alphas) {
      product *= alpha;
      s.alphas_cumprod.push_back(static_cast<float>(product));
    }
    return s;
  }
};

}  // namespace remapdp::diffusion
