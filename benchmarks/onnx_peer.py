"""ONNX Runtime as benchmarks/compare_peers.py's peer: the published policy's modules, exported with
torch.onnx.export (opset 17) holding the policy's weights, run by onnxruntime/run_session.mjs
(onnxruntime-node 1.20.1, CPU, graph optimisation 'all') on the inputs the published calls got."""
import contextlib
import copy
import json
import os
import shutil
import subprocess

import numpy as np
import torch

OPSET = 17
TOLERANCE = 1e-3  # the largest max |ONNX Runtime - PyTorch| accepted, relative to max |PyTorch|
DRIVER = os.path.join(os.path.dirname(os.path.abspath(__file__)), "onnxruntime")


class DinoViews(torch.nn.Module):
    """The encoder's DINOv2 of each view (its return_patches call), one frame."""

    def __init__(self, enc):
        super().__init__()
        self.models = torch.nn.ModuleList(enc.key_model_map[k] for k in enc.rgb_keys)

    def forward(self, *images):
        return tuple(model(image, return_patches=True) for model, image in zip(self.models, images))


class PointMapViews(torch.nn.Module):
    """The encoder's PointMap ViT of each view (its return_spatial call), one frame."""

    def __init__(self, enc):
        super().__init__()
        self.models = torch.nn.ModuleList(enc.key_model_map[k] for k in enc.pointmap_keys)

    def forward(self, *pointmaps):
        return tuple(model(pointmap, return_spatial=True) for model, pointmap in zip(self.models, pointmaps))


class FusionViews(torch.nn.Module):
    """SpatialEncoder.forward's fusion of each view's DINOv2 and PointMap tokens, as it does it:
    projections, modality embeddings, the fusion transformer, the mean over tokens."""

    def __init__(self, enc):
        super().__init__()
        self.enc = enc

    def fuse(self, rgb_tokens, pmp_tokens):
        enc = self.enc
        rgb = enc.rgb_proj(rgb_tokens) + enc.modality_embed[:, 0:1, :]
        pmp = enc.pmp_proj(pmp_tokens) + enc.modality_embed[:, 1:2, :]
        return enc.fusion_transformer(torch.cat([rgb, pmp], dim=1)).mean(dim=1)

    def forward(self, *tokens):
        views = len(tokens) // 2
        return tuple(self.fuse(rgb, pmp) for rgb, pmp in zip(tokens[:views], tokens[views:]))


class Encoder(torch.nn.Module):
    """The whole obs_encoder call on one frame, its dict's tensors passed in the order of keys."""

    def __init__(self, enc, keys):
        super().__init__()
        self.enc, self.keys = enc, keys

    def forward(self, *tensors):
        return self.enc(dict(zip(self.keys, tensors)))


class UnetStep(torch.nn.Module):
    """One ConditionalUnet1D forward as conditional_sample calls it."""

    def __init__(self, unet):
        super().__init__()
        self.unet = unet

    def forward(self, sample, timestep, global_cond):
        return self.unet(sample, timestep, global_cond=global_cond)


@contextlib.contextmanager
def recorded_calls(calls, owner, method="forward"):
    """While inside, the tensors passed to every call of owner.method are appended to calls."""
    original = getattr(owner, method)

    def call(*args, **kwargs):
        calls.append(args + tuple(v for v in kwargs.values() if torch.is_tensor(v)))
        return original(*args, **kwargs)

    setattr(owner, method, call)
    try:
        yield
    finally:
        delattr(owner, method)


def calls_during(run, owners):
    """Per owner, the tensors each call of its forward got during run()."""
    calls = [[] for _ in owners]
    with contextlib.ExitStack() as stack, torch.no_grad():
        for owner, owner_calls in zip(owners, calls):
            stack.enter_context(recorded_calls(owner_calls, owner))
        run()
    return calls


def stages(policy, frame, predict_once):
    """(name, module, input names, inputs) of each exported stage, fed what the published calls got
    on frame (the newest normalised frame) and in predict_once()'s first U-Net step."""
    enc = policy.obs_encoder
    dinos = [enc.key_model_map[k] for k in enc.rgb_keys]
    pmps = [enc.key_model_map[k] for k in enc.pointmap_keys]
    calls = calls_during(lambda: enc(frame), dinos + pmps + [enc.rgb_proj, enc.pmp_proj])
    first_arg = lambda owner_calls: [args[0] for args in owner_calls]  # noqa: E731
    images = [first_arg(c)[0] for c in calls[:len(dinos)]]
    pointmaps = [first_arg(c)[0] for c in calls[len(dinos):-2]]
    rgb_tokens, pmp_tokens = first_arg(calls[-2]), first_arg(calls[-1])
    step = calls_during(predict_once, [policy.model])[0][0]
    keys = sorted(frame)
    views = range(len(dinos))
    return [
        ("dino", DinoViews(enc), [f"image{v}" for v in views], images),
        ("pointmap", PointMapViews(enc), [f"pointmap{v}" for v in views], pointmaps),
        ("fusion", FusionViews(enc), [f"rgb{v}" for v in views] + [f"pmp{v}" for v in views],
         rgb_tokens + pmp_tokens),
        ("encode", Encoder(enc, keys), keys, [frame[k] for k in keys]),
        ("unet_step", UnetStep(policy.model), ["sample", "timestep", "global_cond"], list(step)),
    ]


