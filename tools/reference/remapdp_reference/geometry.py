"""The published ReMAP-DP observation geometry (published-semantics.md §1) in numpy.

Written as the published code computes it: float32 back-projection, inclusive float32 crop,
Open3D's voxel_down_sample (the oracle for voxelisation), projection with np.round and np.clip,
and far-to-near painting of square splats after a stable sort on depth. Two choices make the result
a deterministic function of the input, so that the C++ SDK can be compared pixel for pixel:
- Open3D returns voxels in hash-map order; we put them in ascending voxel index (ix, iy, iz),
  recovered from each mean, which is the C++ VoxelGrid's order.
- Poses are inverted as [R^T | -R^T t] and applied with explicit left-to-right sums (no BLAS), so
  both sides produce the same bits.
"""
import math

import numpy as np
import open3d as o3d

ROBOTWIN_RIG = {
    "views": [
        {"name": "xy", "pos": [-0.032, -0.6, 1.55], "lookat": [-0.032, 0.15, 0.55], "up": [0, 0.8, 0.6]},
        {"name": "xz", "pos": [-0.05, -0.9, 0.9], "lookat": [-0.05, 0, 0.9], "up": [0, 0, 1]},
        {"name": "yz", "pos": [1.0, 0, 0.9], "lookat": [-0.05, 0, 0.9], "up": [0, 0, 1]},
    ],
    "workspace_bounds": [[-0.6, 0.6], [-0.5, 0.38], [0.6, 1.5]],
    "voxel_size": 0.005,
    "fov_deg": 37,
    "image_size": [224, 224],
    "point_size": 2,
    "channel_order": "bgr",
}


def rigid_inverse(pose):
    """[R^T | -R^T t] of a 4x4 rigid pose, each entry summed left to right."""
    r, t = pose[:3, :3], pose[:3, 3]
    inverse = np.eye(4)
    inverse[:3, :3] = r.T
    for i in range(3):
        inverse[i, 3] = -(r[0, i] * t[0] + r[1, i] * t[1] + r[2, i] * t[2])
    return inverse


def opengl_to_opencv(world_from_camera_gl):
    """OpenGL camera-to-world pose -> OpenCV axes: negate camera y and z before applying it."""
    return world_from_camera_gl @ np.diag([1.0, -1.0, -1.0, 1.0])


def back_project(rgb, depth, K, world_from_camera, depth_scale=0.001):
    """World points (float32, N x 3) and colours (float32 in [0, 1]) of one RGB-D frame, row-major."""
    height, width = depth.shape
    if depth.dtype == np.uint16:
        z = depth.astype(np.float32) / np.float32(1.0 / depth_scale)
    else:
        z = depth.astype(np.float32)
    v, u = np.meshgrid(np.arange(height), np.arange(width), indexing="ij")
    keep = (z > 0) & np.isfinite(z)
    z, u, v = z[keep], u[keep], v[keep]
    # Integer pixel minus a float64 intrinsic times float32 depth: numpy computes it in float64.
    fx, fy, cx, cy = (np.float64(K[0, 0]), np.float64(K[1, 1]), np.float64(K[0, 2]), np.float64(K[1, 2]))
    x = (u - cx) * z / fx
    y = (v - cy) * z / fy
    camera = [x, y, z.astype(np.float64)]
    m = world_from_camera
    world = np.stack([(m[i, 0] * camera[0] + m[i, 1] * camera[1] + m[i, 2] * camera[2] + m[i, 3]) for i in range(3)],
                     axis=1).astype(np.float32)
    colors = rgb[keep].astype(np.float32) / np.float32(255)
    return world, colors


def fuse(frames):
    """Concatenates the back-projections of frames given as dicts with rgb (HxWx3 uint8, RGB), depth,
    depth_scale, K and world_to_camera (OpenCV axes)."""
    clouds = [back_project(f["rgb"], f["depth"], f["K"], rigid_inverse(f["world_to_camera"]), f["depth_scale"])
              for f in frames]
    return np.concatenate([c[0] for c in clouds]), np.concatenate([c[1] for c in clouds])


def crop(points, colors, bounds):
    """Inclusive workspace crop; the published projection compares the float32 points in float64."""
    keep = np.ones(len(points), dtype=bool)
    wide = points.astype(np.float64)
    for axis, (lo, hi) in enumerate(bounds):
        keep &= (wide[:, axis] >= lo) & (wide[:, axis] <= hi)
    return points[keep], colors[keep]


