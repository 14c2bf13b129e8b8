"""Seeded random ReMAP-DP models of any size, saved as published training-workspace checkpoints.

    /usr/bin/python3 -m remapdp_reference.checkpoint OUT.ckpt [--size small|published] [--seed 0]

A checkpoint is what the published training workspace writes (published-semantics.md §4): torch.save with dill
of {'cfg': the resolved OmegaConf DictConfig, 'state_dicts': {'model', 'ema_model', 'optimizer'},
'pickles': {'_output_dir', 'global_step', 'epoch'}}, with the `_dummy_variable`s of diffusion_policy's
ModuleAttrMixin in both state dicts. 'ema_model' holds the weights ReMAPDPPolicy computes with;
'model' differs from it (training weights), so a reader that takes the wrong one is caught.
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

POINTMAP_HEAD_DIM = 256  # SpatialEncoder's PointMapViT default out_dim, which dp_pmp.yaml keeps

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
        "fusion": {"d_model": 256, "depth": 2, "num_heads": 4, "ff_dim": 1024, "ln_eps": 1e-5},
        "down_dims": [16, 32, 64], "step_embed_dim": 8, "n_groups": 4,
    },
}


def model_config(size="small", agent_dim=28, action_dim=14, horizon=16, n_obs_steps=2, n_action_steps=8,
                 channel_order="bgr", pointmap_only=False):
    """A model config (docs/model-config.md) without normaliser values and rig: those come with weights.
    `pointmap_only`: the published dp_pmp.yaml's encoder (no rgb key; each PointMap ViT's head)."""
    s = copy.deepcopy(SIZES[size])
    networks = {"pointmap_vit": s["pointmap_vit"]}
    if pointmap_only:
        s["pointmap_vit"]["out_dim"] = POINTMAP_HEAD_DIM
        view = POINTMAP_HEAD_DIM
    else:
        networks.update(dino=s["dino"], fusion=s["fusion"])
        view = s["fusion"]["d_model"]
    frame = len(POINTMAP_KEYS) * view + agent_dim
    return {
        "horizon": horizon, "n_obs_steps": n_obs_steps, "n_action_steps": n_action_steps, "action_dim": action_dim,
        "rgb_keys": [] if pointmap_only else list(RGB_KEYS), "pointmap_keys": list(POINTMAP_KEYS),
        "lowdim_keys": ["agent_pos"], "lowdim_dims": [agent_dim],
        "image_size": s["image_size"], **networks,
        "unet": {"input_dim": action_dim, "global_cond_dim": n_obs_steps * frame, "step_embed_dim": s["step_embed_dim"],
                 "down_dims": s["down_dims"], "kernel_size": 5, "n_groups": s["n_groups"], "cond_predict_scale": True},
        "scheduler": dict(SCHEDULER),
        "preprocess": {"mode": "published", "channel_order": channel_order},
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
    """Realistic stats: images on the raw uint8 range [0, 255] (the published dataset fits them on its
    uint8 planes); pointmaps on the workspace bounds and the empty pixels' 0; agent_pos and action on
    random per-dimension ranges."""
    norm = policy.normalizer
    for key in policy.rgb_keys:
        norm.set_params(key, *range_normalizer([0, 0, 0], [255, 255, 255]))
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
    """Whether `name` belongs to a published module the policy never reads (published-semantics.md §2): the
    DINOv2 mask_token, the rgb wrapper's attn_pool and proj, the PointMap ViT's head; without rgb keys,
    the rgb model SpatialEncoder builds and shares under `rgb` all the same."""
    if not model_cfg["rgb_keys"]:
        return name.startswith("obs_encoder.key_model_map.rgb.")
    for key in model_cfg["rgb_keys"]:
        p = f"obs_encoder.key_model_map.{key}."
        if name == p + "backbone.mask_token" or name.startswith((p + "attn_pool.", p + "proj.")):
            return True
    return any(name.startswith(f"obs_encoder.key_model_map.{key}.head.") for key in model_cfg["pointmap_keys"])


# Without rgb keys SpatialEncoder still builds the cfg's rgb model (dinov2_vits14) under `rgb`; a
# stand-in of its first tensors, at the small DINOv2's width, is enough to be seen and skipped.
SHARED_RGB_MODEL = {"backbone.cls_token": (1, 1, 32), "backbone.pos_embed": (1, 26, 32),
                    "backbone.patch_embed.proj.weight": (32, 3, 14, 14), "backbone.norm.weight": (32,)}


def unused_published_tensors(model_cfg, generator):
    """The unused tensors with the published names and shapes (attn_pool = Linear(D, 1) + Softmax,
    proj = Linear(D, fusion width), head = Linear(E, fusion width); without rgb keys, the shared rgb
    model)."""
    if not model_cfg["rgb_keys"]:
        extra = {f"obs_encoder.key_model_map.rgb.{name}": 0.02 * torch.randn(shape, generator=generator)
                 for name, shape in SHARED_RGB_MODEL.items()}
        for key in RGB_KEYS:  # the dataset's get_normalizer fits the rgb planes all the same
            for field in ("scale", "offset", "input_stats.min", "input_stats.max", "input_stats.mean",
                          "input_stats.std"):
                extra[f"normalizer.params_dict.{key}.{field}"] = torch.rand(3, generator=generator)
        return extra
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
    for key in policy.rgb_keys[1:]:  # frozen, same init
        policy.obs_encoder.key_model_map[key].load_state_dict(
            policy.obs_encoder.key_model_map[policy.rgb_keys[0]].state_dict())
    fit_normalizer(policy, np.random.default_rng(seed))
    policy.model_cfg["normalizer"] = policy.normalizer.to_config()
    policy.eval()
    return policy


# ModuleAttrMixin gives every diffusion_policy module an empty parameter; the policy and its mask
# generator are two such modules.
DUMMY_VARIABLES = ("_dummy_variable", "mask_generator._dummy_variable")


def published_state_dict(policy, seed=0):
    """The policy's state dict as DiffusionUnetImagePolicy.state_dict() holds it: the used tensors, the
    unused ones with their published names and shapes and the two empty dummies, in the published
    module order (dummy, obs_encoder, model, mask_generator, normalizer)."""
    cfg = policy.model_cfg
    tensors = {k: v.detach().clone() for k, v in policy.state_dict().items() if not is_unused_published(k, cfg)}
    tensors.update(unused_published_tensors(cfg, torch.Generator().manual_seed(seed + 2)))
    state = {DUMMY_VARIABLES[0]: torch.empty(0)}
    state.update((k, v) for k, v in tensors.items() if k.startswith(("obs_encoder.", "model.")))
    state[DUMMY_VARIABLES[1]] = torch.empty(0)
    state.update((k, v) for k, v in tensors.items() if k.startswith("normalizer."))
    assert len(state) == len(tensors) + len(DUMMY_VARIABLES), sorted(set(tensors) - set(state))
    return state


# The published training run (dp.yaml, train_dp_robotwin.yaml, task/beat_block_hammer.yaml): what the
# cfg records besides the network's sizes.
WORKSPACE_NAME = "PushCube-v1-rgbpmp-frozen"  # train_dp_robotwin.yaml's `name`, which RoboTwin runs keep
WORKSPACE_TARGET = "diffusion_policy.workspace.train_dp_robotwin_workspace.TrainDiffusionUnetImageWorkspace"
TASK_FILE, TASK_NAME = "beat_block_hammer", "BeatBlockHammer"
RUN_DATE, RUN_TIME = "2025.02.11", "10.00.00"  # what ${now:...} resolved to; fixed, so files are reproducible
ADAMW = {"lr": 1.0e-4, "betas": [0.95, 0.999], "eps": 1.0e-8, "weight_decay": 1.0e-6}
EPOCH, GLOBAL_STEP = 600, 60000
# SpatialEncoder hard-codes its fusion transformer; the DINOv2 wrapper and PointMapViT their sizes below.
HARD_CODED_FUSION = {"d_model": 256, "depth": 2, "num_heads": 4, "ff_dim": 1024}
HUB_DINO = {"embed_dim": 384, "depth": 12, "num_heads": 6, "mlp_dim": 1536, "patch_size": 14}  # dinov2_vits14
VIT_MLP_RATIO = 4.0


def obs_encoder_cfg(m, shape_meta, published_sizes):
    """policy.obs_encoder: SpatialEncoder's kwargs. Sizes the published code cannot take from the cfg
    must be the published ones; the DINOv2 width reaches it as `rgb_dim`, the PointMap ViT through
    `pointmap_cfg`, and the DINOv2 depth, heads, MLP width and patch as extra `rgb_model` kwargs that
    get_rgb_model ignores (remapdp-convert reads them). `published_sizes`: only the published keys."""
    fusion = {k: m["fusion"][k] for k in HARD_CODED_FUSION}
    if fusion != HARD_CODED_FUSION:
        raise ValueError(f"fusion {fusion}: the published SpatialEncoder builds only {HARD_CODED_FUSION}")
    d, pm = m["dino"], m["pointmap_vit"]
    rgb_model = {"_target_": "diffusion_policy.model.vision.model_getter.get_rgb_model", "name": "dinov2_spatial",
                 "weights": None, "return_attention": True}
    pointmap_cfg = {"model_type": "vit", "in_channels": 3, "out_dim": fusion["d_model"], "img_size": m["image_size"][0],
                    "patch_size": pm["patch_size"], "embed_dim": pm["embed_dim"], "depth": pm["depth"],
                    "num_heads": pm["num_heads"]}
    mlp_ratio = pm["ff_dim"] / pm["embed_dim"]
    extra = {}
    if published_sizes:
        dino = {k: d[k] for k in HUB_DINO}
        if dino != HUB_DINO or mlp_ratio != VIT_MLP_RATIO:
            raise ValueError(f"published_sizes: DINOv2 {dino} or PointMap MLP ratio {mlp_ratio} is not the published one")
    else:
        rgb_model.update({k: d[k] for k in ("depth", "num_heads", "mlp_dim", "patch_size")})
        pointmap_cfg["mlp_ratio"] = mlp_ratio
        extra["rgb_dim"] = d["embed_dim"]
    return {"_target_": "diffusion_policy.model.vision.spatial_encoder.SpatialEncoder",
            "shape_meta": copy.deepcopy(shape_meta), "rgb_model": rgb_model, "resize_shape": None, "crop_shape": None,
            "random_crop": False, "use_group_norm": True, "share_rgb_model": False, "imagenet_norm": True,
            "use_spatial_attention": True, "use_modality_embed": True, "pointmap_cfg": pointmap_cfg,
            "freeze_rgb": False, "pretrained_rgb_path": None, **extra}


def pointmap_only_encoder_cfg(m, shape_meta):
    """policy.obs_encoder of dp_pmp.yaml: SpatialEncoder's defaults, the rgb model it builds and never
    runs, and the PointMap ViT through `pointmap_cfg` (its MLP ratio as an extra key)."""
    pm = m["pointmap_vit"]
    return {"_target_": "diffusion_policy.model.vision.spatial_encoder.SpatialEncoder",
            "shape_meta": copy.deepcopy(shape_meta),
            "rgb_model": {"_target_": "diffusion_policy.model.vision.model_getter.get_rgb_model",
                          "name": "dinov2_vits14"},
            "pointmap_cfg": {"model_type": "vit", "patch_size": pm["patch_size"], "embed_dim": pm["embed_dim"],
                             "depth": pm["depth"], "num_heads": pm["num_heads"], "out_dim": pm["out_dim"],
                             "mlp_ratio": pm["ff_dim"] / pm["embed_dim"]}}


def task_cfg(m, shape_meta, device):
    """`task`: task/beat_block_hammer.yaml as dp.yaml's defaults list places it, resolved."""
    To, Ta = m["n_obs_steps"], m["n_action_steps"]
    runner = {"_target_": "diffusion_policy.env_runner.pmp_runner.ManiSkillRunner", "eval_episodes": 10,
              "max_steps": 210, "n_obs_steps": To, "n_action_steps": Ta, "fps": 10, "n_envs": None, "n_train": None,
              "n_test": None, "control_mode": "pd_ee_delta_pose", "task_name": TASK_NAME, "num_eval_envs": 1,
              "sim_backend": "cpu", "device": device, "use_point_crop": False, "projection_mode": "perspective"}
    dataset = {"_target_": "diffusion_policy.dataset.pmp_dataset.ManiSkillDataset",
               "zarr_path": f"data/robotwin_{TASK_FILE}_expert.zarr", "horizon": m["horizon"],
               "pad_before": To - 1, "pad_after": Ta - 1, "seed": 42, "val_ratio": 0.02, "max_train_episodes": 200}
    # The task file's `task_name: ${name}` is an absolute interpolation: the workspace's name.
    return {"name": TASK_NAME, "task_name": WORKSPACE_NAME, "shape_meta": copy.deepcopy(shape_meta),
            "env_runner": runner, "dataset": dataset}