def exportable(module):
    """A copy of module in train mode with every dropout at zero: how nn.TransformerEncoderLayer
    exports (its eval-mode fast path has no ONNX export in PyTorch 1.13)."""
    module = copy.deepcopy(module).train()
    for m in module.modules():
        if isinstance(m, torch.nn.modules.batchnorm._BatchNorm):
            raise SystemExit(f"{type(m).__name__} would normalise by batch statistics in train mode")
        if isinstance(m, torch.nn.Dropout):
            m.p = 0.0
        if isinstance(m, torch.nn.MultiheadAttention):
            m.dropout = 0.0
    return module


def as_list(outputs):
    return list(outputs) if isinstance(outputs, tuple) else [outputs]


def relative_gap(outputs, reference):
    """max |outputs - reference| over all outputs, relative to max |reference|."""
    gap = max(float(np.abs(o - r).max()) for o, r in zip(outputs, reference))
    return gap / max(float(np.abs(r).max()) for r in reference)


def export(name, module, input_names, inputs, folder):
    """module exported to folder/name.onnx; its eval-mode outputs on inputs, as numpy arrays."""
    with torch.no_grad():
        reference = [o.numpy() for o in as_list(module.eval()(*inputs))]
        train_copy = exportable(module)
        gap = relative_gap([o.numpy() for o in as_list(train_copy(*inputs))], reference)
        if gap > 1e-6:
            raise SystemExit(f"{name}: train mode without dropout is {gap:.1e} (relative) off eval mode")
        path = os.path.join(folder, f"{name}.onnx")
        torch.onnx.export(train_copy, tuple(inputs), path, opset_version=OPSET, input_names=input_names,
                          output_names=[f"out{i}" for i in range(len(reference))],
                          training=torch.onnx.TrainingMode.PRESERVE)
    return path, reference


def install_driver():
    """onnxruntime-node, as package-lock.json pins it (its install script would fetch a GPU build)."""
    if not os.path.isdir(os.path.join(DRIVER, "node_modules", "onnxruntime-node")):
        subprocess.run(["npm", "ci", "--ignore-scripts"], cwd=DRIVER, check=True)


def run_session(model, input_names, inputs, folder, threads, warm_calls):
    """run_session.mjs's figures for model on inputs, and its outputs."""
    in_dir, out_dir = (os.path.join(folder, sub) for sub in ("in", "out"))
    for sub in (in_dir, out_dir):
        shutil.rmtree(sub, ignore_errors=True)
        os.makedirs(sub)
    for name, value in zip(input_names, inputs):
        np.save(os.path.join(in_dir, f"{name}.npy"), value.numpy())
    log = subprocess.run(["node", os.path.join(DRIVER, "run_session.mjs"), model, in_dir, out_dir, str(threads),
                          str(warm_calls)], check=True, capture_output=True, text=True).stdout
    outputs = [np.load(os.path.join(out_dir, f)) for f in sorted(os.listdir(out_dir), key=lambda f: int(f[3:-4]))]
    return json.loads(log.splitlines()[-1]), outputs


def onnxruntime_times(policy, frame, predict_once, folder, threads, warm_calls):
    """Per stage, run_session.mjs's figures (load_ms, cold_ms, warm_ms, max_rss_mb) and gap, the
    relative max |ONNX Runtime - PyTorch| of its outputs; exits where a gap is over TOLERANCE."""
    install_driver()
    os.makedirs(folder, exist_ok=True)
    results = {}
    for name, module, input_names, inputs in stages(policy, frame, predict_once):
        model, reference = export(name, module, input_names, inputs, folder)
        figures, outputs = run_session(model, input_names, inputs, folder, threads, warm_calls[name])
        figures["gap"] = relative_gap(outputs, reference)
        print(f"ONNX Runtime {name}: max |ORT - PyTorch| / max |PyTorch| = {figures['gap']:.1e}; {figures}")
        if figures["gap"] > TOLERANCE:
            raise SystemExit(f"ONNX Runtime's {name} is {figures['gap']:.1e} (relative) off PyTorch's, over "
                             f"{TOLERANCE:.0e}")
        results[name] = figures
        os.remove(model)  # hundreds of MB each
    return results
