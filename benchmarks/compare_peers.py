"""remapdp against its peers, stage by stage, in one run on the same weights, frames and noise: the
published ReMAP-DP code (ICR-Lab/ReMAP-DP) in PyTorch, and the same modules exported to ONNX Runtime;
with the physical bound of each stage measured in the same run.

    REMAPDP_PUBLISHED=/path/to/ReMAP-DP REMAPDP_DINOV2=/path/to/dinov2 /usr/bin/python3 \
        benchmarks/compare_peers.py --build build-perf [--threads 2] [--cache /tmp/remapdp_compare]

REMAPDP_PUBLISHED and REMAPDP_DINOV2 name checkouts of ICR-Lab/ReMAP-DP and facebookresearch/dinov2
(tools/published/published_env.py, which also says what stands in for the packages Debian lacks:
the DDPM scheduler is its diffusers stand-in). Besides the SDK's own Python packages this needs
Debian's python3-torchvision, python3-termcolor, python3-pandas and python3-numba; the ONNX Runtime
peer needs Node.js and npm (benchmarks/onnxruntime: `npm ci --ignore-scripts`, run on first use).

Every PyTorch figure is the published code's. Its training workspace builds the policy at the
published sizes and tools/published/make_published_goldens.py loads `remapdp init-model --seed 7`
weights into it; the workspace's checkpoint, converted by tools/convert_checkpoint.py, is the .rmap
that remapdp runs (written to --cache), so both sides hold the same weights. Frames: the bundled
sample episode's last two, through the published deploy_policy.encode_obs and PolicyWrapper; noise:
recorded draws, replayed through torch.randn on the PyTorch side. The PyTorch stages are timed
inside the published calls: reprojection is encode_obs of one frame; DINOv2, PointMap ViT and
fusion (rgb_proj, pmp_proj, fusion_transformer) are the encoder's modules during one obs_encoder
call on one frame (3 views), best of --repeats; the U-Net step (the fastest of the steps), the
DDPM-100 chunk (conditional_sample) and the predict call are those of predict_action on two frames,
best of 2 calls. Each PyTorch time is the better of torch.set_num_threads(1) and (2); the table
says which. The published policy samples with DDPM only: it has no DDIM-10 time.

ONNX Runtime (benchmarks/onnx_peer.py): the published modules holding the same weights, exported by
torch.onnx.export at opset 17, are run by onnxruntime-node 1.20.1 (CPU, --threads intra-op threads,
graph optimisation 'all'): the 3 views' DINOv2, PointMap ViT and fusion of one frame (one model
each), the whole obs_encoder call on one frame, and one ConditionalUnet1D step, each fed the inputs
the published calls got and checked against PyTorch's outputs before it is timed (best of warm
calls after the first). Its DDPM-100 chunk is 100 steps and its predict call 1 frame's encoder +
100 steps: estimates, not a composed run. Peak resident memory: each ONNX Runtime model's Node.js
process, `remapdp predict` (load and one call, by /usr/bin/time) and this process (the published
training workspace).

remapdp times come from bench_policy (whole Policy calls, Policy::timings()), bench_vit (one
DINOv2 / PointMap ViT / fusion view, one frame), bench_unet (one U-Net step, and the read
bandwidth) and bench_gemm (the FMA and vdpbf16ps peaks), all run here on --threads threads. The
fast mode's weights are bf16-dot on AVX512-BF16 machines and bf16 (widened to float32 in the
kernels) elsewhere; the FMA peak is the best ISA's (AVX-512, else AVX2).
Bounds: FLOPs / the threads' peak for the transformers; for a U-Net step the larger of its weight
bytes / read bandwidth and its convolutions' FLOPs / the threads' peak; reprojection: its input and
output bytes / one thread's read bandwidth. The threads' peak is the FMA loop's rate on 2 threads at
once (BM_FmaPeak_*_Pool) when --threads is 2, else one core's peak x threads; the vdpbf16ps peak is
scaled by the same 2-thread factor.
"""
import argparse
import collections
import contextlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np
import torch

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
sys.path.insert(0, os.path.join(ROOT, "tools", "published"))
import make_published_goldens as published  # noqa: E402  (puts the published checkouts on sys.path)
import deploy_policy as deploy  # noqa: E402  (the published deployment wrapper)
import onnx_peer  # noqa: E402