def workspace_cfg(model_cfg, use_ema=True, published_sizes=False):
    """The cfg the published workspace stores: train_dp_robotwin.yaml over dp.yaml with the task file
    under `task`, as hydra composes them (its own `hydra` node removed) and train.py resolves them
    (OmegaConf.resolve: no interpolation is left), struct mode on."""
    m = model_cfg
    h, w = m["image_size"]
    obs = {key: {"shape": [h, w, 3], "type": "rgb"} for key in m["rgb_keys"]}
    obs.update({key: {"shape": [h, w, 3], "type": "pointmap"} for key in m["pointmap_keys"]})
    obs.update({key: {"shape": [dim], "type": "low_dimx"} for key, dim in zip(m["lowdim_keys"], m["lowdim_dims"])})
    shape_meta = {"obs": obs, "action": {"shape": [m["action_dim"]]}}
    sched, u = m["scheduler"], m["unet"]
    device, latency = "cuda:0", 0
    stamp = f"{RUN_DATE}-{RUN_TIME}_{WORKSPACE_NAME}_{TASK_NAME}"
    loader = {"batch_size": 64, "num_workers": 0, "shuffle": True, "pin_memory": True, "persistent_workers": False}
    cfg = {
        "name": WORKSPACE_NAME, "_target_": WORKSPACE_TARGET, "task_name": TASK_NAME,
        "shape_meta": copy.deepcopy(shape_meta), "exp_name": "default",
        "horizon": m["horizon"], "n_obs_steps": m["n_obs_steps"], "n_action_steps": m["n_action_steps"],
        "n_latency_steps": latency, "dataset_obs_steps": m["n_obs_steps"], "past_action_visible": False,
        "keypoint_visible_rate": 1.0, "obs_as_global_cond": True,
        "policy": {
            "_target_": "diffusion_policy.policy.diffusion_unet_image_policy.DiffusionUnetImagePolicy",
            "shape_meta": copy.deepcopy(shape_meta),
            "noise_scheduler": {"_target_": "diffusers.schedulers.scheduling_ddpm.DDPMScheduler",
                                "num_train_timesteps": sched["num_train_timesteps"], "beta_start": 0.0001,
                                "beta_end": 0.02, "beta_schedule": sched["beta_schedule"],
                                "variance_type": sched["variance_type"], "clip_sample": sched["clip_sample"],
                                "prediction_type": sched["prediction_type"]},
            "obs_encoder": (obs_encoder_cfg(m, shape_meta, published_sizes) if m["rgb_keys"]
                            else pointmap_only_encoder_cfg(m, shape_meta)),
            "use_point_crop": False, "projection_mode": "perspective",
            "horizon": m["horizon"], "n_action_steps": m["n_action_steps"] + latency,
            "n_obs_steps": m["n_obs_steps"], "num_inference_steps": sched["num_inference_steps"],
            "obs_as_global_cond": True, "diffusion_step_embed_dim": u["step_embed_dim"],
            "down_dims": list(u["down_dims"]), "kernel_size": u["kernel_size"], "n_groups": u["n_groups"],
            "cond_predict_scale": u["cond_predict_scale"],
        },
        "ema": {"_target_": "diffusion_policy.model.diffusion.ema_model.EMAModel", "update_after_step": 0,
                "inv_gamma": 1.0, "power": 0.75, "min_value": 0.0, "max_value": 0.9999},
        "dataloader": dict(loader), "val_dataloader": dict(loader, shuffle=False),
        "optimizer": {"_target_": "torch.optim.AdamW", **copy.deepcopy(ADAMW)},
        "training": {"device": device, "seed": 42, "debug": False, "resume": True, "lr_scheduler": "cosine",
                     "lr_warmup_steps": 500, "num_epochs": 602, "gradient_accumulate_every": 1, "use_ema": use_ema,
                     "freeze_encoder": False, "rollout_every": 25, "checkpoint_every": 100, "val_every": 50,
                     "sample_every": 5, "max_train_steps": None, "max_val_steps": None, "tqdm_interval_sec": 1.0},
        "logging": {"project": "diffusion_policy_debug", "resume": True, "mode": "online", "name": stamp,
                    "tags": [WORKSPACE_NAME, TASK_NAME, "default"], "id": None, "group": None},
        "checkpoint": {"topk": {"monitor_key": "train_loss", "mode": "min", "k": 10,
                                "format_str": "epoch={epoch:04d}-train_loss={train_loss:.3f}.ckpt"},
                       "save_last_ckpt": True, "save_last_snapshot": False},
        "multi_run": {"run_dir": f"data/outputs/{RUN_DATE}/{RUN_TIME}_{WORKSPACE_NAME}_{TASK_NAME}",
                      "wandb_name_base": stamp},
        "task": task_cfg(m, shape_meta, device),
    }
    cfg = OmegaConf.create(cfg)
    OmegaConf.set_struct(cfg, True)
    return cfg


