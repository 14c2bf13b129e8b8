#!/usr/bin/python3
"""Runs the published ReMAP-DP code itself and writes what it computes as test goldens.

    REMAPDP_PUBLISHED=... REMAPDP_DINOV2=... tools/published/make_published_goldens.py \
        --size small|published --cli build/tools/remapdp --out tests/data/published/SIZE

Run by hand, never by CI (CI has no checkout of the published code); the outputs are committed.
Besides the SDK's own packages it needs python3-torchvision, python3-termcolor and python3-pandas.
published_env.py says what stands in for the packages Debian lacks. Steps:
1. The training cfg as hydra composes it for `train.py --config-name=train_dp_robotwin
   task=beat_block_hammer` (dp.yaml, then the task yaml under `task`, then train_dp_robotwin.yaml),
   resized for the small test model, resolved as train.py resolves it.
2. The published training workspace builds its policy from that cfg; the normaliser is fitted by
   the published LinearNormalizer on the sample episode's published views and states (RGB planes
   uint8, as the published dataset keeps them) and seeded actions.
3. A workspace checkpoint is written by the published save_checkpoint and converted by
   remapdp-convert; the SDK's seeded-model writer (`remapdp init-model`, seed SEED) fills the
   converted config with weights, which are loaded into the published policy (model and EMA);
   the workspace's checkpoint of those must convert back to exactly the seeded tensors.
4. The published deployment wrapper (deploy_policy.py: encode_obs, PolicyWrapper.get_action) runs
   a control loop over the sample episode with recorded noise (torch.randn replays noise.npy).

Outputs in --out: model_config.json (`remapdp init-model --config` input),
checkpoint_layout.json (the published checkpoint's entries, cfg and tensor shapes), noise.npy,
views/F/KEY.npy (the published obs of frame F, as `remapdp predict --views` reads them),
call_C_{action,horizon,features}.npy for call C of the loop (frames calls.json[C], oldest first),
and, at the small size, replay.zarr (two episodes written by the published ReplayBuffer), with
replay_actions.npy (the executed chunks of every training sample of episode 1, through the
published dataset class) and replay_noise.npy (100 draws a step), and demo_action.npy, the last
executed chunk of `remapdp demo`'s control loop with demo_noise.npy.
"""
import argparse
import collections
import contextlib
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile

import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE = os.path.normpath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(SOURCE, "tools", "reference"))
import published_env  # noqa: E402  (paths and stand-ins first)
from omegaconf import OmegaConf  # noqa: E402

import published_cfg  # noqa: E402

from remapdp_reference.rmap import read_rmap  # noqa: E402

SEED = 7
EPISODE = os.path.join(SOURCE, "examples", "data", "sample_episode", "episode.json")
# The sample episode's cameras as the RoboTwin observation names them (deploy_policy.encode_obs).
CAMERA_NAMES = {"front": "front_camera", "head": "head_camera", "left_wrist": "left_camera",
                "right_wrist": "right_camera"}
# RoboTwin's 28-value agent_pos, in encode_obs's order: joint_action then endpose fields.
STATE_FIELDS = [("joint_action", "left_arm", 6), ("joint_action", "left_gripper", 1),
                ("joint_action", "right_arm", 6), ("joint_action", "right_gripper", 1),
                ("endpose", "left_endpose", 7), ("endpose", "right_endpose", 7)]

# The small test model: every size the published cfg exposes, shrunk; the fusion transformer keeps
# the sizes SpatialEncoder hard-codes. DINOv2's size is the hub's (dinov2_vits14) in the published
# code; the small one is built by published_env's hub stand-in and named in rgb_model for the
# converter (get_rgb_model ignores the extra keys).
SMALL_DINOV2 = {"embed_dim": 128, "depth": 2, "num_heads": 2, "mlp_dim": 256}
SMALL = {
    "image": 28,
    "policy": {"down_dims": [16, 32, 64], "diffusion_step_embed_dim": 8, "n_groups": 4},
    "obs_encoder": {"rgb_dim": SMALL_DINOV2["embed_dim"], "rgb_model": SMALL_DINOV2,
                    "pointmap_cfg": {"img_size": 28, "embed_dim": 16, "depth": 2, "num_heads": 2, "mlp_ratio": 2.0}},
}