EPISODE = published.EPISODE
CONVERT = os.path.join(ROOT, "tools", "convert_checkpoint.py")
TORCH_THREADS = (1, 2)  # the settings each PyTorch time is the best of
# The fast mode's weights, by what the machine runs: (name, bench_unet / bench_vit format index).
BF16_DOT = ("bf16-dot", 2)  # bf16 weights and activations, vdpbf16ps
BF16 = ("bf16", 1)  # bf16 weights widened to float32, float32 activations
ORT_WARM_CALLS = {"dino": 5, "pointmap": 10, "fusion": 10, "encode": 5, "unet_step": 30}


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


def prepare_model(cfg, views, cli, cache):
    """(the published policy holding the seeded weights, the path of its checkpoint as .rmap, the
    model config)."""
    with tempfile.TemporaryDirectory(dir=cache) as tmp:  # its checkpoints take GBs
        policy, rmap = published.seeded_policy(cfg, views, cli, CONVERT, cache, tmp)
        out = os.path.join(cache, "published_seed7.rmap")
        shutil.move(rmap, out)
    with open(os.path.join(cache, "model_config.json")) as f:
        return policy, out, json.load(f)["model"]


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


class CapturedObs:
    """Stands in for the policy in PolicyWrapper, to keep the obs dict that it is handed."""

    def predict_action(self, obs):
        self.obs = obs
        return {"action": torch.zeros(1, 1)}


def wrapper_obs(cfg, views):
    """The obs dict the published PolicyWrapper hands predict_action for views (oldest first)."""
    captured = CapturedObs()
    wrapper = deploy.PolicyWrapper(captured, cfg, torch.device("cpu"))
    for frame_views in views:
        wrapper.update_obs(frame_views)
    wrapper.get_action()
    return captured.obs


@contextlib.contextmanager
def timed(times, stage, owner, method):
    """While inside, every call of owner.method appends its wall time in ms to times[stage]."""
    original = getattr(owner, method)

    def call(*args, **kwargs):
        start = time.perf_counter()
        result = original(*args, **kwargs)
        times[stage].append(1e3 * (time.perf_counter() - start))
        return result

    setattr(owner, method, call)
    try:
        yield
    finally:
        delattr(owner, method)


def published_stages(policy):
    """(stage, owner, method) of each timed part of the published policy."""
    enc = policy.obs_encoder
    return ([("dino", enc.key_model_map[k], "forward") for k in enc.rgb_keys]
            + [("pointmap", enc.key_model_map[k], "forward") for k in enc.pointmap_keys]
            + [("fusion", m, "forward") for m in (enc.rgb_proj, enc.pmp_proj, enc.fusion_transformer)]
            + [("encode", enc, "forward"), ("unet_step", policy.model, "forward"),
               ("ddpm100", policy, "conditional_sample"), ("predict", policy, "predict_action")])


def stage_times(policy, run):
    """run()'s result, and the ms of every call of each published stage during it."""
    times = collections.defaultdict(list)
    with contextlib.ExitStack() as stack, torch.no_grad():
        for stage in published_stages(policy):
            stack.enter_context(timed(times, *stage))
        return run(), times


def predict(policy, obs, noise):
    with published.recorded_randn(noise):
        return policy.predict_action(obs)["action"][0].numpy()


def newest_frame(policy, obs):
    """What the obs_encoder gets of obs's newest frame: predict_action normalises obs first."""
    with torch.no_grad():
        return {k: v[:, -1] for k, v in policy.normalizer.normalize(obs).items()}


def published_run(policy, observation, obs, noise, repeats):
    """Best ms of each stage at the current thread setting; predict_action's executed chunk."""
    frame = newest_frame(policy, obs)
    best = {"reproject": best_ms(lambda: deploy.encode_obs(observation), repeats)}
    stage_times(policy, lambda: policy.obs_encoder(frame))  # warm-up
    encodes = [stage_times(policy, lambda: policy.obs_encoder(frame))[1] for _ in range(repeats)]
    for stage in ("dino", "pointmap", "fusion", "encode"):
        best[stage] = min(sum(times[stage]) for times in encodes)  # the 3 views of a call together
    calls = [stage_times(policy, lambda: predict(policy, obs, noise)) for _ in range(2)]
    for stage, of_call in (("unet_step", min), ("ddpm100", sum), ("predict", sum)):
        best[stage] = min(of_call(times[stage]) for _, times in calls)
    return best, calls[-1][0]


