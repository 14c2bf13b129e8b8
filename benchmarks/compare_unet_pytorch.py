"""PyTorch side of the U-Net benchmark: one denoising step of the reference ConditionalUnet1D at the
published size (batch 1, horizon 16), with 1 and 2 threads; optionally runs bench_unet and prints
both side by side, with the weight-streaming limit bench_unet measured.

    /usr/bin/python3 benchmarks/compare_unet_pytorch.py [--bench build/benchmarks/bench_unet]

PyTorch times are the best of --repeats steps, wall clock and this process's CPU time (the machine
may be shared); bench_unet's are its best_ms counters (the fastest step of its run).
"""
import argparse
import json
import os
import subprocess
import sys
import time

import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tools", "reference"))
from remapdp_reference.unet import ConditionalUnet1D  # noqa: E402

PUBLISHED = dict(input_dim=14, global_cond_dim=1592, diffusion_step_embed_dim=128, down_dims=(512, 1024, 2048),
                 kernel_size=5, n_groups=8, cond_predict_scale=True)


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
    torch.manual_seed(0)
    model = ConditionalUnet1D(**PUBLISHED).eval()
    x, cond = torch.randn(1, 16, 14), torch.randn(1, 1592)
    results = {}
    with torch.no_grad():
        for threads in (1, 2):
            torch.set_num_threads(threads)
            results[threads] = best_time(lambda: model(x, 50, cond), repeats)
    return results


def cpp_times(bench):
    out = subprocess.run([bench, "--benchmark_format=json", "--benchmark_filter=BM_UnetStep"], check=True,
                         capture_output=True, text=True).stdout
    results = {}
    for b in json.loads(out)["benchmarks"]:
        fmt = int(b["name"].split("format:")[1].split("/")[0])
        threads = int(b["name"].split("threads:")[1].split("/")[0])
        results[(fmt, threads)] = (b["best_ms"], b["limit_ms"], b["read_GB_per_s"])
    return results


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bench", help="path of the built bench_unet, to print its times beside PyTorch's")
    parser.add_argument("--repeats", type=int, default=10)
    args = parser.parse_args()
    torch_results = pytorch_times(args.repeats)
    cpp_results = cpp_times(args.bench) if args.bench else {}
    print(f"torch {torch.__version__}, {os.cpu_count()} CPUs; one U-Net step, published size")
    print(f"{'threads':>7}{'PyTorch wall ms':>17}{'(cpu ms)':>10}{'remapdp f32 ms':>16}{'bf16 ms':>9}"
          f"{'f32 limit ms':>14}{'bf16 limit ms':>15}{'speed-up f32':>14}")
    for threads, (wall, cpu) in torch_results.items():
        line = f"{threads:>7}{wall:>17.1f}{cpu:>10.1f}"
        if (0, threads) in cpp_results:
            f32, f32_limit, _ = cpp_results[(0, threads)]
            bf16, bf16_limit, _ = cpp_results[(1, threads)]
            line += f"{f32:>16.1f}{bf16:>9.1f}{f32_limit:>14.1f}{bf16_limit:>15.1f}{wall / f32:>13.1f}x"
        print(line)


if __name__ == "__main__":
    main()
