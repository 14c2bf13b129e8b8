"""PyTorch side of the encoder benchmarks: the reference ObsEncoder at the published sizes, timed on
the workloads bench_vit.cpp times (one DINOv2 view, one PointMap ViT view, one frame), with 1 and
2 threads; optionally runs bench_vit and prints both side by side.

    /usr/bin/python3 benchmarks/compare_encoder_pytorch.py [--bench build/benchmarks/bench_vit]

Times are the best of --repeats runs, wall clock and this process's CPU time (the machine may be
shared: CPU time shows what one run costs when it gets the cores).
"""
import argparse
import json
import os
import subprocess
import sys
import time

import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tools", "reference"))
from remapdp_reference.checkpoint import model_config  # noqa: E402
from remapdp_reference.encoder import ObsEncoder  # noqa: E402


def best_time(fn, repeats):
    wall, cpu = float("inf"), float("inf")
    fn()  # warm-up
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall = min(wall, time.perf_counter() - w0)
        cpu = min(cpu, time.process_time() - c0)
    return wall * 1e3, cpu * 1e3


def pytorch_times(repeats):
    cfg = model_config("published")
    encoder = ObsEncoder(cfg).eval()
    h, w = cfg["image_size"]
    rgb_key, pmp_key = encoder.rgb_keys[0], encoder.pointmap_keys[0]
    frame = {key: torch.rand(1, 3, h, w) for key in encoder.rgb_keys + encoder.pointmap_keys}
    frame["agent_pos"] = torch.randn(1, 28)
    workloads = {
        "DinoV2View": lambda: encoder.key_model_map[rgb_key](frame[rgb_key]),
        "PointMapViTView": lambda: encoder.key_model_map[pmp_key](frame[pmp_key]),
        "EncodeFrame": lambda: encoder(frame),
    }
    results = {}
    with torch.no_grad():
        for threads in (1, 2):
            torch.set_num_threads(threads)
            for name, fn in workloads.items():
                results[(name, threads)] = best_time(fn, repeats)
    return results


def cpp_times(bench):
    workloads = "DinoV2View/threads:[12]/format:0|PointMapViTView|EncodeFrame/threads:[12]/format:0"
    out = subprocess.run([bench, "--benchmark_format=json", "--benchmark_filter=" + workloads],
                         check=True, capture_output=True, text=True).stdout
    results = {}
    for b in json.loads(out)["benchmarks"]:
        name = b["name"].split("/")[0][3:]
        threads = int(b["name"].split("threads:")[1].split("/")[0])
        scale = {"ms": 1.0, "us": 1e-3, "ns": 1e-6}[b["time_unit"]]
        results[(name, threads)] = (b["real_time"] * scale, b["cpu_time"] * scale)
    return results


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bench", help="path of the built bench_vit, to print its times beside PyTorch's")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    torch_results = pytorch_times(args.repeats)
    cpp_results = cpp_times(args.bench) if args.bench else {}
    print(f"torch {torch.__version__}, {os.cpu_count()} CPUs")
    print(f"{'workload':<18}{'threads':>8}{'PyTorch wall ms':>17}{'(cpu ms)':>10}"
          f"{'remapdp wall ms':>17}{'(cpu ms)':>10}{'speed-up':>10}")
    for (name, threads), (wall, cpu) in torch_results.items():
        line = f"{name:<18}{threads:>8}{wall:>17.1f}{cpu:>10.1f}"
        if (name, threads) in cpp_results:
            c_wall, c_cpu = cpp_results[(name, threads)]
            line += f"{c_wall:>17.1f}{c_cpu:>10.1f}{wall / c_wall:>9.1f}x"
        print(line)


if __name__ == "__main__":
    main()
