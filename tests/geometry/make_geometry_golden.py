"""Golden data for the geometry tests: views of the published algorithm (remapdp_reference.geometry,
Open3D as the voxel oracle) for several scenes, and raw Open3D voxel_down_sample results.

usage: make_geometry_golden.py OUT_DIR SOURCE_DIR
  OUT_DIR/voxel/<case>/{points,colors,means,mean_colors}.npy     Open3D output in its own order
  OUT_DIR/views/<scene>/episode.json (+ PNGs for synthetic scenes)
  OUT_DIR/views/<scene>/expected/frame_<k>/<view>_{rgb,pointmap,depth,valid}.npy
"""
import json
import os
import shutil
import sys

import cv2
import numpy as np
import open3d as o3d

from remapdp_reference import geometry
from remapdp_reference.episode import load_episode


def write_voxel_case(out, name, points, colors, voxel):
    directory = os.path.join(out, "voxel", name)
    os.makedirs(directory, exist_ok=True)
    cloud = o3d.geometry.PointCloud()
    cloud.points = o3d.utility.Vector3dVector(points.astype(np.float64))
    cloud.colors = o3d.utility.Vector3dVector(colors.astype(np.float32) / np.float32(255))
    down = cloud.voxel_down_sample(voxel)
    np.save(os.path.join(directory, "points.npy"), points)
    np.save(os.path.join(directory, "colors.npy"), colors)
    np.save(os.path.join(directory, "means.npy"), np.asarray(down.points))
    np.save(os.path.join(directory, "mean_colors.npy"), np.asarray(down.colors))
    with open(os.path.join(directory, "voxel_size.txt"), "w") as f:
        f.write(repr(voxel))


def voxel_cases(out, rng):
    # A workspace-sized cloud of 200k points around a few surfaces, like a fused RGB-D frame.
    n = 200_000
    surface = rng.integers(0, 4, n)
    points = rng.random((n, 3)) * np.array([1.2, 0.88, 0.9]) + np.array([-0.6, -0.5, 0.6])
    points[surface == 0, 2] = 0.74 + 0.002 * rng.standard_normal((surface == 0).sum())
    write_voxel_case(out, "workspace", points.astype(np.float32), rng.integers(0, 256, (n, 3), dtype=np.uint8), 0.005)
    # Points exactly on voxel boundaries and at negative coordinates.
    grid = (rng.integers(-40, 40, (20_000, 3)) * 0.01).astype(np.float32)
    write_voxel_case(out, "boundaries", grid, rng.integers(0, 256, (20_000, 3), dtype=np.uint8), 0.01)
    write_voxel_case(out, "single_point", np.array([[0.1, -0.2, 0.3]], np.float32), np.array([[10, 20, 30]], np.uint8), 0.005)


def write_expected(scene_dir, episode_path, rig):
    for k, (cameras, _) in enumerate(load_episode(episode_path)):
        directory = os.path.join(scene_dir, "expected", "frame_%d" % k)
        os.makedirs(directory, exist_ok=True)
        for name, view in geometry.observation(cameras, rig).items():
            for kind, array in view.items():
                np.save(os.path.join(directory, "%s_%s.npy" % (name, kind)), array)


def look_at_world_to_camera(eye, target, up):
    eye, target, up = (np.asarray(a, dtype=np.float64) for a in (eye, target, up))
    forward = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(forward, up)
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    world_from_camera = np.eye(4)
    world_from_camera[:3, :3] = np.stack([right, down, forward], axis=1)
    world_from_camera[:3, 3] = eye
    return np.linalg.inv(world_from_camera)


