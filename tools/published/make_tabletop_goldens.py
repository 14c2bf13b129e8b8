#!/usr/bin/python3
"""Runs the published ReMAP-DP code on the bundled trained tabletop policy and writes its actions
as test goldens.

    REMAPDP_PUBLISHED=... REMAPDP_DINOV2=... tools/published/make_tabletop_goldens.py \
        --checkpoint RUN_DIR/checkpoints/latest.ckpt --cli build/tools/remapdp \
        --out tests/data/published/tabletop

Run by hand, never by CI; the outputs are committed. Steps:
1. The checkpoint (tools/train/train_tabletop.py's, in the published workspace layout) is converted
   by remapdp-convert; the result must be byte for byte the bundled
   examples/data/sim/tabletop_policy.rmap, so the goldens are those of the policy that ships.
2. `remapdp record-dataset` records episode EPISODE_SEED of the task, a seed training never saw.
3. The published workspace loads the checkpoint; its EMA policy's predict_action runs on the first
   STEPS training samples of that episode, read by the published dataset class, with recorded
   noise (torch.randn replays noise.npy, a trained scheduler's steps of draws per call).

Outputs in --out: noise.npy (STEPS * num_inference_steps draws) and actions.npy (STEPS,
n_action_steps, action_dim), the executed chunk of each call; tests/sim/test_trained_policy.cpp
replays the same episode through `remapdp replay` and compares.
"""
import argparse
import filecmp
import os
import subprocess
import sys
import tempfile

import dill
import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE = os.path.normpath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(SOURCE, "tools", "train"))
import published_env  # noqa: E402,F401  (paths and stand-ins first)
import make_published_goldens as published  # noqa: E402
import train_tabletop  # noqa: E402

BUNDLED = os.path.join(SOURCE, "examples", "data", "sim", "tabletop_policy.rmap")
RIG = os.path.join(SOURCE, "examples", "data", "sim", "tabletop_rig.json")
EPISODE_SEED = 2000000  # tests/sim/test_trained_policy.cpp records the same episode
STEPS = 3
NOISE_SEED = 5


def check_bundled_conversion(checkpoint, tmp):
    converted = os.path.join(tmp, "converted.rmap")
    subprocess.run([sys.executable, os.path.join(SOURCE, "tools", "convert_checkpoint.py"), checkpoint, converted,
                    "--rig", RIG], check=True, stdout=subprocess.DEVNULL)
    if not filecmp.cmp(converted, BUNDLED, shallow=False):
        sys.exit(f"make_tabletop_goldens: {checkpoint} does not convert to {BUNDLED}")


def ema_policy(checkpoint):
    from diffusion_policy.workspace.train_dp_robotwin_workspace import TrainDiffusionUnetImageWorkspace
    with open(checkpoint, "rb") as f:
        payload = torch.load(f, pickle_module=dill, map_location="cpu")
    cfg = payload["cfg"]
    train_tabletop.use_dinov2_sizes(cfg)
    with tempfile.TemporaryDirectory() as run_dir:
        workspace = TrainDiffusionUnetImageWorkspace(cfg, output_dir=run_dir)
        workspace.load_payload(payload)
    policy = workspace.ema_model
    policy.eval()
    return cfg, policy


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--checkpoint", required=True)
    parser.add_argument("--cli", required=True, help="the remapdp tool")
    parser.add_argument("--out", required=True)
    args = parser.parse_args()
    from diffusion_policy.dataset.pmp_dataset import ManiSkillDataset
    with tempfile.TemporaryDirectory() as tmp:
        check_bundled_conversion(args.checkpoint, tmp)
        episode = os.path.join(tmp, "episode.zarr")
        published.run_cli(args.cli, "record-dataset", "--episodes", "1", "--seed", str(EPISODE_SEED), "--out", episode)
        cfg, policy = ema_policy(args.checkpoint)
        dataset = ManiSkillDataset(episode, horizon=cfg.horizon, pad_before=cfg.n_obs_steps - 1,
                                   pad_after=cfg.n_action_steps - 1, seed=42, val_ratio=0.0)
        per_call = int(cfg.policy.num_inference_steps)
        action_dim = int(cfg.task.shape_meta.action.shape[0])
        noise = np.random.default_rng(NOISE_SEED).standard_normal(
            (STEPS * per_call, cfg.horizon, action_dim)).astype(np.float32)
        actions = []
        for step in range(STEPS):
            obs = {key: value[None] for key, value in dataset[step]["obs"].items()}
            with published.recorded_randn(noise[step * per_call:(step + 1) * per_call]), torch.no_grad():
                actions.append(policy.predict_action(obs)["action"][0].numpy())
    os.makedirs(args.out, exist_ok=True)
    published.save(args.out, "noise", noise)
    published.save(args.out, "actions", np.stack(actions).astype(np.float32))


if __name__ == "__main__":
    main()
