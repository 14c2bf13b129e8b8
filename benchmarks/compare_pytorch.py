"""remapdp against the PyTorch reference, stage by stage, in one run on the same weights, frames,
noise and thread count, with the physical bound of each stage measured in the same run.

    /usr/bin/python3 benchmarks/compare_pytorch.py --build build-perf [--threads 2] [--cache /tmp/remapdp_compare]

The published-size reference policy (checkpoint.random_policy, seed 7) is saved as a state dict and
converted with tools/convert_checkpoint.py (cached under --cache), so both sides hold the same
weights. Frames: the bundled sample episode and its rig. remapdp times come from bench_policy
(whole Policy calls, Policy::timings()), bench_vit (one DINOv2 / PointMap ViT / fusion view, one
frame), bench_unet (one U-Net step, and the read bandwidth) and bench_gemm (the FMA and vdpbf16ps
peaks), all run here. The fast mode's weights are bf16-dot on AVX512-BF16 machines and bf16 (widened
to float32 in the kernels) elsewhere; the FMA peak is the best ISA's (AVX-512, else AVX2).
Bounds: FLOPs / the threads' peak for the transformers; for a U-Net step the larger of its weight
bytes / read bandwidth and its convolutions' FLOPs / the threads' peak; reprojection: its input and
output bytes / one thread's read bandwidth. The threads' peak is the FMA loop's rate on 2 threads at
once (BM_FmaPeak_*_Pool) when --threads is 2, else one core's peak x threads; the vdpbf16ps peak is
scaled by the same 2-thread factor.
PyTorch times are the best of --repeats (the whole predict_action: best of 2).
"""
import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np
import torch
from omegaconf import OmegaConf

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
sys.path.insert(0, os.path.join(ROOT, "tools", "reference"))
from remapdp_reference import geometry  # noqa: E402
from remapdp_reference.checkpoint import model_config, published_state_dict, random_policy, workspace_cfg  # noqa: E402
from remapdp_reference.episode import load_episode, obs_dict  # noqa: E402
from remapdp_reference.scheduler import DDIMScheduler, make_scheduler, sample  # noqa: E402

EPISODE = os.path.join(ROOT, "examples", "data", "sample_episode", "episode.json")
# The fast mode's weights, by what the machine runs: (name, bench_unet / bench_vit format index).
BF16_DOT = ("bf16-dot", 2)  # bf16 weights and activations, vdpbf16ps
BF16 = ("bf16", 1)  # bf16 weights widened to float32, float32 activations


def layer_flops(t, d, ff):
    """One transformer layer over t tokens, d wide, ff hidden (as bench_vit counts)."""
    return 2.0 * t * d * (3 * d + d + 2 * ff) + 4.0 * t * t * d


def vit_flops(cfg, patches=256):
    width, hidden = cfg["embed_dim"], cfg.get("mlp_dim", cfg.get("ff_dim"))
    return 2.0 * patches * 3 * cfg["patch_size"] ** 2 * width + cfg["depth"] * layer_flops(patches + 1, width, hidden)


def fusion_flops(cfg, dino_width, pmp_width, patches=256):
    d = cfg["d_model"]
    return 2.0 * patches * d * (dino_width + pmp_width) + cfg["depth"] * layer_flops(2 * patches, d, cfg["ff_dim"])


def best_ms(fn, repeats):
    fn()  # warm-up
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best * 1e3


def run_json(program, *args, env=None):
    out = subprocess.run([program, "--benchmark_format=json", *args], check=True, capture_output=True, text=True,
                         env=env).stdout
    return Results(json.loads(out)["benchmarks"])


class Results:
    """Google Benchmark results looked up by name without the suffixes it appends (/real_time ...)."""

    def __init__(self, benchmarks):
        self.benchmarks = benchmarks

    def __getitem__(self, name):
        for b in self.benchmarks:
            if (b["name"] == name or b["name"].startswith(name + "/")) and not b.get("error_occurred"):
                return b
        raise KeyError(f"no benchmark {name} in {[b['name'] for b in self.benchmarks]}")

    def __contains__(self, name):
        try:
            self[name]
            return True
        except KeyError:
            return False