def synthetic_scene(scene_dir, rng):
    """Three cameras of different sizes over a wavy, noisy-coloured surface, with depth holes."""
    os.makedirs(scene_dir, exist_ok=True)
    cameras = [("a", (160, 120), (0.0, -0.7, 1.3)), ("b", (200, 150), (0.5, 0.3, 1.2)), ("c", (120, 90), (-0.5, 0.1, 1.1))]
    frames = []
    for k in range(2):
        frame_cameras = []
        for name, (width, height), eye in cameras:
            f = 0.6 * width
            K = [[f, 0.0, (width - 1) / 2], [0.0, f, (height - 1) / 2], [0.0, 0.0, 1.0]]
            world_to_camera = look_at_world_to_camera(np.array(eye) + 0.02 * k, (0.0, 0.0, 0.75), (0, 0, 1))
            v, u = np.mgrid[0:height, 0:width]
            depth_m = 0.9 + 0.12 * np.sin(u / 13.0 + k) * np.cos(v / 9.0) + 0.05 * (u > width / 2)
            depth = np.round(depth_m * 1000).astype(np.uint16)
            depth[rng.random(depth.shape) < 0.05] = 0
            rgb = np.clip(np.stack([u * 255 // width, v * 255 // height, np.full_like(u, 128)], -1)
                          + rng.integers(-40, 40, (height, width, 3)), 0, 255).astype(np.uint8)
            stem = "%s_%d" % (name, k)
            cv2.imwrite(os.path.join(scene_dir, stem + ".png"), rgb[:, :, ::-1])
            cv2.imwrite(os.path.join(scene_dir, stem + "_depth.png"), depth)
            frame_cameras.append({"name": name, "rgb": stem + ".png", "depth": stem + "_depth.png", "depth_scale": 0.001,
                                  "K": K, "world_to_camera": world_to_camera.tolist()})
        frames.append({"cameras": frame_cameras, "state": [0.5 * k] * 4})
    rig = {
        "views": [
            {"name": "top", "pos": [0.0, 0.0, 2.0], "lookat": [0.0, 0.0, 0.7], "up": [0, 0, 1]},  # up fallback
            {"name": "side", "pos": [-1.0, -0.3, 1.0], "lookat": [0.0, 0.0, 0.8], "up": [0, 0, 1]},
            {"name": "close", "pos": [0.1, -0.5, 1.0], "lookat": [0.1, 0.0, 0.8], "up": [0, 0.2, 1]},  # border pile-up
        ],
        "workspace_bounds": [[-0.5, 0.5], [-0.4, 0.4], [0.6, 1.2]],
        "voxel_size": 0.01, "fov_deg": 50, "image_size": [96, 64], "point_size": 4, "channel_order": "rgb"}
    with open(os.path.join(scene_dir, "episode.json"), "w") as f:
        json.dump({"rig": rig, "frames": frames}, f)
    return rig


def main():
    out, source = sys.argv[1], sys.argv[2]
    rng = np.random.default_rng(7)
    voxel_cases(out, rng)
    views = os.path.join(out, "views")
    shutil.rmtree(views, ignore_errors=True)

    sample = os.path.join(source, "examples", "data", "sample_episode", "episode.json")
    with open(os.path.join(source, "examples", "data", "robotwin_rig.json")) as f:
        robotwin = json.load(f)
    scene = os.path.join(views, "sample_robotwin")
    os.makedirs(scene)
    shutil.copy(sample, os.path.join(scene, "episode.json"))
    for name in os.listdir(os.path.dirname(sample)):
        shutil.copy(os.path.join(os.path.dirname(sample), name), scene)
    write_expected(scene, os.path.join(scene, "episode.json"), robotwin)
    # The same frames with single-pixel splats, RGB order and a wide non-square image.
    small = dict(robotwin, point_size=1, channel_order="rgb", image_size=[128, 72], fov_deg=60)
    scene = os.path.join(views, "sample_small_splats")
    shutil.copytree(os.path.join(views, "sample_robotwin"), scene, ignore=shutil.ignore_patterns("expected"))
    with open(os.path.join(scene, "episode.json")) as f:
        episode = json.load(f)
    episode["rig"] = small
    with open(os.path.join(scene, "episode.json"), "w") as f:
        json.dump(episode, f)
    write_expected(scene, os.path.join(scene, "episode.json"), small)

    scene = os.path.join(views, "synthetic")
    rig = synthetic_scene(scene, rng)
    write_expected(scene, os.path.join(scene, "episode.json"), rig)


if __name__ == "__main__":
    main()