def voxel_down_sample(points, colors, voxel_size):
    """Open3D's voxel_down_sample, then the voxels sorted by (ix, iy, iz): float64 means."""
    if len(points) == 0:
        return np.zeros((0, 3)), np.zeros((0, 3))
    cloud = o3d.geometry.PointCloud()
    cloud.points = o3d.utility.Vector3dVector(points.astype(np.float64))
    cloud.colors = o3d.utility.Vector3dVector(colors.astype(np.float64))
    down = cloud.voxel_down_sample(voxel_size)
    means, mean_colors = np.asarray(down.points), np.asarray(down.colors)
    anchor = points.astype(np.float64).min(axis=0) - voxel_size * 0.5
    index = np.floor((means - anchor) / voxel_size).astype(np.int64)
    order = np.lexsort((index[:, 2], index[:, 1], index[:, 0]))
    return means[order], mean_colors[order]


def _normalize(a):
    return a / math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


def _cross(a, b):
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def virtual_camera(pos, lookat, up, fov_deg, width, height):
    pos, lookat, up = (np.asarray(a, dtype=np.float64) for a in (pos, lookat, up))
    forward = _normalize(lookat - pos)
    side = _cross(forward, up)
    if math.sqrt(side[0] * side[0] + side[1] * side[1] + side[2] * side[2]) < 1e-6:
        side = _cross(forward, np.array([0.0, 1.0, 0.0]))
    right = _normalize(side)
    true_up = _normalize(_cross(right, forward))
    vmax = math.tan(math.radians(fov_deg) / 2.0)
    umax = vmax * width / height
    return {"pos": pos, "right": right, "up": true_up, "forward": forward, "width": width, "height": height,
            "umin": -umax, "umax": umax, "vmin": -vmax, "vmax": vmax}


def render_view(means, mean_colors, camera, point_size, channel_order):
    """The published projection and far-to-near splat painting: rgb uint8, pointmap float32, depth
    float32 (the winner's camera z) and valid uint8."""
    width, height = camera["width"], camera["height"]
    d = [means[:, i] - camera["pos"][i] for i in range(3)]
    cam = [d[0] * axis[0] + d[1] * axis[1] + d[2] * axis[2]
           for axis in (camera["right"], camera["up"], camera["forward"])]
    keep = cam[2] > 0.01
    x, y, z = (c[keep] for c in cam)
    points, colors = means[keep], mean_colors[keep]
    u, v = x / z, y / z
    umin, umax, vmin, vmax = camera["umin"], camera["umax"], camera["vmin"], camera["vmax"]
    px = np.clip(np.round((u - umin) / (umax - umin) * (width - 1)), 0, width - 1).astype(np.int64)
    py = np.clip(np.round((vmax - v) / (vmax - vmin) * (height - 1)), 0, height - 1).astype(np.int64)
    # Far to near, stable: among equal depths the later point paints last and stays.
    order = np.argsort(-z, kind="stable")
    rank = np.empty(len(z), dtype=np.int64)
    rank[order] = np.arange(len(z))
    last_painter = np.full(height * width, -1, dtype=np.int64)
    r = point_size // 2
    for dy in range(-r, r + 1):
        for dx in range(-r, r + 1):
            xx, yy = px + dx, py + dy
            inside = (xx >= 0) & (xx < width) & (yy >= 0) & (yy < height)
            np.maximum.at(last_painter, yy[inside] * width + xx[inside], rank[inside])
    filled = last_painter >= 0
    winner = order[last_painter[filled]]
    rgb = np.zeros((height * width, 3), dtype=np.uint8)
    pointmap = np.zeros((height * width, 3), dtype=np.float32)
    depth = np.zeros(height * width, dtype=np.float32)
    rgb[filled] = np.clip(np.round(colors[winner] * 255), 0, 255).astype(np.uint8)
    pointmap[filled] = points[winner].astype(np.float32)
    depth[filled] = z[winner].astype(np.float32)
    if channel_order == "bgr":
        rgb = rgb[:, ::-1]
    return {"rgb": np.ascontiguousarray(rgb.reshape(height, width, 3)),
            "pointmap": pointmap.reshape(height, width, 3), "depth": depth.reshape(height, width),
            "valid": filled.astype(np.uint8).reshape(height, width)}


def observation(frames, rig):
    """One rendered view per rig view (dict name -> images), from frames as in fuse()."""
    points, colors = crop(*fuse(frames), rig["workspace_bounds"])
    means, mean_colors = voxel_down_sample(points, colors, rig["voxel_size"])
    width, height = rig["image_size"]
    views = {}
    for view in rig["views"]:
        camera = virtual_camera(view["pos"], view["lookat"], view["up"], rig["fov_deg"], width, height)
        views[view["name"]] = render_view(means, mean_colors, camera, rig["point_size"], rig["channel_order"])
    return views
