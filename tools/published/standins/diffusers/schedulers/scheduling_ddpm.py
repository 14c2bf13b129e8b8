"""diffusers 0.11.1's DDPMScheduler, restricted to what Diffusion Policy configures: the
squared-cosine schedule, epsilon prediction, fixed_small variance, optional x0 clipping to [-1, 1].
The operation order follows that version's step(), and its noise is drawn with torch.randn exactly
where that version draws it, so a caller that patches torch.randn replays recorded draws."""
import math
from types import SimpleNamespace

import numpy as np
import torch


def _squaredcos_cap_v2(num_train_timesteps, max_beta=0.999):
    def alpha_bar(t):
        return math.cos((t + 0.008) / 1.008 * math.pi / 2) ** 2

    return torch.tensor([min(1 - alpha_bar((i + 1) / num_train_timesteps) / alpha_bar(i / num_train_timesteps),
                             max_beta) for i in range(num_train_timesteps)], dtype=torch.float32)


class DDPMScheduler:
    def __init__(self, num_train_timesteps=1000, beta_start=0.0001, beta_end=0.02, beta_schedule="linear",
                 trained_betas=None, variance_type="fixed_small", clip_sample=True, prediction_type="epsilon",
                 **unused):
        if beta_schedule != "squaredcos_cap_v2" or trained_betas is not None:
            raise NotImplementedError(f"diffusers stand-in: beta_schedule '{beta_schedule}'")
        if variance_type != "fixed_small" or prediction_type != "epsilon":
            raise NotImplementedError(f"diffusers stand-in: {variance_type}, {prediction_type}")
        self.config = SimpleNamespace(num_train_timesteps=num_train_timesteps, beta_schedule=beta_schedule,
                                      variance_type=variance_type, clip_sample=clip_sample,
                                      prediction_type=prediction_type)
        self.betas = _squaredcos_cap_v2(num_train_timesteps)
        self.alphas = 1.0 - self.betas
        self.alphas_cumprod = torch.cumprod(self.alphas, dim=0)
        self.one = torch.tensor(1.0)
        self.num_inference_steps = None
        self.timesteps = torch.from_numpy(np.arange(0, num_train_timesteps)[::-1].copy())

    def set_timesteps(self, num_inference_steps, device=None):
        n = min(self.config.num_train_timesteps, num_inference_steps)
        self.num_inference_steps = n
        steps = np.arange(0, self.config.num_train_timesteps, self.config.num_train_timesteps // n)[::-1].copy()
        self.timesteps = torch.from_numpy(steps).to(device)

    def _variance(self, t):
        alpha_prod_t_prev = self.alphas_cumprod[t - 1] if t > 0 else self.one
        variance = (1 - alpha_prod_t_prev) / (1 - self.alphas_cumprod[t]) * self.betas[t]
        return torch.clamp(variance, min=1e-20)

    def step(self, model_output, timestep, sample, generator=None, return_dict=True, **unused):
        t = timestep
        alpha_prod_t = self.alphas_cumprod[t]
        alpha_prod_t_prev = self.alphas_cumprod[t - 1] if t > 0 else self.one
        beta_prod_t = 1 - alpha_prod_t
        beta_prod_t_prev = 1 - alpha_prod_t_prev
        x0 = (sample - beta_prod_t ** (0.5) * model_output) / alpha_prod_t ** (0.5)
        if self.config.clip_sample:
            x0 = torch.clamp(x0, -1, 1)
        x0_coeff = (alpha_prod_t_prev ** (0.5) * self.betas[t]) / beta_prod_t
        sample_coeff = self.alphas[t] ** (0.5) * beta_prod_t_prev / beta_prod_t
        prev_sample = x0_coeff * x0 + sample_coeff * sample
        variance = 0
        if t > 0:
            noise = torch.randn(model_output.shape, generator=generator, device=model_output.device,
                                dtype=model_output.dtype)
            variance = (self._variance(t) ** 0.5) * noise
        prev_sample = prev_sample + variance
        if not return_dict:
            return (prev_sample,)
        return SimpleNamespace(prev_sample=prev_sample, pred_original_sample=x0)

    def add_noise(self, original_samples, noise, timesteps):
        alphas_cumprod = self.alphas_cumprod.to(device=original_samples.device, dtype=original_samples.dtype)
        sqrt_alpha_prod = alphas_cumprod[timesteps] ** 0.5
        sqrt_one_minus = (1 - alphas_cumprod[timesteps]) ** 0.5
        while sqrt_alpha_prod.dim() < original_samples.dim():
            sqrt_alpha_prod = sqrt_alpha_prod.unsqueeze(-1)
            sqrt_one_minus = sqrt_one_minus.unsqueeze(-1)
        return sqrt_alpha_prod * original_samples + sqrt_one_minus * noise
