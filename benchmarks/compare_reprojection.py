#!/usr/bin/python3
"""The observation geometry, Python reference (numpy + Open3D) vs the C++ SDK, on the same frames.

usage: compare_reprojection.py --bench build/benchmarks/bench_reprojection [--episode E.json] [--runs N]

Times remapdp_reference.geometry.observation() on frame 0 of the episode (whole observation, and
its voxelise + three views part, which is what the published code's 481 ms covers), runs the C++
BM_WholeObservation on the same episode, and prints the ratio.
"""
import argparse
import json
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tools", "reference"))
from remapdp_reference import geometry  # noqa: E402
from remapdp_reference.episode import read_episode  # noqa: E402


def best_of(runs, function):
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bench", required=True, help="path of the built bench_reprojection")
    parser.add_argument("--episode", default=os.path.join(HERE, "..", "examples", "data", "sample_episode", "episode.json"))
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args()

    episode, frames = read_episode(args.episode)
    rig, frames = episode["rig"], frames[0][0]
    points, colors = geometry.crop(*geometry.fuse(frames), rig["workspace_bounds"])
    width, height = rig["image_size"]
    cameras = [geometry.virtual_camera(v["pos"], v["lookat"], v["up"], rig["fov_deg"], width, height) for v in rig["views"]]

    def project_part():
        means, mean_colors = geometry.voxel_down_sample(points, colors, rig["voxel_size"])
        for camera in cameras:
            geometry.render_view(means, mean_colors, camera, rig["point_size"], rig["channel_order"])

    python_whole = best_of(args.runs, lambda: geometry.observation(frames, rig))
    python_project = best_of(args.runs, project_part)

    out = subprocess.run([args.bench, "--benchmark_filter=BM_WholeObservation/threads:1/", "--benchmark_format=json",
                          "--benchmark_repetitions=5", "--benchmark_report_aggregates_only=true"],
                         check=True, capture_output=True, text=True).stdout
    results = {b["name"]: b for b in json.loads(out)["benchmarks"]}
    cpp = results["BM_WholeObservation/threads:1/real_time_median"]
    scale = {"us": 1e-6, "ms": 1e-3, "ns": 1e-9}[cpp["time_unit"]]
    cpp_wall, cpp_cpu = cpp["real_time"] * scale, cpp["cpu_time"] * scale

    print("frames: %d cameras, %d pixels, %d points in the workspace" %
          (len(frames), sum(f["depth"].size for f in frames), len(points)))
    print("python reference, whole observation:        %8.1f ms" % (python_whole * 1e3))
    print("python reference, voxelise + %d views:       %8.1f ms" % (len(cameras), python_project * 1e3))
    print("C++ whole observation (median, 1 thread):   %8.3f ms wall, %.3f ms cpu" % (cpp_wall * 1e3, cpp_cpu * 1e3))
    print("ratio python / C++ (whole, cpu time):       %8.0fx" % (python_whole / cpp_cpu))


if __name__ == "__main__":
    main()
