"""DDPM and DDIM schedulers as diffusers 0.11.1 (the version Diffusion Policy pins) computes them.

diffusers is not installed here, so the formulas are restated in torch float32 with the same
operation order; `step` takes the noise draw explicitly so a run can be replayed from recorded draws.
"""
import math

import numpy as np
import torch


def squaredcos_cap_v2_betas(num_train_timesteps, max_beta=0.999):
    """beta_i = min(1 - abar((i+1)/T) / abar(i/T), max_beta) in double, then stored as float32."""

    def alpha_bar(t):
        return math.cos((t + 0.008) / 1.008 * math.pi / 2) ** 2

    betas = [min(1 - alpha_bar((i + 1) / num_train_timesteps) / alpha_bar(i / num_train_timesteps), max_beta)
             for i in range(num_train_timesteps)]
    return torch.tensor(betas, dtype=torch.float32)


class _Schedule:
    def __init__(self, num_train_timesteps, beta_schedule, clip_sample, clip_sample_range, prediction_type):
        if beta_schedule != "squaredcos_cap_v2":
            raise ValueError(f"beta_schedule: only squaredcos_cap_v2 is supported, got {beta_schedule}")
        if prediction_type != "epsilon":
            raise ValueError(f"prediction_type: only epsilon is supported, got {prediction_type}")
        self.num_train_timesteps = num_train_timesteps
        self.clip_sample = clip_sample
        self.clip_sample_range = clip_sample_range
        self.betas = squaredcos_cap_v2_betas(num_train_timesteps)
        self.alphas = 1.0 - self.betas
        # torch's CPU cumprod accumulates float32 inputs in double and rounds each output.
        self.alphas_cumprod = torch.cumprod(self.alphas, dim=0)
        self.one = torch.tensor(1.0)
        self.num_inference_steps = None
        self.timesteps = torch.from_numpy(np.arange(0, num_train_timesteps)[::-1].copy())

    def _pred_original_sample(self, model_output, sample, alpha_prod_t):
        beta_prod_t = 1 - alpha_prod_t
        x0 = (sample - beta_prod_t ** (0.5) * model_output) / alpha_prod_t ** (0.5)
        if self.clip_sample:
            x0 = torch.clamp(x0, -self.clip_sample_range, self.clip_sample_range)
        return x0


class DDPMScheduler(_Schedule):
    def __init__(self, num_train_timesteps=100, beta_schedule="squaredcos_cap_v2", clip_sample=True,
                 clip_sample_range=1.0, prediction_type="epsilon", variance_type="fixed_small"):
        super().__init__(num_train_timesteps, beta_schedule, clip_sample, clip_sample_range, prediction_type)
        if variance_type != "fixed_small":
            raise ValueError(f"variance_type: only fixed_small is supported, got {variance_type}")

    def set_timesteps(self, num_inference_steps):
        # diffusers 0.11.1 steps to t - 1 whatever the count, so only the full schedule is correct.
        if num_inference_steps != self.num_train_timesteps:
            raise ValueError("DDPM: num_inference_steps must equal num_train_timesteps; use DDIM for fewer")
        self.num_inference_steps = num_inference_steps
        self.timesteps = torch.from_numpy(np.arange(0, self.num_train_timesteps)[::-1].copy())

    def step(self, model_output, timestep, sample, noise):
        """x_{t-1} from x_t and the predicted noise; `noise` (shape of sample) is used when t > 0."""
        t = int(timestep)
        alpha_prod_t = self.alphas_cumprod[t]
        alpha_prod_t_prev = self.alphas_cumprod[t - 1] if t > 0 else self.one
        beta_prod_t = 1 - alpha_prod_t
        beta_prod_t_prev = 1 - alpha_prod_t_prev
        x0 = self._pred_original_sample(model_output, sample, alpha_prod_t)
        pred_original_sample_coeff = (alpha_prod_t_prev ** (0.5) * self.betas[t]) / beta_prod_t
        current_sample_coeff = self.alphas[t] ** (0.5) * beta_prod_t_prev / beta_prod_t
        prev_sample = pred_original_sample_coeff * x0 + current_sample_coeff * sample
        if t > 0:
            variance = (1 - alpha_prod_t_prev) / (1 - alpha_prod_t) * self.betas[t]
            variance = torch.clamp(variance, min=1e-20)
            prev_sample = prev_sample + (variance ** 0.5) * noise
        return prev_sample


class DDIMScheduler(_Schedule):
    """Deterministic DDIM (eta 0), set_alpha_to_one=True, steps_offset=0, as Diffusion Policy configures it."""

    def __init__(self, num_train_timesteps=100, beta_schedule="squaredcos_cap_v2", clip_sample=True,
                 clip_sample_range=1.0, prediction_type="epsilon", set_alpha_to_one=True):
        super().__init__(num_train_timesteps, beta_schedule, clip_sample, clip_sample_range, prediction_type)
        self.final_alpha_cumprod = torch.tensor(1.0) if set_alpha_to_one else self.alphas_cumprod[0]

    def set_timesteps(self, num_inference_steps):
        if not 1 <= num_inference_steps <= self.num_train_timesteps:
            raise ValueError(f"DDIM: num_inference_steps must be in [1, {self.num_train_timesteps}]")
        self.num_inference_steps = num_inference_steps
        step_ratio = self.num_train_timesteps // num_inference_steps
        timesteps = (np.arange(0, num_inference_steps) * step_ratio).round()[::-1].copy().astype(np.int64)
        self.timesteps = torch.from_numpy(timesteps)

    def step(self, model_output, timestep, sample, noise=None):
        t = int(timestep)
        prev_t = t - self.num_train_timesteps // self.num_inference_steps
        alpha_prod_t = self.alphas_cumprod[t]
        alpha_prod_t_prev = self.alphas_cumprod[prev_t] if prev_t >= 0 else self.final_alpha_cumprod
        x0 = self._pred_original_sample(model_output, sample, alpha_prod_t)
        # eta = 0: std_dev_t is 0, and the direction uses the unclipped model output.
        pred_sample_direction = (1 - alpha_prod_t_prev) ** (0.5) * model_output
        return alpha_prod_t_prev ** (0.5) * x0 + pred_sample_direction


def make_scheduler(model_config):
    """The scheduler a model config's "scheduler" block describes, with its timesteps set."""
    cfg = model_config["scheduler"]
    common = dict(num_train_timesteps=cfg["num_train_timesteps"], beta_schedule=cfg["beta_schedule"],
                  clip_sample=cfg["clip_sample"], clip_sample_range=cfg.get("clip_sample_range", 1.0),
                  prediction_type=cfg["prediction_type"])
    if cfg["type"] == "ddpm":
        scheduler = DDPMScheduler(variance_type=cfg.get("variance_type", "fixed_small"), **common)
    elif cfg["type"] == "ddim":
        scheduler = DDIMScheduler(**common)
    else:
        raise ValueError(f"scheduler.type: expected ddpm or ddim, got {cfg['type']}")
    scheduler.set_timesteps(cfg["num_inference_steps"])
    return scheduler


def sample(scheduler, model, noise_draws, shape):
    """Runs the whole reverse process: x = draws[0], then one draw per noisy step (t > 0), in order."""
    draws = iter(noise_draws)
    x = next(draws).reshape(shape)
    for t in scheduler.timesteps:
        eps = model(x, int(t))
        noise = next(draws).reshape(shape) if isinstance(scheduler, DDPMScheduler) and int(t) > 0 else None
        x = scheduler.step(eps, int(t), x, noise)
    return x