def prepare_model(cache, rig):
    """(the reference policy, the path of the same weights as .rmap)."""
    policy = random_policy(model_config("published"), seed=7)
    out = os.path.join(cache, "published_seed7.rmap")
    if not os.path.exists(out):
        state, cfg, rig_path = (os.path.join(cache, name) for name in ("state.pt", "cfg.yaml", "rig.json"))
        torch.save(published_state_dict(policy, seed=7), state)
        OmegaConf.save(workspace_cfg(policy.model_cfg, published_sizes=True), cfg)
        with open(rig_path, "w") as f:
            json.dump(rig, f)
        subprocess.run([sys.executable, os.path.join(ROOT, "tools", "convert_checkpoint.py"), state, out,
                        "--rig", rig_path, "--config", cfg], check=True, capture_output=True)
        os.remove(state)
    return policy, out


def conv_flops(model, *inputs):
    """FLOPs of the convolutions in one call of model: 2 per weight per output position (a
    transposed convolution's weights meet every input position)."""
    flops = []

    def count(module, args, output):
        positions = args[0].shape[-1] if isinstance(module, torch.nn.ConvTranspose1d) else output.shape[-1]
        flops.append(2.0 * module.weight.numel() * positions)

    convs = [m for m in model.modules() if isinstance(m, (torch.nn.Conv1d, torch.nn.ConvTranspose1d))]
    hooks = [m.register_forward_hook(count) for m in convs]
    with torch.no_grad():
        model(*inputs)
    for hook in hooks:
        hook.remove()
    return sum(flops)


def pytorch_times(policy, frames, rig, noise, repeats):
    """Best-of times in ms of each stage of the reference, one frame (3 views) where per frame, the
    reference's actions, and the FLOPs of one U-Net step's convolutions."""
    cameras = frames[-1][0]
    views = [geometry.observation(c, rig) for c, _ in frames[-2:]]
    obs = obs_dict(policy, [(v, s) for v, (_, s) in zip(views, frames[-2:])])
    enc = policy.obs_encoder
    flat = {k: policy.normalizer.normalize(k, torch.as_tensor(obs[k][:, -1])) for k in policy.obs_keys()}
    rgb_tokens = {k: enc.key_model_map[k](flat[k]) for k in enc.rgb_keys}
    pmp_tokens = {k: enc.key_model_map[k](flat[k]) for k in enc.pointmap_keys}
    cond = policy.global_cond(obs)
    shape = (1, policy.horizon, policy.action_dim)
    x = torch.as_tensor(noise[0]).reshape(shape)
    ddim = DDIMScheduler(num_train_timesteps=100, beta_schedule="squaredcos_cap_v2", clip_sample=True,
                         prediction_type="epsilon")
    ddim.set_timesteps(10)

    def chunk(scheduler):
        return sample(scheduler, lambda y, t: policy.model(y, t, cond), (torch.as_tensor(n) for n in noise), shape)

    t = {}
    with torch.no_grad():
        t["reproject"] = best_ms(lambda: geometry.observation(cameras, rig), repeats)
        t["dino"] = best_ms(lambda: [enc.key_model_map[k](flat[k]) for k in enc.rgb_keys], repeats)
        t["pointmap"] = best_ms(lambda: [enc.key_model_map[k](flat[k]) for k in enc.pointmap_keys], repeats)
        t["fusion"] = best_ms(lambda: [enc.fuse(rgb_tokens[r], pmp_tokens[p])
                                       for r, p in zip(enc.rgb_keys, enc.pointmap_keys)], repeats)
        t["encode"] = best_ms(lambda: enc(flat), repeats)
        t["unet_step"] = best_ms(lambda: policy.model(x, 50, cond), repeats)
        t["ddim10"] = best_ms(lambda: chunk(ddim), repeats)
        t["ddpm100"] = best_ms(lambda: chunk(make_scheduler(policy.model_cfg)), 1)
        t["predict"] = best_ms(lambda: policy.predict_action(obs, noise=noise), 1)
    return t, policy.predict_action(obs, noise=noise)["action"][0].numpy(), conv_flops(policy.model, x, 50, cond)