def published_times(policy, observation, obs, noise, repeats):
    """Per stage, (best ms, the torch thread setting that gave it); predict_action's executed chunk."""
    runs = {}
    for threads in TORCH_THREADS:
        torch.set_num_threads(threads)
        runs[threads], actions = published_run(policy, observation, obs, noise, repeats)
    best = {stage: min((run[stage], threads) for threads, run in runs.items()) for stage in runs[TORCH_THREADS[0]]}
    return best, actions


def peak_rss_mb():
    """This process's peak resident set."""
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) for line in f if line.startswith("VmHWM")) * 1024 / 1e6


def cli_actions(cli, model, source, noise_path, cache, threads, weights, sampler):
    """remapdp predict's executed chunk, its load time in ms and its memory: peak RSS in MB (by
    /usr/bin/time: a child's getrusage would count this process's memory) and the MB of packed
    weights it reports; source: the frames' option and path (--episode FILE or --views DIR)."""
    out = os.path.join(cache, f"action_{weights}_{sampler}_{source[0][2:]}.npy")
    rss_path = os.path.join(cache, "rss_kb")
    args = ["/usr/bin/time", "-f", "%M", "-o", rss_path, cli, "predict", "--model", model, *source, "--noise", noise_path, "--out", out,
            "--threads", str(threads), "--weights", weights]
    args += ["--sampler", "ddim", "--steps", "10"] if sampler == "ddim10" else ["--sampler", "ddpm"]
    log = subprocess.run(args, check=True, capture_output=True, text=True).stdout
    load_ms = float(log.split("load")[1].split("ms")[0])
    weight_mb = float(log.split("peak resident, ")[1].split("MB")[0])
    with open(rss_path) as f:
        return np.load(out), load_ms, (int(f.read().split()[-1]) * 1024 / 1e6, weight_mb)


def save_views(cache, views):
    """views (oldest first) as `remapdp predict --views DIR` reads them; returns DIR."""
    for f, frame_views in enumerate(views):
        for key, value in frame_views.items():
            published.save(cache, f"views/{f}/{key}.npy", value)
    return os.path.join(cache, "views")


