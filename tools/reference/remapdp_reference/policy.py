"""The ReMAP-DP policy as published (published-semantics.md §2-§3): normaliser, observation encoder, U-Net, DDPM.

Its state dict has the published names: `normalizer.params_dict.<key>.{scale,offset,input_stats.*}`
(Diffusion Policy's LinearNormalizer layout), `obs_encoder.*` and `model.*`.
"""

import itertools

import numpy as np
import torch
from torch import nn

from remapdp_reference.encoder import ObsEncoder
from remapdp_reference.scheduler import DDPMScheduler, make_scheduler, sample
from remapdp_reference.unet import ConditionalUnet1D

STAT_NAMES = ("min", "max", "mean", "std")


class LinearNormalizer(nn.Module):
    """Per-key affine normaliser x * scale + offset over the channel axis, un-normalised by (x - offset) / scale."""

    def __init__(self):
        super().__init__()
        self.params_dict = nn.ParameterDict()

    def set_params(self, key, scale, offset, input_stats):
        """scale, offset and each of input_stats[min|max|mean|std]: one float32 value per channel."""
        def frozen(values):
            return nn.Parameter(torch.as_tensor(np.asarray(values, dtype=np.float32)).clone(), requires_grad=False)

        stats = nn.ParameterDict({name: frozen(input_stats[name]) for name in STAT_NAMES})
        self.params_dict[key] = nn.ParameterDict({"scale": frozen(scale), "offset": frozen(offset),
                                                  "input_stats": stats})

    def keys(self):
        return list(self.params_dict.keys())

    def _broadcast(self, key, x, channel_axis):
        params = self.params_dict[key]
        shape = [1] * x.dim()
        shape[channel_axis] = -1
        return params["scale"].view(shape), params["offset"].view(shape)

    # Images and pointmaps (..., C, H, W) carry channels at axis -3; low-dim vectors at the last axis.
    @staticmethod
    def _channel_axis(x):
        return -3 if x.dim() >= 4 else -1

    def normalize(self, key, x):
        scale, offset = self._broadcast(key, x, self._channel_axis(x))
        return x * scale + offset  # a multiply, then an add: two float32 roundings, as published

    def unnormalize(self, key, x):
        scale, offset = self._broadcast(key, x, self._channel_axis(x))
        return (x - offset) / scale

    def to_config(self):
        """The model config's "normalizer" block: float32 scale and offset per key."""
        return {key: {"scale": [float(v) for v in p["scale"].detach().numpy()],
                      "offset": [float(v) for v in p["offset"].detach().numpy()]}
                for key, p in self.params_dict.items()}


def draws_needed(scheduler):
    """The initial sample plus one draw per stochastic step (DDPM's t > 0; DDIM has none)."""
    return 1 + (sum(int(t) > 0 for t in scheduler.timesteps) if isinstance(scheduler, DDPMScheduler) else 0)


def noise_draws(noise, generator, shape, needed):
    """The draws of published-semantics.md §3 in order: from an array (draws, *shape) or a torch.Generator."""
    if noise is None:
        return (torch.randn(shape, generator=generator) for _ in itertools.count())
    noise = torch.as_tensor(np.asarray(noise, dtype=np.float32))
    if noise.shape[0] < needed or noise[0].numel() != int(np.prod(shape)):
        raise ValueError(f"noise: expected at least {needed} draws of {shape}, got {tuple(noise.shape)}")
    return (noise[i].reshape(shape) for i in range(noise.shape[0]))


class ReMAPDPPolicy(nn.Module):
    """The deployed policy; `model_cfg` is the model config of docs/model-config.md."""

    def __init__(self, model_cfg):
        super().__init__()
        self.model_cfg = model_cfg
        self.rgb_keys = sorted(model_cfg["rgb_keys"])
        self.pointmap_keys = sorted(model_cfg["pointmap_keys"])
        self.lowdim_keys = sorted(model_cfg["lowdim_keys"])
        self.horizon = model_cfg["horizon"]
        self.n_obs_steps = model_cfg["n_obs_steps"]
        self.n_action_steps = model_cfg["n_action_steps"]
        self.action_dim = model_cfg["action_dim"]
        self.normalizer = LinearNormalizer()
        self.obs_encoder = ObsEncoder(model_cfg)
        u = model_cfg["unet"]
        self.model = ConditionalUnet1D(u["input_dim"], u["global_cond_dim"], u["step_embed_dim"],
                                       tuple(u["down_dims"]), u["kernel_size"], u["n_groups"],
                                       cond_predict_scale=u["cond_predict_scale"])
        self.noise_scheduler = make_scheduler(model_cfg)

    def obs_keys(self):
        return self.rgb_keys + self.pointmap_keys + self.lowdim_keys

    @torch.no_grad()
    def global_cond(self, obs_dict):
        """Normalised observations of the first n_obs_steps frames -> (B, n_obs_steps x frame feature)."""
        To = self.n_obs_steps
        flat = {}
        batch = None
        for key in self.obs_keys():
            x = torch.as_tensor(obs_dict[key], dtype=torch.float32)[:, :To]
            batch = x.shape[0]
            flat[key] = self.normalizer.normalize(key, x.reshape(-1, *x.shape[2:]))
        return self.obs_encoder(flat).reshape(batch, -1)

    @torch.no_grad()
    def predict_action(self, obs_dict, noise=None, generator=None):
        """obs_dict: rgb and pointmap keys (B, To, 3, H, W) float32 (rgb as raw uint8 values 0..255,
        in the checkpoint's channel order), low-dim keys (B, To, D). noise: (draws, B, horizon, action_dim)
        or, for B = 1, (draws, horizon, action_dim): the initial sample, then one draw per step t > 0
        (100 draws for DDPM; any further draws are ignored); without it, draws come from `generator`.
        Returns {"action": (B, n_action_steps, Da), "action_pred": (B, horizon, Da)}."""
        cond = self.global_cond(obs_dict)
        shape = (cond.shape[0], self.horizon, self.action_dim)
        draws = noise_draws(noise, generator, shape, draws_needed(self.noise_scheduler))
        naction = sample(self.noise_scheduler, lambda x, t: self.model(x, t, cond), draws, shape)
        action_pred = self.normalizer.unnormalize("action", naction)
        start = self.n_obs_steps - 1
        return {"action": action_pred[:, start:start + self.n_action_steps], "action_pred": action_pred}
