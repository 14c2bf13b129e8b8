"""Fixtures of the io tests: small reference checkpoints, their conversions, and the expected values.

    make_io_fixtures.py OUT_DIR

OUT_DIR gets small*.ckpt (workspace checkpoints; EMA and not; small_pmp.ckpt of the PointMap-only
encoder, dp_pmp.yaml's, converted to small_pmp_f32.rmap with its expected tensors in pointmap_only/),
small_state_dict.pt + small_cfg.yaml,
rig_small.json, small_f32.rmap / small_bf16.rmap / small_model_weights.rmap (remapdp-convert),
expected/<tensor>.npy (what the f32 file must hold, pos_embed resized here with torch's interpolate),
expected_config.json, published_config.json and numpy-written .npy files.
"""
import contextlib
import io
import json
import os
import sys

import dill
import numpy as np
import torch
import torch.nn.functional as F
from omegaconf import OmegaConf

import convert_checkpoint
from remapdp_reference.checkpoint import (is_unused_published, model_config, published_state_dict, random_policy,
                                          save_checkpoint, workspace_cfg)


def small_rig():
    with open(os.path.join(os.environ["REMAPDP_SOURCE_DIR"], "examples", "data", "robotwin_rig.json")) as f:
        rig = json.load(f)
    rig["image_size"] = [28, 28]
    return rig


def convert(*args):
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        status = convert_checkpoint.main([str(a) for a in args])
    if status != 0:
        sys.exit(f"remapdp-convert {' '.join(map(str, args))} failed")


def baked_pos_embed(pos_embed, cfg):
    """DINOv2's interpolate_pos_encoding with the published arguments, written out independently."""
    dino = cfg["dino"]
    grid = dino["pos_embed_grid"]
    n = cfg["image_size"][0] // dino["patch_size"]
    factor = (n + dino["interpolate_offset"]) / grid
    patch = pos_embed[:, 1:].reshape(1, grid, grid, -1).permute(0, 3, 1, 2)
    patch = F.interpolate(patch, mode="bicubic", align_corners=False, antialias=False, scale_factor=(factor, factor))
    return torch.cat((pos_embed[:, :1], patch.permute(0, 2, 3, 1).reshape(1, n * n, -1)), dim=1)


def write_expected(out, policy):
    folder = os.path.join(out, "expected")
    os.makedirs(folder, exist_ok=True)
    for name, value in policy.state_dict().items():
        if name.startswith("normalizer.") or is_unused_published(name, policy.model_cfg):
            continue
        if name.endswith("backbone.pos_embed"):
            value = baked_pos_embed(value, policy.model_cfg)
        np.save(os.path.join(folder, name + ".npy"), value.detach().numpy().astype(np.float32))


def write_numpy_arrays(out):
    np.save(os.path.join(out, "numpy_f32.npy"), (np.arange(24, dtype=np.float32) * 0.5 - 3).reshape(2, 3, 4))
    np.save(os.path.join(out, "numpy_u8.npy"), np.arange(200, 256, dtype=np.uint8).reshape(7, 8))
    np.save(os.path.join(out, "numpy_i64.npy"), np.array([-(2 ** 40), 0, 7], dtype=np.int64))
    np.save(os.path.join(out, "numpy_fortran.npy"), np.asfortranarray(np.ones((3, 2), dtype=np.float32)))


def main(out):
    os.makedirs(out, exist_ok=True)
    rig = small_rig()
    with open(os.path.join(out, "rig_small.json"), "w") as f:
        json.dump(rig, f)
    policy = random_policy(model_config("small"), seed=7)

    save_checkpoint(os.path.join(out, "small.ckpt"), policy, use_ema=True, seed=7)
    save_checkpoint(os.path.join(out, "small_noema.ckpt"), policy, use_ema=False, seed=7)
    torch.save(published_state_dict(policy, seed=7), os.path.join(out, "small_state_dict.pt"))
    OmegaConf.save(workspace_cfg(policy.model_cfg), os.path.join(out, "small_cfg.yaml"))

    rig_path = os.path.join(out, "rig_small.json")
    convert(os.path.join(out, "small.ckpt"), os.path.join(out, "small_f32.rmap"), "--rig", rig_path)
    convert(os.path.join(out, "small.ckpt"), os.path.join(out, "small_bf16.rmap"), "--rig", rig_path, "--dtype", "bf16")
    convert(os.path.join(out, "small.ckpt"), os.path.join(out, "small_model_weights.rmap"), "--rig", rig_path,
            "--weights", "model")

    pointmap_only = random_policy(model_config("small", pointmap_only=True), seed=8)
    save_checkpoint(os.path.join(out, "small_pmp.ckpt"), pointmap_only, use_ema=True, seed=8)
    convert(os.path.join(out, "small_pmp.ckpt"), os.path.join(out, "small_pmp_f32.rmap"), "--rig", rig_path)
    write_expected(os.path.join(out, "pointmap_only"), pointmap_only)

    write_expected(out, policy)
    training = torch.load(os.path.join(out, "small.ckpt"), pickle_module=dill)["state_dicts"]["model"]
    np.save(os.path.join(out, "training_final_conv.npy"), training["model.final_conv.1.weight"].numpy())
    with open(os.path.join(out, "expected_config.json"), "w") as f:
        json.dump(dict(policy.model_cfg, rig=rig), f)
    published = dict(model_config("published"), normalizer=policy.model_cfg["normalizer"])
    published["rig"] = dict(rig, image_size=[224, 224])
    with open(os.path.join(out, "published_config.json"), "w") as f:
        json.dump(published, f)
    write_numpy_arrays(out)


if __name__ == "__main__":
    main(sys.argv[1])