def dinov2_sizes(size):
    """The hub stand-in's DINOv2 sizes for `size` (None: ViT-S/14 itself)."""
    if size != "small":
        return None
    d = SMALL_DINOV2
    return {"embed_dim": d["embed_dim"], "depth": d["depth"], "num_heads": d["num_heads"],
            "mlp_ratio": d["mlp_dim"] / d["embed_dim"], "img_size": 70}


def compose_cfg(size):
    cfg = published_cfg.compose_train_cfg("beat_block_hammer")
    if size == "small":
        for key, meta in cfg.task.shape_meta.obs.items():
            if meta.type in ("rgb", "pointmap"):
                meta.shape = [SMALL["image"], SMALL["image"], 3]
        cfg.policy = OmegaConf.merge(cfg.policy, SMALL["policy"], {"obs_encoder": SMALL["obs_encoder"]})
    cfg.training.device = "cpu"
    return published_cfg.resolve(cfg, now=lambda pattern: "2026.01.01-00.00.00")


def read_episode(path=EPISODE):
    """Per frame, (cameras, state); each camera with its name in the episode."""
    from remapdp_reference.episode import read_episode as read
    episode, frames = read(path)
    for frame, (cameras, _) in zip(episode["frames"], frames):
        for cam, entry in zip(cameras, frame["cameras"]):
            cam["name"] = entry["name"]
    return frames


def robotwin_observation(cameras, state):
    """One frame as RoboTwin hands it to deploy_policy.encode_obs."""
    observation = {}
    for cam in cameras:
        name = CAMERA_NAMES[cam["name"]]
        observation[name] = {"rgb": cam["rgb"], "depth": cam["depth"].astype(np.float64),
                             "intrinsic_cv": cam["K"], "extrinsic_cv": cam["world_to_camera"]}
    fields = collections.defaultdict(dict)
    at = 0
    for group, key, width in STATE_FIELDS:
        fields[group][key] = state[at:at + width]
        at += width
    return {"observation": observation, **fields}


def published_views(deploy, frame, image_size):
    """encode_obs of the deployment wrapper; at another image size, its projection resized only."""
    project = deploy.project_to_tripleplane
    if image_size != 224:
        deploy.project_to_tripleplane = lambda *a, **kw: project(*a, **dict(kw, img_size=(image_size, image_size)))
    try:
        return deploy.encode_obs(robotwin_observation(*frame))
    finally:
        deploy.project_to_tripleplane = project


def fit_normalizer(workspace_policy, views, rng, action_dim):
    """The published LinearNormalizer fitted as the dataset's get_normalizer fits it ('limits')."""
    from diffusion_policy.model.common.normalizer import LinearNormalizer
    data = {key: np.stack([v[key] for v in views]) for key in views[0]}
    data["action"] = rng.uniform(-1.5, 1.5, (len(views), action_dim)).astype(np.float32)
    normalizer = LinearNormalizer()
    normalizer.fit(data=data, last_n_dims=1, mode="limits")
    workspace_policy.set_normalizer(normalizer)


@contextlib.contextmanager
def recorded_randn(draws):
    """torch.randn hands out the recorded draws in order; every draw must be used, once."""
    original = torch.randn
    queue = iter(draws)
    used = []

    def randn(*size, **kwargs):
        requested = kwargs.get("size", size[0] if len(size) == 1 and not isinstance(size[0], int) else size)
        shape = tuple(requested)
        if shape[-2:] != draws.shape[-2:]:
            raise RuntimeError(f"recorded noise: torch.randn{shape} is not a sample-shaped draw")
        used.append(shape)
        return torch.from_numpy(next(queue).copy()).reshape(shape).to(kwargs.get("dtype") or torch.float32)

    torch.randn = randn
    try:
        yield
    finally:
        torch.randn = original
    if len(used) != len(draws):
        raise RuntimeError(f"recorded noise: {len(used)} draws taken of {len(draws)}")


def run_cli(cli, *args):
    subprocess.run([cli, *args], check=True, stdout=subprocess.DEVNULL)


def convert(convert_script, checkpoint, rig, out_rmap):
    subprocess.run([sys.executable, convert_script, checkpoint, out_rmap, "--rig", rig], check=True,
                   stdout=subprocess.DEVNULL)
    return read_rmap(out_rmap)


def write_rig(cfg, path):
    with open(os.path.join(SOURCE, "examples", "data", "robotwin_rig.json")) as f:
        rig = json.load(f)
    image = cfg.task.shape_meta.obs.xy_plane.shape[0]
    rig["image_size"] = [image, image]
    with open(path, "w") as f:
        json.dump(rig, f, indent=1)


