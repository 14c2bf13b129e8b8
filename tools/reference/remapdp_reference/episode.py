"""Recorded episodes (docs/rig-and-episode.md) as the reference reads them, and the published
policy's obs_dict built from a history of reprojected frames."""

import json
import os

import cv2
import numpy as np


def read_camera(root, cam):
    """One camera of a frame, as geometry.observation takes it (colour in RGB order)."""
    bgr = cv2.imread(os.path.join(root, cam["rgb"]), cv2.IMREAD_COLOR)
    return {"rgb": bgr[:, :, ::-1].copy(),
            "depth": cv2.imread(os.path.join(root, cam["depth"]), cv2.IMREAD_UNCHANGED),
            "depth_scale": cam["depth_scale"], "K": np.asarray(cam["K"], dtype=np.float64),
            "world_to_camera": np.asarray(cam["world_to_camera"], dtype=np.float64)}


def read_episode(path):
    """The episode's JSON and, per frame, (cameras, state)."""
    with open(path) as f:
        episode = json.load(f)
    root = os.path.dirname(path)
    frames = [([read_camera(root, cam) for cam in frame["cameras"]], np.asarray(frame["state"], dtype=np.float32))
              for frame in episode["frames"]]
    return episode, frames


def load_episode(path):
    """Per frame, (cameras, state)."""
    return read_episode(path)[1]


def obs_dict(policy, history):
    """history: list of (views, state) of n_obs_steps frames -> the reference's obs_dict (B = 1)."""
    obs = {}
    for rgb_key, pmp_key in zip(policy.rgb_keys, policy.pointmap_keys):
        name = rgb_key[:-len("_plane")]
        rgb = np.stack([v[name]["rgb"] for v, _ in history]).astype(np.float32)
        pmp = np.stack([v[name]["pointmap"] for v, _ in history]).astype(np.float32)
        obs[rgb_key] = rgb.transpose(0, 3, 1, 2)[None]
        obs[pmp_key] = pmp.transpose(0, 3, 1, 2)[None]
    obs[policy.lowdim_keys[0]] = np.stack([s for _, s in history])[None]
    return obs
