"""Seeded random ReMAP-DP models of any size, saved as published training-workspace checkpoints.

    /usr/bin/python3 -m remapdp_reference.checkpoint OUT.ckpt [--size small|published] [--seed 0]

A checkpoint is what the published training code writes (REFERENCE.md 4): torch.save with dill of
{'cfg': OmegaConf DictConfig, 'state_dicts': {'model', 'ema_model', 'optimizer'}, 'pickles': {}}.
'ema_model' holds the weights ReMAPDPPolicy computes with; 'model' differs from it (training
weights), so a reader that takes the wrong one is caught.
"""

import argparse
import copy

import dill
import numpy as np
import torch
from omegaconf import OmegaConf

from remapdp_reference.policy import ReMAPDPPolicy

RGB_KEYS = ["xy_plane", "xz_plane", "yz_plane"]
POINTMAP_KEYS = ["pmp_xy_plane", "pmp_xz_plane", "pmp_yz_plane"]
WORKSPACE_BOUNDS = [[-0.6, 0.6], [-0.5, 0.38], [0.6, 1.5]]  # RoboTwin deployment crop, metres
SCHEDULER = {"type": "ddpm", "num_train_timesteps": 100, "beta_schedule": "squaredcos_cap_v2", "clip_sample": True,
             "clip_sample_range": 1.0, "prediction_type": "epsilon", "variance_type": "fixed_small",
             "num_inference_steps": 100}

# Network sizes: the published RoboTwin model, and a small one with the same structure for tests.
SIZES = {
    "published": {
        "image_size": [224, 224],
        "dino": {"embed_dim": 384, "depth": 12, "num_heads": 6, "mlp_dim": 1536, "patch_size": 14, "ln_eps": 1e-6,
                 "pos_embed_grid": 37, "interpolate_offset": 0.1},
        "pointmap_vit": {"embed_dim": 128, "depth": 4, "num_heads": 4, "ff_dim": 512, "patch_size": 14, "ln_eps": 1e-5},
        "fusion": {"d_model": 256, "depth": 2, "num_heads": 4, "ff_dim": 1024, "ln_eps": 1e-5},
        "down_dims": [512, 1024, 2048], "step_embed_dim": 128, "n_groups": 8,
    },
    "small": {
        "image_size": [28, 28],
        "dino": {"embed_dim": 32, "depth": 2, "num_heads": 2, "mlp_dim": 64, "patch_size": 14, "ln_eps": 1e-6,
                 "pos_embed_grid": 5, "interpolate_offset": 0.1},
        "pointmap_vit": {"embed_dim": 16, "depth": 2, "num_heads": 2, "ff_dim": 32, "patch_size": 14, "ln_eps": 1e-5},
        "fusion": {"d_model": 24, "depth": 2, "num_heads": 2, "ff_dim": 48, "ln_eps": 1e-5},
        "down_dims": [16, 32, 64], "step_embed_dim": 8, "n_groups": 4,
    },
}


def model_config(size="small", agent_dim=28, action_dim=14, horizon=16, n_obs_steps=2, n_action_steps=8,
                 channel_order="bgr"):
    """A model config (docs/model-config.md) without normaliser values and rig: those come with weights."""
    s = copy.deepcopy(SIZES[size])
    frame = len(RGB_KEYS) * s["fusion"]["d_model"] + agent_dim
    return {
        "horizon": horizon, "n_obs_steps": n_obs_steps, "n_action_steps": n_action_steps, "action_dim": action_dim,
        "rgb_keys": list(RGB_KEYS), "pointmap_keys": list(POINTMAP_KEYS),
        "lowdim_keys": ["agent_pos"], "lowdim_dims": [agent_dim],
        "image_size": s["image_size"], "dino": s["dino"], "pointmap_vit": s["pointmap_vit"], "fusion": s["fusion"],
        "unet": {"input_dim": action_dim, "global_cond_dim": n_obs_steps * frame, "step_embed_dim": s["step_embed_dim"],
                 "down_dims": s["down_dims"], "kernel_size": 5, "n_groups": s["n_groups"], "cond_predict_scale": True},
        "scheduler": dict(SCHEDULER),
        "preprocess": {"mode": "published", "rgb_input": "uint8/255", "channel_order": channel_order},
    }


def range_normalizer(lo, hi):
    """Diffusion Policy's range normaliser onto [-1, 1] in float32: scale = 2 / (hi - lo), offset = -1 - scale lo."""
    lo = np.asarray(lo, dtype=np.float32)
    hi = np.asarray(hi, dtype=np.float32)
    scale = np.float32(2) / (hi - lo)
    offset = np.float32(-1) - scale * lo
    stats = {"min": lo, "max": hi, "mean": (lo + hi) / np.float32(2), "std": (hi - lo) / np.float32(4)}
    return scale.astype(np.float32), offset.astype(np.float32), stats