def cpu_model():
    with open("/proc/cpuinfo") as f:
        return next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--build", required=True, help="CMake build folder with the benchmarks and the remapdp CLI")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--cache", default="/tmp/remapdp_compare", help="where the converted model is kept")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    os.makedirs(args.cache, exist_ok=True)
    n = args.threads
    bench = lambda name: os.path.join(args.build, "benchmarks", name)  # noqa: E731
    cli = os.path.join(args.build, "tools", "remapdp")

    cfg = published.compose_cfg("published")
    frames = published.read_episode()
    views = [published.published_views(deploy, frame, cfg.task.shape_meta.obs.xy_plane.shape[0]) for frame in frames]
    policy, model_path, model = prepare_model(cfg, views, cli, args.cache)
    rig = model["rig"]
    noise = np.random.default_rng(published.SEED).standard_normal((100, policy.horizon, policy.action_dim))
    noise = noise.astype(np.float32)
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
    history = views[-policy.n_obs_steps:]  # what remapdp predict observes of the episode by default
    obs = wrapper_obs(cfg, history)
    torch_t, torch_action = published_times(policy, published.robotwin_observation(*frames[-1]), obs, noise,
                                            args.repeats)
    torch_rss = peak_rss_mb()
    ort = onnx_peer.onnxruntime_times(policy, newest_frame(policy, obs), lambda: predict(policy, obs, noise),
                                      os.path.join(args.cache, "onnx"), n, ORT_WARM_CALLS)
    step_flops = conv_flops(policy.model, torch.zeros(1, policy.horizon, policy.action_dim), 50, None,
                            torch.zeros(1, policy.obs_feature_dim * policy.n_obs_steps))
    episode = ["--episode", EPISODE]
    f32_ddpm, load_f32, rss_f32 = cli_actions(cli, model_path, episode, noise_path, args.cache, n, "f32", "ddpm100")
    from_views, _, _ = cli_actions(cli, model_path, ["--views", save_views(args.cache, history)], noise_path,
                                   args.cache, n, "f32", "ddpm100")
    fast_actions, load_fast, rss_fast = cli_actions(cli, model_path, episode, noise_path, args.cache, n, fast,
                                                    "ddim10")
    f32_ddim, _, _ = cli_actions(cli, model_path, episode, noise_path, args.cache, n, "f32", "ddim10")
    load_after = os.getloadavg()

    gflops = peak * n * scaling
    step = {fmt: unet[f"BM_UnetStep/format:{i}/threads:{n}"] for fmt, i in (("f32", 0), (fast, fast_index))}
    bandwidth = step["f32"]["read_GB_per_s"]
    bandwidth_1 = bandwidth / n  # one thread's share (GB/s)
    image_bytes = sum(c["rgb"].nbytes + c["depth"].nbytes for c in frames[-1][0])
    view_bytes = len(rig["views"]) * rig["image_size"][0] * rig["image_size"][1] * (3 + 12)
    dino_f, pmp_f = 3 * vit_flops(model["dino"]), 3 * vit_flops(model["pointmap_vit"])
    fus_f = 3 * fusion_flops(model["fusion"], model["dino"]["embed_dim"], model["pointmap_vit"]["embed_dim"])
    dino = 3 * vit[f"BM_DinoV2View/threads:{n}/format:0"]["real_time"]
    pmp = 3 * vit[f"BM_PointMapViTView/threads:{n}/format:0"]["real_time"]
    fusion = 3 * vit[f"BM_FusionView/threads:{n}/format:0"]["real_time"]
    rows = []
    ort_ms = {stage: figures["warm_ms"] for stage, figures in ort.items()}
    ort_ms["ddpm100"] = 100 * ort_ms["unet_step"]
    ort_ms["predict"] = ort_ms["encode"] + ort_ms["ddpm100"]  # 1 frame, as remapdp's call encodes

    def row(stage, ours, torch_stage, bound_ms, how):
        rows.append((stage, ours, *torch_t.get(torch_stage, (None, "")), ort_ms.get(torch_stage), bound_ms, how))

    fma_bound = f"FLOPs / {'AVX-512' if fma_isa == 'Avx512' else 'AVX2'} FMA peak"
    for fmt in ("f32", fast):
        obs_b = pol[f"BM_Observe/{fmt}/threads:{n}"]
        step_b = step[fmt]
        dot = fmt == BF16_DOT[0]
        arithmetic = dot_peak * n * scaling if dot else gflops  # GFLOP/s of the format's multiply-adds
        # A step streams its weights and does their multiply-adds: the slower of the two bounds it.
        limit = max(step_b["limit_ms"], step_flops / arithmetic / 1e6)
        if fmt == "f32":
            row(f"reprojection (1 frame, {len(frames[-1][0])} cameras -> 3 views)", obs_b["reproject_ms"], "reproject",
                (image_bytes + view_bytes) / bandwidth_1 / 1e6, "bytes in+out / 1-thread read BW")
            row("DINOv2, 3 views", dino, "dino", dino_f / gflops / 1e6, fma_bound)
            row("PointMap ViT, 3 views", pmp, "pointmap", pmp_f / gflops / 1e6, fma_bound)
            row("fusion, 3 views", fusion, "fusion", fus_f / gflops / 1e6, fma_bound)
        encode_bound = (dino_f + pmp_f + fus_f) / arithmetic / 1e6
        row(f"encode 1 frame [{fmt}]", obs_b["encode_ms"], "encode", encode_bound,
            "FLOPs / vdpbf16ps peak" if dot else fma_bound)
        row(f"U-Net step [{fmt}]", step_b["best_ms"], "unet_step", limit,
            "max(weight bytes / read BW, conv FLOPs / peak)")
        row(f"DDPM-100 chunk [{fmt}]", pol[f"BM_Predict/{fmt}/threads:{n}/ddpm100"]["sample_ms"], "ddpm100",
            100 * limit, "100 x step bound")
        row(f"DDIM-10 chunk [{fmt}]", pol[f"BM_Predict/{fmt}/threads:{n}/ddim10"]["sample_ms"], None,
            10 * limit, "10 x step bound")
        for sampler, steps in (("ddpm100", 100), ("ddim10", 10)):
            call = pol[f"BM_Call/{fmt}/threads:{n}/{sampler}"]
            row(f"predict call, 1 new frame + {sampler} [{fmt}]", call["real_time"],
                "predict" if sampler == "ddpm100" else None, encode_bound + steps * limit,
                "encode + steps x step bound (PyTorch: predict_action, encodes both frames, no reprojection)")
        row(f"Policy construction [{fmt}]", pol[f"BM_PolicyLoad/{fmt}/threads:{n}"]["real_time"], None, None,
            f"remapdp predict's own load: {load_f32 if fmt == 'f32' else load_fast:.0f} ms")

    print(f"{cpu_model()}, {os.cpu_count()} CPUs; torch {torch.__version__}: the published code, best of "
          f"{' and '.join(map(str, TORCH_THREADS))} threads; remapdp {n} threads; load average "
          f"{load_before[0]:.1f} before, {load_after[0]:.1f} after; {fma_isa} FMA peak {peak:.0f}"
          f"{'' if dot_peak is None else f', vdpbf16ps peak {dot_peak:.0f}'} GFLOP/s per core, "
          f"{n} threads together {scaling * n:.2f}x one core; "
          f"read bandwidth {bandwidth:.1f} GB/s ({n} threads); onnxruntime-node 1.20.1, {n} intra-op threads")
    print("| stage | remapdp ms | PyTorch ms | PyTorch threads | PyTorch / remapdp | ONNX Runtime ms | ONNX Runtime / "
          "remapdp | bound ms | remapdp / bound | bound |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    fmt_ms = lambda v: "" if v is None else f"{v:.1f}" if v >= 1 else f"{v:.3f}"  # noqa: E731
    ratio = lambda peer, ours: "" if peer is None else f"{peer / ours:.1f}x"  # noqa: E731
    for stage, ours, torch_ms, threads, peer_ms, bound, how in rows:
        over = "" if bound is None else f"{ours / bound:.2f}"
        print(f"| {stage} | {fmt_ms(ours)} | {fmt_ms(torch_ms)} | {threads} | {ratio(torch_ms, ours)} | "
              f"{fmt_ms(peer_ms)} | {ratio(peer_ms, ours)} | {fmt_ms(bound)} | {over} | {how} |")
    print("The published policy samples with DDPM only (DDPMScheduler, 100 steps): it has no DDIM-10 time. "
          "ONNX Runtime's DDPM-100 chunk is 100 x its step, its predict call its 1-frame encoder + that.")
    print("| engine, process | load ms | first call ms | peak RSS MB | / packed weights |")
    print("| --- | --- | --- | --- | --- |")
    for stage in ("encode", "unet_step"):
        figures = ort[stage]
        print(f"| ONNX Runtime, {stage} model alone | {figures['load_ms']:.0f} | {figures['cold_ms']:.1f} | "
              f"{figures['max_rss_mb']:.0f} | |")
    for name, load_ms, (rss_mb, weight_mb) in (("f32 DDPM-100", load_f32, rss_f32),
                                               (f"{fast} DDIM-10", load_fast, rss_fast)):
        print(f"| remapdp predict, {name} (load + 1 call; {weight_mb:.0f} MB of packed weights) | {load_ms:.0f} | | "
              f"{rss_mb:.0f} | {rss_mb / weight_mb:.2f}x |")
    print(f"| PyTorch: this script's process after the published timings (training workspace: model and EMA "
          f"model) | | | {torch_rss:.0f} | |")
    gap = lambda a, b: np.abs(a - b).max()  # noqa: E731
    print(f"actions (executed chunk, frames {len(frames) - 2},{len(frames) - 1}, same noise): max |remapdp f32 "
          f"DDPM-100 - published predict_action| = {gap(f32_ddpm, torch_action):.2e} from the camera frames (the "
          f"views differ where voxels tie in depth), {gap(from_views, torch_action):.2e} from the published views; "
          f"max |fast ({fast}, DDIM-10) - f32 DDPM-100| = {gap(fast_actions, f32_ddpm):.3f} (of max |action| "
          f"{np.abs(f32_ddpm).max():.3f}); of which {fast} alone: max |{fast} DDIM-10 - f32 DDIM-10| = "
          f"{gap(fast_actions, f32_ddim):.2e}")

if __name__ == "__main__":
    main()