def cli_actions(cli, model, episode, noise_path, cache, threads, weights, sampler):
    out = os.path.join(cache, f"action_{weights}_{sampler}.npy")
    args = [cli, "predict", "--model", model, "--episode", episode, "--noise", noise_path, "--out", out,
            "--threads", str(threads), "--weights", weights]
    args += ["--sampler", "ddim", "--steps", "10"] if sampler == "ddim10" else ["--sampler", "ddpm"]
    log = subprocess.run(args, check=True, capture_output=True, text=True).stdout
    load_ms = float(log.split("load")[1].split("ms")[0])
    return np.load(out), load_ms


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--build", required=True, help="CMake build folder with the benchmarks and the remapdp CLI")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--cache", default="/tmp/remapdp_compare", help="where the converted model is kept")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    os.makedirs(args.cache, exist_ok=True)
    torch.set_num_threads(args.threads)
    n = args.threads
    bench = lambda name: os.path.join(args.build, "benchmarks", name)  # noqa: E731

    with open(EPISODE) as f:
        rig = json.load(f)["rig"]
    frames = load_episode(EPISODE)
    policy, model_path = prepare_model(args.cache, rig)
    noise = np.random.default_rng(11).standard_normal((100, policy.horizon, policy.action_dim)).astype(np.float32)
    noise_path = os.path.join(args.cache, "noise.npy")
    np.save(noise_path, noise)
    load_before = os.getloadavg()

    peaks = run_json(bench("bench_gemm"),
                     f"--benchmark_filter=BM_(FmaPeak_Avx512|FmaPeak_Avx2|Bf16DotPeak|FmaPeak_Avx512_Pool/threads:{n}|"
                     f"FmaPeak_Avx2_Pool/threads:{n})/")
    fma_isa = "Avx512" if "BM_FmaPeak_Avx512" in peaks else "Avx2"
    peak = peaks[f"BM_FmaPeak_{fma_isa}"]["GFLOP/s"]
    dot_peak = peaks["BM_Bf16DotPeak"]["GFLOP/s"] if "BM_Bf16DotPeak" in peaks else None
    # What n threads together get over n times one core (below 1 where the vCPUs share FMA units).
    pool = f"BM_FmaPeak_{fma_isa}_Pool/threads:{n}"
    scaling = min(1.0, peaks[pool]["GFLOP/s"] / (peak * n)) if n > 1 and pool in peaks else 1.0
    fast, fast_index = BF16_DOT if dot_peak is not None else BF16
    unet = run_json(bench("bench_unet"), f"--benchmark_filter=BM_UnetStep/format:[0{fast_index}]/threads:{n}/")
    vit = run_json(bench("bench_vit"), f"--benchmark_filter=(BM_DinoV2View/threads:{n}/format:0|"
                                       f"BM_PointMapViTView/threads:{n}/format:0|BM_FusionView/threads:{n}/format:0)/")
    env = dict(os.environ, REMAPDP_POLICY_MODEL=model_path, REMAPDP_POLICY_EPISODE=EPISODE)
    pol = run_json(bench("bench_policy"),
                   f"--benchmark_filter=^BM_(PolicyLoad|Observe|Predict|Call)/(f32|{fast})/threads:{n}/", env=env)
    torch_t, torch_action, step_flops = pytorch_times(policy, frames, rig, noise, args.repeats)
    cli = os.path.join(args.build, "tools", "remapdp")
    published, load_f32 = cli_actions(cli, model_path, EPISODE, noise_path, args.cache, n, "f32", "ddpm100")
    fast_actions, load_fast = cli_actions(cli, model_path, EPISODE, noise_path, args.cache, n, fast, "ddim10")
    f32_ddim, _ = cli_actions(cli, model_path, EPISODE, noise_path, args.cache, n, "f32", "ddim10")
    load_after = os.getloadavg()

    cfg = policy.model_cfg
    gflops = peak * n * scaling
    step = {fmt: unet[f"BM_UnetStep/format:{i}/threads:{n}"] for fmt, i in (("f32", 0), (fast, fast_index))}
    bandwidth = step["f32"]["read_GB_per_s"]
    bandwidth_1 = bandwidth / n  # one thread's share (GB/s)
    image_bytes = sum(c["rgb"].nbytes + c["depth"].nbytes for c in frames[-1][0])
    view_bytes = len(rig["views"]) * rig["image_size"][0] * rig["image_size"][1] * (3 + 12)
    dino_f, pmp_f = 3 * vit_flops(cfg["dino"]), 3 * vit_flops(cfg["pointmap_vit"])
    fus_f = 3 * fusion_flops(cfg["fusion"], cfg["dino"]["embed_dim"], cfg["pointmap_vit"]["embed_dim"])
    dino = 3 * vit[f"BM_DinoV2View/threads:{n}/format:0"]["real_time"]
    pmp = 3 * vit[f"BM_PointMapViTView/threads:{n}/format:0"]["real_time"]
    fusion = 3 * vit[f"BM_FusionView/threads:{n}/format:0"]["real_time"]
    rows = []

    def row(stage, ours, torch_ms, bound_ms, how):
        rows.append((stage, ours, torch_ms, bound_ms, how))

    fma_bound = f"FLOPs / {'AVX-512' if fma_isa == 'Avx512' else 'AVX2'} FMA peak"
    for fmt in ("f32", fast):
        obs_b = pol[f"BM_Observe/{fmt}/threads:{n}"]
        step_b = step[fmt]
        dot = fmt == BF16_DOT[0]
        arithmetic = dot_peak * n * scaling if dot else gflops  # GFLOP/s of the format's multiply-adds
        # A step streams its weights and does their multiply-adds: the slower of the two bounds it.
        limit = max(step_b["limit_ms"], step_flops / arithmetic / 1e6)
        if fmt == "f32":
            row("reprojection (1 frame, 3 views)", obs_b["reproject_ms"], torch_t["reproject"],
                (image_bytes + view_bytes) / bandwidth_1 / 1e6, "bytes in+out / 1-thread read BW")
            row("DINOv2, 3 views", dino, torch_t["dino"], dino_f / gflops / 1e6, fma_bound)
            row("PointMap ViT, 3 views", pmp, torch_t["pointmap"], pmp_f / gflops / 1e6, fma_bound)
            row("fusion, 3 views", fusion, torch_t["fusion"], fus_f / gflops / 1e6, fma_bound)
        encode_bound = (dino_f + pmp_f + fus_f) / arithmetic / 1e6
        row(f"encode 1 frame [{fmt}]", obs_b["encode_ms"], torch_t["encode"], encode_bound,
            "FLOPs / vdpbf16ps peak" if dot else fma_bound)
        row(f"U-Net step [{fmt}]", step_b["best_ms"], torch_t["unet_step"], limit,
            "max(weight bytes / read BW, conv FLOPs / peak)")
        row(f"DDPM-100 chunk [{fmt}]", pol[f"BM_Predict/{fmt}/threads:{n}/ddpm100"]["sample_ms"], torch_t["ddpm100"],
            100 * limit, "100 x step bound")
        row(f"DDIM-10 chunk [{fmt}]", pol[f"BM_Predict/{fmt}/threads:{n}/ddim10"]["sample_ms"], torch_t["ddim10"],
            10 * limit, "10 x step bound")
        for sampler, steps in (("ddpm100", 100), ("ddim10", 10)):
            call = pol[f"BM_Call/{fmt}/threads:{n}/{sampler}"]
            row(f"predict call, 1 new frame + {sampler} [{fmt}]", call["real_time"],
                torch_t["predict"] if sampler == "ddpm100" else None, encode_bound + steps * limit,
                "encode + steps x step bound (PyTorch: predict_action, 2 frames)")
        row(f"Policy construction [{fmt}]", pol[f"BM_PolicyLoad/{fmt}/threads:{n}"]["real_time"], None, None,
            f"remapdp predict's own load: {load_f32 if fmt == 'f32' else load_fast:.0f} ms")

    print(f"torch {torch.__version__}, {n} threads, {os.cpu_count()} CPUs; load average "
          f"{load_before[0]:.1f} before, {load_after[0]:.1f} after; {fma_isa} FMA peak {peak:.0f}"
          f"{'' if dot_peak is None else f', vdpbf16ps peak {dot_peak:.0f}'} GFLOP/s per core, "
          f"{n} threads together {scaling * n:.2f}x one core; "
          f"read bandwidth {bandwidth:.1f} GB/s ({n} threads)")
    print("| stage | remapdp ms | PyTorch ms | PyTorch / remapdp | bound ms | remapdp / bound | bound |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    fmt_ms = lambda v: "" if v is None else f"{v:.1f}" if v >= 1 else f"{v:.3f}"  # noqa: E731
    for stage, ours, torch_ms, bound, how in rows:
        ratio = "" if torch_ms is None else f"{torch_ms / ours:.1f}x"
        over = "" if bound is None else f"{ours / bound:.2f}"
        print(f"| {stage} | {fmt_ms(ours)} | {fmt_ms(torch_ms)} | {ratio} | {fmt_ms(bound)} | {over} | {how} |")
    scale = np.abs(published).max()
    print(f"actions (executed chunk, same frames {len(frames) - 2},{len(frames) - 1} and noise): "
          f"max |remapdp f32 DDPM-100 - PyTorch predict_action| = {np.abs(published - torch_action).max():.2e}; "
          f"max |fast ({fast}, DDIM-10) - published (f32, DDPM-100)| = {np.abs(fast_actions - published).max():.3f} "
          f"(of max |action| {scale:.3f}); of which {fast} alone: max |{fast} DDIM-10 - f32 DDIM-10| = "
          f"{np.abs(fast_actions - f32_ddim).max():.2e}")


if __name__ == "__main__":
    main()