def fit_normalizer(policy, rng):
    """Realistic stats: images on [0, 1]; pointmaps on the workspace bounds and the empty pixels' 0;
    agent_pos and action on random per-dimension ranges."""
    norm = policy.normalizer
    for key in policy.rgb_keys:
        norm.set_params(key, *range_normalizer([0, 0, 0], [1, 1, 1]))
    lo = [min(b[0], 0.0) for b in WORKSPACE_BOUNDS]
    hi = [max(b[1], 0.0) for b in WORKSPACE_BOUNDS]
    for key in policy.pointmap_keys:
        norm.set_params(key, *range_normalizer(lo, hi))
    dims = dict(zip(policy.model_cfg["lowdim_keys"], policy.model_cfg["lowdim_dims"]))
    dims["action"] = policy.action_dim
    for key, dim in dims.items():
        low = rng.uniform(-3, 0, dim)
        norm.set_params(key, *range_normalizer(low, low + rng.uniform(0.5, 3, dim)))


def randomize(module, generator):
    """Redraws every tensor (matrices with PyTorch's default spread, norms near 1, small biases), so no
    two tensors are equal by construction and tests see each one."""
    with torch.no_grad():
        for name, p in module.named_parameters():
            if name.startswith("normalizer."):
                continue
            noise = torch.randn(p.shape, generator=generator)
            if name.endswith("gamma"):
                p.copy_(0.1 + 0.05 * noise)
            elif p.dim() == 1 and name.endswith("weight"):
                p.copy_(1 + 0.1 * noise)
            elif p.dim() == 1 or not p.any():  # biases; zero-initialised tokens and embeddings
                p.copy_(0.02 * noise)
            else:  # nn.TransformerEncoder deep-copies one layer: make every layer's matrices distinct
                p.copy_(noise * (3 * p[0].numel()) ** -0.5)


def is_unused_published(name, model_cfg):
    """Whether `name` belongs to a published module the policy never reads (REFERENCE.md 2): the
    DINOv2 mask_token, the rgb wrapper's attn_pool and proj, the PointMap ViT's head."""
    for key in model_cfg["rgb_keys"]:
        p = f"obs_encoder.key_model_map.{key}."
        if name == p + "backbone.mask_token" or name.startswith((p + "attn_pool.", p + "proj.")):
            return True
    return any(name.startswith(f"obs_encoder.key_model_map.{key}.head.") for key in model_cfg["pointmap_keys"])


def unused_published_tensors(model_cfg, generator):
    """The unused tensors with the published names and shapes (attn_pool = Linear(D, 1) + Softmax,
    proj = Linear(D, fusion width), head = Linear(E, fusion width))."""
    d = model_cfg["dino"]["embed_dim"]
    out = model_cfg["fusion"]["d_model"]
    e = model_cfg["pointmap_vit"]["embed_dim"]
    extra = {}
    rgb = {"backbone.mask_token": (1, d), "attn_pool.0.weight": (1, d), "attn_pool.0.bias": (1,),
           "proj.weight": (out, d), "proj.bias": (out,)}
    for name, shape in rgb.items():
        value = 0.02 * torch.randn(shape, generator=generator)
        for key in model_cfg["rgb_keys"]:  # part of the frozen DINOv2 wrapper: identical in every copy
            extra[f"obs_encoder.key_model_map.{key}.{name}"] = value.clone()
    for key in model_cfg["pointmap_keys"]:
        extra[f"obs_encoder.key_model_map.{key}.head.weight"] = 0.02 * torch.randn((out, e), generator=generator)
        extra[f"obs_encoder.key_model_map.{key}.head.bias"] = torch.zeros(out)
    return extra


def random_policy(model_cfg, seed=0):
    """A ReMAPDPPolicy with seeded weights, identical DINOv2 copies and fitted normalisers; its
    model_cfg gains the "normalizer" block."""
    torch.manual_seed(seed)
    policy = ReMAPDPPolicy(copy.deepcopy(model_cfg))
    randomize(policy, torch.Generator().manual_seed(seed + 1))
    first = policy.obs_encoder.key_model_map[policy.rgb_keys[0]]
    for key in policy.rgb_keys[1:]:  # frozen, same init
        policy.obs_encoder.key_model_map[key].load_state_dict(first.state_dict())
    fit_normalizer(policy, np.random.default_rng(seed))
    policy.model_cfg["normalizer"] = policy.normalizer.to_config()
    policy.eval()
    return policy


def published_state_dict(policy, seed=0):
    """The policy's state dict as the training code saves it: the used tensors, and the unused ones
    with their published names and shapes."""
    cfg = policy.model_cfg
    state = {k: v.detach().clone() for k, v in policy.state_dict().items() if not is_unused_published(k, cfg)}
    state.update(unused_published_tensors(cfg, torch.Generator().manual_seed(seed + 2)))
    return state