def checkpoint_layout(path):
    """What a published checkpoint holds, without its values: for the converter's CI tests."""
    import dill
    payload = torch.load(path, map_location="cpu", pickle_module=dill)
    return {"payload": sorted(payload), "cfg": OmegaConf.to_container(payload["cfg"]),
            "state_dicts": {name: ({k: list(v.shape) for k, v in sd.items()} if name != "optimizer"
                                   else sorted(sd)) for name, sd in payload["state_dicts"].items()},
            "pickles": sorted(payload["pickles"])}


def dinov2_backbones(policy):
    """(state-dict prefix, DINOv2 backbone) of every rgb key."""
    encoder = policy.obs_encoder
    return [(f"obs_encoder.key_model_map.{key}.backbone.", encoder.key_model_map[key].backbone)
            for key in encoder.rgb_keys]


def check_resized_pos_embed(policy, converted):
    """The converter resizes DINOv2's stored position grid once, as the published model does on every
    call (dinov2's interpolate_pos_encoding): the same values."""
    image = policy.obs_encoder.key_shape_map[policy.obs_encoder.rgb_keys[0]][0]
    for prefix, backbone in dinov2_backbones(policy):
        with torch.no_grad():
            tokens = torch.zeros(1, 1 + (image // backbone.patch_size) ** 2, backbone.embed_dim)
            published = backbone.interpolate_pos_encoding(tokens, image, image).numpy()
        if not np.array_equal(published, converted[prefix + "pos_embed"]):
            sys.exit(f"{prefix}pos_embed: the converter's resize differs from dinov2's")


def set_pos_embeds(policy, state):
    """DINOv2's position embeddings at the views' patch grid, as the SDK stores them: dinov2 then
    uses them as they are (the resize to that grid is checked by check_resized_pos_embed)."""
    for prefix, backbone in dinov2_backbones(policy):
        backbone.pos_embed = torch.nn.Parameter(torch.empty_like(state[prefix + "pos_embed"]), requires_grad=False)


def seeded_weights(workspace, cfg, cli, convert_script, out, tmp):
    """The converted config filled with the SDK's seeded tensors, loaded into the workspace's model
    and EMA model; the workspace's checkpoint of them must convert back to the same tensors, whose
    .rmap (in tmp) is returned."""
    rig = os.path.join(tmp, "rig.json")
    write_rig(cfg, rig)
    initial = os.path.join(tmp, "initial.ckpt")
    workspace.save_checkpoint(path=initial, use_thread=False)
    model_config = {"model": convert(convert_script, initial, rig, os.path.join(tmp, "initial.rmap"))[0]["model"]}
    config_path = os.path.join(out, "model_config.json")
    with open(config_path, "w") as f:
        json.dump(model_config, f, indent=1)
    check_resized_pos_embed(workspace.model, read_rmap(os.path.join(tmp, "initial.rmap"))[1])
    seeded = os.path.join(tmp, "seeded.rmap")
    run_cli(cli, "init-model", "--config", config_path, "--seed", str(SEED), "--out", seeded)
    _, tensors = read_rmap(seeded)
    for policy in (workspace.model, workspace.ema_model):
        state = {k: torch.from_numpy(np.ascontiguousarray(v)) for k, v in tensors.items()}
        set_pos_embeds(policy, state)
        fitted = policy.normalizer.state_dict()
        missing, unexpected = policy.load_state_dict(state, strict=False)
        policy.normalizer.load_state_dict(fitted)  # loading rebuilds it from the (normaliser-less) state
        unread = [k for k in missing if not k.startswith("normalizer.") and "_dummy_variable" not in k]
        if unexpected or any(not is_unused(k) for k in unread):
            sys.exit(f"seeded weights do not fit the published policy: missing {unread}, unexpected {unexpected}")
    final = os.path.join(tmp, "seeded.ckpt")
    workspace.save_checkpoint(path=final, use_thread=False)
    _, converted = convert(convert_script, final, rig, os.path.join(tmp, "seeded_again.rmap"))
    if sorted(converted) != sorted(tensors) or any(not np.array_equal(converted[k], tensors[k]) for k in tensors):
        sys.exit("the published workspace's checkpoint does not convert back to the seeded tensors")
    with open(os.path.join(out, "checkpoint_layout.json"), "w") as f:
        json.dump(checkpoint_layout(final), f, indent=1)
    return os.path.join(tmp, "seeded_again.rmap")


def seeded_policy(cfg, views, cli, convert_script, out, tmp):
    """The published workspace's EMA policy for cfg (eval mode), its normaliser fitted on views,
    holding the seeded weights; and the .rmap its checkpoint converts to (in tmp)."""
    from diffusion_policy.workspace.train_dp_robotwin_workspace import TrainDiffusionUnetImageWorkspace
    workspace = TrainDiffusionUnetImageWorkspace(cfg, output_dir=tmp)
    for policy in (workspace.model, workspace.ema_model):
        fit_normalizer(policy, views, np.random.default_rng(SEED), cfg.task.shape_meta.action.shape[0])
    rmap = seeded_weights(workspace, cfg, cli, convert_script, out, tmp)
    workspace.ema_model.eval()
    return workspace.ema_model, rmap


# Tensors of published modules the policy never reads: the DINOv2 mask token, the rgb wrapper's
# attention pool and projection, the PointMap ViT's head (the converter drops them).
UNUSED = re.compile(r"obs_encoder\.key_model_map\.[a-z_]+\.(backbone\.mask_token|attn_pool\..*|proj\..*|head\..*)")


def is_unused(name):
    return UNUSED.fullmatch(name) is not None


def recording_predictions(policy):
    """Wraps the policy's predict_action; each call's result and encoder output are kept."""
    predict = policy.predict_action
    records = []
    features = []
    policy.obs_encoder.register_forward_hook(lambda module, args, output: features.append(output.detach().clone()))

    def recorded(obs_dict):
        result = predict(obs_dict)
        records.append(dict(result, features=features[-1]))
        return result

    policy.predict_action = recorded
    return records


def save(out, name, array):
    path = os.path.join(out, name)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    np.save(path, np.ascontiguousarray(array))


def control_loop(deploy, policy, cfg, views, draws_of_call, records):
    """Call C observes frame C through PolicyWrapper (which pads the history with the first
    frame, as eval() feeds it) and predicts with draws_of_call(C); returns the calls' records."""
    wrapper = deploy.PolicyWrapper(policy, cfg, torch.device("cpu"))
    first = len(records)
    for c, frame_views in enumerate(views):
        wrapper.update_obs(frame_views)
        with recorded_randn(draws_of_call(c)), torch.no_grad():
            wrapper.get_action()
    return records[first:]


def save_calls(out, cfg, calls):
    for c, result in enumerate(calls):
        save(out, f"call_{c}_action.npy", result["action"][0].numpy().astype(np.float32))
        save(out, f"call_{c}_horizon.npy", result["action_pred"][0].numpy().astype(np.float32))
        save(out, f"call_{c}_features.npy", result["features"].numpy().astype(np.float32))
    with open(os.path.join(out, "calls.json"), "w") as f:
        json.dump([[max(c - i, 0) for i in reversed(range(cfg.n_obs_steps))] for c in range(len(calls))], f)


# `remapdp demo --control-steps 2`: the bundled scene filmed by the sample cameras less the front one.
DEMO_FRAMES = 2
DEMO_CAMERAS = ("head", "left_wrist", "right_wrist")


def demo(deploy, policy, cfg, cli, records, noise, out):
    """The control loop of `remapdp demo --control-steps DEMO_FRAMES --noise demo_noise.npy`: the frames it
    renders (here by `remapdp render-episode`, which films the same poses), 100 draws a step."""
    with tempfile.TemporaryDirectory() as tmp:
        run_cli(cli, "render-episode", "--scene", os.path.join(SOURCE, "examples", "data", "scene", "tabletop.obj"),
                "--control-steps", str(DEMO_FRAMES), "--out", tmp)
        frames = [([c for c in cameras if c["name"] in DEMO_CAMERAS], state)
                  for cameras, state in read_episode(os.path.join(tmp, "episode.json"))]
    image = cfg.task.shape_meta.obs.xy_plane.shape[0]
    views = [published_views(deploy, frame, image) for frame in frames]
    calls = control_loop(deploy, policy, cfg, views, lambda c: noise[100 * c:100 * (c + 1)], records)
    save(out, "demo_noise.npy", noise)
    save(out, "demo_action.npy", calls[-1]["action"][0].numpy().astype(np.float32))


# The replay dataset: two episodes of the sample episode's views cycled (the published sampler
# needs at least horizon - pad_after + 1 frames for an episode to have samples).
REPLAY_EPISODE_LENGTHS = [11, 10]
REPLAY_EPISODE = 1


def write_replay_dataset(views, actions, out):
    """A zarr written by the published ReplayBuffer, as the published dataset class reads it."""
    import zarr
    from diffusion_policy.common.replay_buffer import ReplayBuffer
    path = os.path.join(out, "replay.zarr")
    buffer = ReplayBuffer.create_empty_zarr(storage=zarr.DirectoryStore(path))
    frame = 0
    for length in REPLAY_EPISODE_LENGTHS:
        steps = [views[(frame + i) % len(views)] for i in range(length)]
        episode = {key: np.stack([v[key] for v in steps]) for key in steps[0] if key != "agent_pos"}
        episode["state"] = np.stack([v["agent_pos"] + np.float32(0.01 * i) for i, v in enumerate(steps)])
        episode["action"] = actions[frame:frame + length]
        buffer.add_episode(episode)
        frame += length
    return path


def replay(policy, cfg, zarr_path, noise_per_step, out):
    """The published dataset's samples of REPLAY_EPISODE through predict_action, step by step: the
    sample whose first observation is frame s predicts step s + n_obs_steps - 1."""
    from diffusion_policy.dataset.pmp_dataset import ManiSkillDataset
    dataset = ManiSkillDataset(zarr_path, horizon=cfg.horizon, pad_before=cfg.n_obs_steps - 1,
                               pad_after=cfg.n_action_steps - 1, seed=42, val_ratio=0.0)
    start = sum(REPLAY_EPISODE_LENGTHS[:REPLAY_EPISODE])
    samples = [i for i, index in enumerate(dataset.sampler.indices)
               if start <= index[0] < start + REPLAY_EPISODE_LENGTHS[REPLAY_EPISODE]]
    actions = []
    for step, sample in enumerate(samples):
        obs = {key: value[None] for key, value in dataset[sample]["obs"].items()}
        draws = noise_per_step[100 * step:100 * (step + 1)]
        with recorded_randn(draws), torch.no_grad():
            actions.append(policy.predict_action(obs)["action"][0].numpy())
    save(out, "replay_actions.npy", np.stack(actions).astype(np.float32))
    save(out, "replay_noise.npy", noise_per_step[:100 * len(samples)])


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", choices=["small", "published"], required=True)
    parser.add_argument("--cli", required=True, help="the remapdp command (init-model, render-episode)")
    parser.add_argument("--convert", default=os.path.join(SOURCE, "tools", "convert_checkpoint.py"),
                        help="remapdp-convert (default: this tree's)")
    parser.add_argument("--out", required=True)
    args = parser.parse_args()
    out = os.path.abspath(args.out)
    if os.path.isdir(out):
        shutil.rmtree(out)
    os.makedirs(out)
    torch.set_num_threads(2)
    published_env.dinov2_sizes = dinov2_sizes(args.size)

    import deploy_policy as deploy

    cfg = compose_cfg(args.size)
    image = cfg.task.shape_meta.obs.xy_plane.shape[0]
    frames = read_episode()
    views = [published_views(deploy, frame, image) for frame in frames]
    for f, frame_views in enumerate(views):
        for key, value in frame_views.items():
            save(out, f"views/{f}/{key}.npy", value)

    with tempfile.TemporaryDirectory() as tmp:
        policy, _ = seeded_policy(cfg, views, args.cli, args.convert, out, tmp)

    rng = np.random.default_rng(SEED)
    noise = rng.standard_normal((100, cfg.horizon, cfg.task.shape_meta.action.shape[0])).astype(np.float32)
    save(out, "noise.npy", noise)
    records = recording_predictions(policy)
    save_calls(out, cfg, control_loop(deploy, policy, cfg, views, lambda c: noise, records))
    if args.size != "small":
        return
    action_dim = cfg.task.shape_meta.action.shape[0]
    recorded_actions = rng.uniform(-1.5, 1.5, (sum(REPLAY_EPISODE_LENGTHS), action_dim)).astype(np.float32)
    replay_noise = rng.standard_normal((100 * REPLAY_EPISODE_LENGTHS[REPLAY_EPISODE], cfg.horizon, action_dim))
    replay(policy, cfg, write_replay_dataset(views, recorded_actions, out), replay_noise.astype(np.float32), out)
    demo_noise = rng.standard_normal((100 * DEMO_FRAMES, cfg.horizon, action_dim)).astype(np.float32)
    demo(deploy, policy, cfg, args.cli, records, demo_noise, out)


if __name__ == "__main__":
    main()
