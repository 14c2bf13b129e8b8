#!/usr/bin/python3
"""What the fast modes cost a trained policy in closed loop: success rate and action error of each
mode against the published mode (f32 weights, the trained DDPM-100), on the same seeded episodes.

    /usr/bin/python3 benchmarks/fast_mode_quality.py --build build [--model M] [--episodes 50]
        [--heldout 5] [--jobs 2] [--work DIR]

Each mode runs `remapdp eval --json` on --episodes episodes from eval's first seed (1000000), one
thread per run, --jobs runs at a time. The action error is `remapdp replay`'s MSE to the expert's
actions on --heldout expert episodes recorded from the same first seed (`remapdp record-dataset`),
which training never saw: the published mode's MSE is the policy's own error, and a fast mode's
difference from it is what the mode costs. The model defaults to the bundled trained policy.
Prints a markdown table with the CPU it ran on; success does not depend on the machine's speed,
the latency column does.
"""
import argparse
import concurrent.futures
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE = os.path.normpath(os.path.join(HERE, ".."))
FIRST_SEED = 1000000
# name, weights, sampler arguments: the published mode first.
MODES = [
    ("f32 DDPM-100 (published)", "f32", []),
    ("bf16 DDPM-100", "bf16", []),
    ("f32 DDIM-10", "f32", ["--sampler", "ddim", "--steps", "10"]),
    ("bf16 DDIM-10", "bf16", ["--sampler", "ddim", "--steps", "10"]),
    ("bf16-dot DDIM-10", "bf16-dot", ["--sampler", "ddim", "--steps", "10"]),
    ("f32 DDIM-5", "f32", ["--sampler", "ddim", "--steps", "5"]),
    ("bf16 DDIM-5", "bf16", ["--sampler", "ddim", "--steps", "5"]),
]


def cpu_name():
    with open("/proc/cpuinfo") as f:
        info = f.read()
    name = next((l.split(":", 1)[1].strip() for l in info.splitlines() if l.startswith("model name")), "?")
    flags = next((l for l in info.splitlines() if l.startswith("flags")), "")
    isa = "AVX512-BF16" if "avx512_bf16" in flags else "AVX-512" if "avx512f" in flags else "AVX2"
    return f"{name} ({isa}), {os.cpu_count()} cores"


def supports_bf16_dot():
    with open("/proc/cpuinfo") as f:
        return "avx512_bf16" in f.read()


def cli_json(cli, *args):
    out = subprocess.run([cli, *args, "--json"], check=True, stdout=subprocess.PIPE, text=True).stdout
    return json.loads(out)


def run_mode(cli, model, episodes, heldout, work, mode):
    name, weights, sampler = mode
    policy = ["--model", model, "--weights", weights, "--threads", "1", *sampler]
    report = cli_json(cli, "eval", "--episodes", str(episodes), *policy)
    dataset = os.path.join(work, f"heldout_{heldout}.zarr")
    actions = os.path.join(work, "replay_" + "".join(c if c.isalnum() else "_" for c in name) + ".npy")
    mses = [cli_json(cli, "replay", "--dataset", dataset, "--episode-index", str(e), "--out", actions, *policy)["mse"]
            for e in range(heldout)]
    return name, report, sum(mses) / len(mses)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--build", required=True, help="the build folder (build/tools/remapdp)")
    parser.add_argument("--model", default=os.path.join(SOURCE, "examples", "data", "sim", "tabletop_policy.rmap"))
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--heldout", type=int, default=5)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--work", default="/tmp/remapdp_fast_mode_quality")
    args = parser.parse_args()
    cli = os.path.join(args.build, "tools", "remapdp")
    os.makedirs(args.work, exist_ok=True)
    dataset = os.path.join(args.work, f"heldout_{args.heldout}.zarr")
    if not os.path.isdir(dataset):
        subprocess.run([cli, "record-dataset", "--episodes", str(args.heldout), "--seed", str(FIRST_SEED),
                        "--out", dataset], check=True, stderr=subprocess.DEVNULL)
    modes = [m for m in MODES if m[1] != "bf16-dot" or supports_bf16_dot()]
    with concurrent.futures.ThreadPoolExecutor(args.jobs) as pool:
        results = list(pool.map(lambda m: run_mode(cli, args.model, args.episodes, args.heldout, args.work, m), modes))
    published_rate = results[0][1]["success_rate"]
    published_mse = results[0][2]
    print(f"{cpu_name()}; {args.episodes} episodes from seed {FIRST_SEED}, action MSE on {args.heldout} "
          f"held-out expert episodes\n")
    print("| mode | success | 95% interval | vs published | action MSE | vs published | inference (1 thread) |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for name, r, mse in results:
        low, high = r["interval95"]
        print(f"| {name} | {r['successes']}/{r['episodes']} ({100 * r['success_rate']:.0f}%) | "
              f"{100 * low:.0f}-{100 * high:.0f}% | {100 * (r['success_rate'] - published_rate):+.0f} points | "
              f"{mse:.4f} | {mse - published_mse:+.4f} | {r['latency']['inference']['mean_ms']:.0f} ms |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