def workspace_cfg(model_cfg, use_ema=True, published_sizes=False):
    """The training cfg as the published workspace stores it; sizes the published code hard-codes are
    added under policy.obs_encoder.{rgb_model,fusion} unless `published_sizes`."""
    m = model_cfg
    h, w = m["image_size"]
    obs = {key: {"shape": [h, w, 3], "type": "rgb"} for key in m["rgb_keys"]}
    obs.update({key: {"shape": [h, w, 3], "type": "pointmap"} for key in m["pointmap_keys"]})
    obs.update({key: {"shape": [dim], "type": "low_dimx"} for key, dim in zip(m["lowdim_keys"], m["lowdim_dims"])})
    sched = m["scheduler"]
    pm = m["pointmap_vit"]
    u = m["unet"]
    obs_encoder = {
        "_target_": "diffusion_policy.model.vision.spatial_encoder.SpatialEncoder",
        "shape_meta": "${shape_meta}",
        "rgb_model": {"_target_": "diffusion_policy.model.vision.model_getter.get_rgb_model",
                      "name": "dinov2_spatial", "weights": None, "return_attention": True},
        "resize_shape": None, "crop_shape": None, "random_crop": False, "use_group_norm": True,
        "share_rgb_model": False, "imagenet_norm": True, "use_spatial_attention": True, "use_modality_embed": True,
        "pointmap_cfg": {"model_type": "vit", "in_channels": 3, "out_dim": m["fusion"]["d_model"], "img_size": h,
                         "patch_size": pm["patch_size"], "embed_dim": pm["embed_dim"], "depth": pm["depth"],
                         "num_heads": pm["num_heads"]},
        "freeze_rgb": False, "pretrained_rgb_path": None,
    }
    if not published_sizes:
        d = m["dino"]
        obs_encoder["rgb_model"].update({k: d[k] for k in ("embed_dim", "depth", "num_heads", "mlp_dim", "patch_size")})
        obs_encoder["pointmap_cfg"]["mlp_ratio"] = pm["ff_dim"] / pm["embed_dim"]
        f = m["fusion"]
        obs_encoder["fusion"] = {"d_model": f["d_model"], "nhead": f["num_heads"], "dim_feedforward": f["ff_dim"],
                                 "num_layers": f["depth"]}
    cfg = {
        "name": "train_dp_robotwin", "task_name": "stack_blocks_two",
        "shape_meta": {"obs": obs, "action": {"shape": [m["action_dim"]]}},
        "horizon": m["horizon"], "n_obs_steps": m["n_obs_steps"], "n_action_steps": m["n_action_steps"],
        "n_latency_steps": 0, "obs_as_global_cond": True,
        "policy": {
            "_target_": "diffusion_policy.policy.diffusion_unet_image_policy.DiffusionUnetImagePolicy",
            "shape_meta": "${shape_meta}",
            "noise_scheduler": {"_target_": "diffusers.schedulers.scheduling_ddpm.DDPMScheduler",
                                "num_train_timesteps": sched["num_train_timesteps"], "beta_start": 0.0001,
                                "beta_end": 0.02, "beta_schedule": sched["beta_schedule"],
                                "variance_type": sched["variance_type"], "clip_sample": sched["clip_sample"],
                                "prediction_type": sched["prediction_type"]},
            "obs_encoder": obs_encoder,
            "horizon": "${horizon}", "n_action_steps": "${eval:'${n_action_steps}+${n_latency_steps}'}",
            "n_obs_steps": "${n_obs_steps}", "num_inference_steps": sched["num_inference_steps"],
            "obs_as_global_cond": "${obs_as_global_cond}",
            "diffusion_step_embed_dim": u["step_embed_dim"], "down_dims": u["down_dims"],
            "kernel_size": u["kernel_size"], "n_groups": u["n_groups"], "cond_predict_scale": u["cond_predict_scale"],
        },
        "training": {"device": "cuda:0", "seed": 42, "use_ema": use_ema, "num_epochs": 602},
    }
    return OmegaConf.create(cfg)


def save_checkpoint(path, policy, use_ema=True, seed=0, published_sizes=False):
    """Writes a training-workspace checkpoint whose 'ema_model' (or, without EMA, 'model') is `policy`."""
    deployed = published_state_dict(policy, seed)
    training = {k: v.clone() for k, v in deployed.items()}
    generator = torch.Generator().manual_seed(seed + 3)
    for name, value in training.items():
        if name.startswith("model."):
            training[name] = value + 0.01 * torch.randn(value.shape, generator=generator)
    optimizer = torch.optim.AdamW(policy.parameters(), lr=1e-4).state_dict()
    state_dicts = {"model": training, "ema_model": deployed, "optimizer": optimizer} if use_ema else \
        {"model": deployed, "optimizer": optimizer}
    payload = {"cfg": workspace_cfg(policy.model_cfg, use_ema, published_sizes), "state_dicts": state_dicts,
               "pickles": {}}
    torch.save(payload, path, pickle_module=dill)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out")
    parser.add_argument("--size", choices=sorted(SIZES), default="small")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-ema", action="store_true", help="cfg.training.use_ema false; only 'model' saved")
    args = parser.parse_args()
    policy = random_policy(model_config(args.size), args.seed)
    save_checkpoint(args.out, policy, use_ema=not args.no_ema, seed=args.seed,
                    published_sizes=args.size == "published")


if __name__ == "__main__":
    main()
