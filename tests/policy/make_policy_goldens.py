"""Golden data for the end-to-end policy tests: a seeded reference checkpoint, its .rmap from
remapdp-convert, and the reference policy's outputs on the bundled sample episode.

    make_policy_goldens.py OUT_DIR SOURCE_DIR SIZE   (SIZE: small | published)

Writes OUT_DIR/SIZE/: model.rmap, rig.json, episode.json (the sample episode with that rig), noise.npy (100 draws), views_fK_NAME_{rgb,pointmap}.npy
for each episode frame K, and for each call of a control loop over the episode (history rules of
published-semantics.md §2: the oldest frame repeated while fewer than n_obs_steps exist) the reference's
call_C_{action,horizon,features}.npy; call_C uses frames `calls.json`[C]. ddim10_* repeats the
last call with a 10-step DDIM scheduler. At the small size, decisions_* is a case where the RGB
chain's batch decision changes when a frame joins the history (see decisions_case).
"""

import json
import os
import subprocess
import sys

import numpy as np
import torch

from remapdp_reference import geometry
from remapdp_reference.checkpoint import model_config, random_policy, range_normalizer, save_checkpoint
from remapdp_reference.episode import load_episode, obs_dict
from remapdp_reference.scheduler import DDIMScheduler, make_scheduler


def write_episode_with_rig(path, rig, out):
    """The sample episode with `rig` and absolute image paths, for `remapdp predict`."""
    with open(path) as f:
        episode = json.load(f)
    root = os.path.dirname(os.path.abspath(path))
    for frame in episode["frames"]:
        for cam in frame["cameras"]:
            cam["rgb"] = os.path.join(root, cam["rgb"])
            cam["depth"] = os.path.join(root, cam["depth"])
    episode["rig"] = rig
    with open(out, "w") as f:
        json.dump(episode, f)


def run_call(policy, history, noise, prefix, out):
    obs = obs_dict(policy, history)
    result = policy.predict_action(obs, noise=noise)
    features = policy.global_cond(obs).reshape(len(history), -1)
    np.save(os.path.join(out, prefix + "_action.npy"), result["action"][0].numpy().astype(np.float32))
    np.save(os.path.join(out, prefix + "_horizon.npy"), result["action_pred"][0].numpy().astype(np.float32))
    np.save(os.path.join(out, prefix + "_features.npy"), features.numpy().astype(np.float32))


def convert(policy, out, name, source, published=False):
    """Saves `policy` as a workspace checkpoint and converts it with remapdp-convert to OUT/name.rmap."""
    checkpoint = os.path.join(out, name + ".ckpt")
    save_checkpoint(checkpoint, policy, seed=7, published_sizes=published)
    subprocess.run([sys.executable, os.path.join(source, "tools/convert_checkpoint.py"), checkpoint,
                    os.path.join(out, name + ".rmap"), "--rig", os.path.join(out, "rig.json")], check=True)
    os.remove(checkpoint)


def decisions_case(policy, views, frames, noise, out, source):
    """An rgb normaliser fitted on raw values [0, 204]: a dark frame alone stays <= 1 after it, a
    bright one goes above, so the batch's "max > 1" decision flips when the bright frame joins."""
    for key in policy.rgb_keys:
        policy.normalizer.set_params(key, *range_normalizer([0, 0, 0], [204, 204, 204]))
    policy.model_cfg["normalizer"] = policy.normalizer.to_config()
    convert(policy, out, "decisions_model", source)
    dark = {name: dict(view, rgb=(view["rgb"] // 2)) for name, view in views[0].items()}
    for name, view in dark.items():
        np.save(os.path.join(out, f"views_dark_{name}_rgb.npy"), view["rgb"])
    run_call(policy, [(dark, frames[0][1]), (dark, frames[0][1])], noise, "decisions_call_0", out)
    run_call(policy, [(dark, frames[0][1]), (views[1], frames[1][1])], noise, "decisions_call_1", out)


def main():
    out_root, source, size = sys.argv[1], sys.argv[2], sys.argv[3]
    out = os.path.join(out_root, size)
    os.makedirs(out, exist_ok=True)
    torch.set_num_threads(2)

    with open(os.path.join(source, "examples/data/robotwin_rig.json")) as f:
        rig = json.load(f)
    cfg = model_config(size)
    rig["image_size"] = list(cfg["image_size"])[::-1]  # [width, height]
    with open(os.path.join(out, "rig.json"), "w") as f:
        json.dump(rig, f, indent=1)

    policy = random_policy(cfg, seed=7)
    convert(policy, out, "model", source, published=size == "published")

    episode_path = os.path.join(source, "examples/data/sample_episode/episode.json")
    frames = load_episode(episode_path)
    write_episode_with_rig(episode_path, rig, os.path.join(out, "episode.json"))
    views = [geometry.observation(cameras, rig) for cameras, _ in frames]
    for k, frame_views in enumerate(views):
        for name, view in frame_views.items():
            np.save(os.path.join(out, f"views_f{k}_{name}_rgb.npy"), view["rgb"])
            np.save(os.path.join(out, f"views_f{k}_{name}_pointmap.npy"), view["pointmap"].astype(np.float32))

    noise = np.random.default_rng(11).standard_normal((100, cfg["horizon"], cfg["action_dim"])).astype(np.float32)
    np.save(os.path.join(out, "noise.npy"), noise)

    # A control loop over the episode: call C sees frames [max(C-1, 0), C] (published size: the last call only).
    n_obs = cfg["n_obs_steps"]
    calls = [[max(c - i, 0) for i in reversed(range(n_obs))] for c in range(len(frames))]
    if size == "published":
        calls = calls[-1:]
    for c, frame_ids in enumerate(calls):
        history = [(views[k], frames[k][1]) for k in frame_ids]
        run_call(policy, history, noise, f"call_{c}", out)
    with open(os.path.join(out, "calls.json"), "w") as f:
        json.dump(calls, f)

    policy.noise_scheduler = DDIMScheduler(num_train_timesteps=100, beta_schedule="squaredcos_cap_v2",
                                           clip_sample=True, prediction_type="epsilon")
    policy.noise_scheduler.set_timesteps(10)
    run_call(policy, [(views[k], frames[k][1]) for k in calls[-1]], noise, "ddim10", out)
    if size == "small":
        policy.noise_scheduler = make_scheduler(cfg)
        decisions_case(policy, views, frames, noise, out, source)


if __name__ == "__main__":
    main()