def adamw_state_dict(params, step):
    """torch.optim.AdamW's state dict after `step` steps over tensors shaped like `params`. The moments
    are zero-stride views of one zero: a trained optimizer's layout without its gigabytes."""
    group = torch.optim.AdamW([torch.nn.Parameter(torch.zeros(1))], **ADAMW).state_dict()["param_groups"][0]
    group["params"] = list(range(len(params)))
    zero = torch.zeros(())
    state = {i: {"step": torch.tensor(float(step)), "exp_avg": zero.expand(p.shape), "exp_avg_sq": zero.expand(p.shape)}
             for i, p in enumerate(params)}
    return {"state": state, "param_groups": [group]}


def save_checkpoint(path, policy, use_ema=True, seed=0, published_sizes=False):
    """Writes what BaseWorkspace.save_checkpoint writes for the published training workspace, with
    `policy` as the weights deploy_policy.py runs ('ema_model' with EMA, else 'model'): torch.save with
    dill of {'cfg', 'state_dicts': {'model', 'ema_model' (EMA only), 'optimizer'}, 'pickles':
    {'_output_dir', 'global_step', 'epoch'} (dill bytes)}."""
    deployed = published_state_dict(policy, seed)
    training = {k: v.clone() for k, v in deployed.items()}
    generator = torch.Generator().manual_seed(seed + 3)
    for name, value in training.items():
        if name.startswith("model."):
            training[name] = value + 0.01 * torch.randn(value.shape, generator=generator)
    state_dicts = {"model": training, "ema_model": deployed} if use_ema else {"model": deployed}
    # The optimizer holds model.parameters() as the workspace built it: no buffers, no normaliser yet.
    buffers = {name for name, _ in policy.named_buffers()}
    params = [v for k, v in state_dicts["model"].items() if k not in buffers and not k.startswith("normalizer.")]
    state_dicts["optimizer"] = adamw_state_dict(params, GLOBAL_STEP)
    pickles = {"_output_dir": dill.dumps(None), "global_step": dill.dumps(GLOBAL_STEP), "epoch": dill.dumps(EPOCH)}
    payload = {"cfg": workspace_cfg(policy.model_cfg, use_ema, published_sizes), "state_dicts": state_dicts,
               "pickles": pickles}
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
