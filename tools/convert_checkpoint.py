#!/usr/bin/python3
"""remapdp-convert: a published ReMAP-DP checkpoint -> one .rmap file for the C++ SDK (docs/format.md).

    remapdp-convert CHECKPOINT OUT.rmap [--rig RIG.json] [--dtype f32|bf16] [--weights ema|model]
                    [--config CFG.yaml]

CHECKPOINT is what the published training workspace saves (torch.save + dill of cfg, state_dicts,
pickles; the weights are state_dicts['ema_model'] when cfg.training.use_ema, else ['model']) or a
plain state dict (then --config gives the training cfg, YAML or JSON). The optimizer state, the
pickles, the empty `_dummy_variable`s and the published modules' unused tensors are ignored; every
other tensor is checked against the reference model the cfg describes, and unknown, missing or
mis-shaped tensors are refused by name. Loading a checkpoint unpickles it: convert only checkpoints
you trust.
"""

import argparse
import ast
import contextlib
import copy
import datetime
import json
import math
import operator
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
# The reference package beside this script (source tree) or in <prefix>/share/remapdp/python.
for candidate in (os.path.join(HERE, "reference"), os.path.join(HERE, "..", "share", "remapdp", "python")):
    if os.path.isdir(os.path.join(candidate, "remapdp_reference")):
        sys.path.insert(0, os.path.abspath(candidate))
        break
# torch, dill, omegaconf and the reference are imported where used, after the arguments are read:
# --help and refusals of missing files work without them.

# The published RoboTwin rig (published-semantics.md §1), used when neither --rig nor the installed
# robotwin_rig.json is found.
PUBLISHED_RIG = {
    "views": [{"name": "xy", "pos": [-0.032, -0.6, 1.55], "lookat": [-0.032, 0.15, 0.55], "up": [0, 0.8, 0.6]},
              {"name": "xz", "pos": [-0.05, -0.9, 0.9], "lookat": [-0.05, 0, 0.9], "up": [0, 0, 1]},
              {"name": "yz", "pos": [1.0, 0, 0.9], "lookat": [-0.05, 0, 0.9], "up": [0, 0, 1]}],
    "workspace_bounds": [[-0.6, 0.6], [-0.5, 0.38], [0.6, 1.5]],
    "voxel_size": 0.005, "fov_deg": 37, "image_size": [224, 224], "point_size": 2, "channel_order": "bgr",
}
RIG_FILES = [os.path.normpath(os.path.join(HERE, "..", "examples", "data", "robotwin_rig.json")),
             os.path.normpath(os.path.join(HERE, "..", "share", "remapdp", "robotwin_rig.json"))]

# Sizes the published code builds without reading them from the cfg: torch.hub's dinov2_vits14
# (its width reaches SpatialEncoder as `rgb_dim`), SpatialEncoder's fusion transformer, and the
# PointMapViT defaults SpatialEncoder starts its kwargs from.
DINO_DEFAULTS = {"embed_dim": 384, "depth": 12, "num_heads": 6, "mlp_dim": 1536, "patch_size": 14}
DINO_LN_EPS = 1e-6
DINO_INTERPOLATE_OFFSET = 0.1
FUSION = {"d_model": 256, "depth": 2, "num_heads": 4, "ff_dim": 1024}
POINTMAP_VIT_DEFAULTS = {"patch_size": 8, "embed_dim": 128, "depth": 4, "num_heads": 4, "mlp_ratio": 4.0,
                         "out_dim": 256}
TORCH_LN_EPS = 1e-5
# ModuleAttrMixin's empty parameter, held by the policy and by its mask generator.
DUMMY_VARIABLE = "_dummy_variable"


class ConversionError(Exception):
    """A refusal: one line naming the problem; `file` is the input it concerns."""

    def __init__(self, message, file=None):
        super().__init__(message)
        self.file = file


def progress(message):
    """A line for a person watching a terminal; logs and pipes get results and errors alone
    (docs/command-line.md)."""
    if sys.stderr.isatty():
        print(f"remapdp-convert: {message}", file=sys.stderr, flush=True)


def fail(message):
    raise ConversionError(message)


@contextlib.contextmanager
def about(file):
    """Refusals raised inside name `file` unless they already name one."""
    try:
        yield
    except ConversionError as e:
        e.file = e.file or file
        raise


# ----- the training cfg -----

_ARITHMETIC = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv,
               ast.FloorDiv: operator.floordiv, ast.USub: operator.neg}


def safe_eval(text):
    """The training code's ${eval:...} resolver, restricted to integer/float arithmetic."""
    def value(node):
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
            return node.value
        if isinstance(node, ast.BinOp) and type(node.op) in _ARITHMETIC:
            return _ARITHMETIC[type(node.op)](value(node.left), value(node.right))
        if isinstance(node, ast.UnaryOp) and type(node.op) in _ARITHMETIC:
            return _ARITHMETIC[type(node.op)](value(node.operand))
        fail(f"cfg: ${{eval:...}} may only hold arithmetic, got '{text}'")
    try:
        tree = ast.parse(str(text), mode="eval")
    except SyntaxError:
        fail(f"cfg: ${{eval:...}} may only hold arithmetic, got '{text}'")
    return value(tree.body)


def resolve_cfg(cfg):
    """The cfg as a plain dict with every interpolation resolved: the DictConfig train.py saves
    (already resolved), a plain dict, or the YAML/JSON of --config (${eval:...} and ${now:...} allowed)."""
    from omegaconf import DictConfig, OmegaConf
    from omegaconf.errors import OmegaConfBaseException
    if not isinstance(cfg, (DictConfig, dict)):
        fail(f"cfg is a {type(cfg).__name__}, not an OmegaConf DictConfig or a dict")
    for name, resolver in (("eval", safe_eval), ("now", lambda fmt: datetime.datetime.now().strftime(fmt))):
        if not OmegaConf.has_resolver(name):
            OmegaConf.register_new_resolver(name, resolver)
    try:
        return OmegaConf.to_container(OmegaConf.create(cfg), resolve=True)
    except OmegaConfBaseException as e:
        fail(f"cfg: {str(e).splitlines()[0]}")


def load_cfg_file(path):
    from omegaconf import OmegaConf
    with about(path):
        try:
            return resolve_cfg(OmegaConf.load(path))
        except ConversionError:
            raise
        except Exception as e:  # a YAML parser's error: the file is not a cfg
            fail(f"not a YAML or JSON training cfg ({type(e).__name__}: {str(e).splitlines()[0]})")


def need(tree, dotted):
    node = tree
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            fail(f"cfg: missing '{dotted}'")
        node = node[part]
    return node


def get(tree, dotted, default):
    node = tree
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node or node[part] is None:
            return default
        node = node[part]
    return node


def image_hw(key, shape):
    """(H, W) of an image observation stored as [H, W, 3] (published) or [3, H, W]."""
    shape = list(shape)
    if len(shape) == 3 and shape[2] == 3:
        return shape[0], shape[1]
    if len(shape) == 3 and shape[0] == 3:
        return shape[1], shape[2]
    fail(f"cfg: shape_meta.obs.{key}.shape {shape} is not [H, W, 3] or [3, H, W]")


def pointmap_vit_config(encoder, h, with_head):
    """The PointMapViT SpatialEncoder builds: its defaults, img_size from the observation's height,
    then pointmap_cfg over both; its head's width where the encoder reads the head."""
    pm = dict(POINTMAP_VIT_DEFAULTS, img_size=h)
    pm.update({k: v for k, v in need(encoder, "pointmap_cfg").items() if v is not None})
    if int(pm["img_size"]) != h:
        fail(f"cfg: policy.obs_encoder.pointmap_cfg.img_size {pm['img_size']} differs from the observations' height {h}")
    embed = int(pm["embed_dim"])
    vit = {"embed_dim": embed, "depth": int(pm["depth"]), "num_heads": int(pm["num_heads"]),
           "ff_dim": int(embed * float(pm["mlp_ratio"])), "patch_size": int(pm["patch_size"]), "ln_eps": TORCH_LN_EPS}
    if with_head:
        vit["out_dim"] = int(pm["out_dim"])
    return vit


def check_encoder(encoder, rgb):
    """SpatialEncoder with PointMap ViTs, and DINOv2 per rgb key through the spatial-attention fusion
    (dp.yaml) or no rgb key (dp_pmp.yaml: each PointMap ViT's head, concatenated)."""
    vit = get(encoder, "pointmap_cfg.model_type", "") == "vit"
    if not rgb and vit and str(get(encoder, "_target_", "")).endswith("SpatialEncoder"):
        return
    if not (get(encoder, "use_spatial_attention", False) and vit
            and "dinov2" in str(get(encoder, "rgb_model.name", "")) and not get(encoder, "share_rgb_model", True)):
        fail("cfg: policy.obs_encoder is not one of ReMAP-DP's encoders (SpatialEncoder with PointMap ViTs, and "
             "DINOv2 per rgb key with use_spatial_attention, or no rgb key); this SDK runs only those")


def dino_config(encoder, state, rgb):
    """DINOv2's sizes: SpatialEncoder sizes rgb_proj by `rgb_dim`; depth, heads, MLP and patch are the
    hub model's unless the cfg's rgb_model says otherwise (remapdp's own small test models do)."""
    dino = {k: int(get(encoder, f"rgb_model.{k}", v)) for k, v in DINO_DEFAULTS.items()}
    dino["embed_dim"] = int(get(encoder, "rgb_dim", DINO_DEFAULTS["embed_dim"]))
    pos_rows = tensor_shape(state, f"obs_encoder.key_model_map.{rgb[0]}.backbone.pos_embed")[1]
    grid = int(round(math.sqrt(pos_rows - 1)))
    if grid * grid != pos_rows - 1:
        fail(f"tensor 'obs_encoder.key_model_map.{rgb[0]}.backbone.pos_embed': {pos_rows - 1} patch rows are not "
             "a square grid")
    dino.update({"ln_eps": DINO_LN_EPS, "pos_embed_grid": grid, "interpolate_offset": DINO_INTERPOLATE_OFFSET})
    return dino


def model_config_from_cfg(cfg, state, rig):
    """The model config of docs/model-config.md from the training cfg, the state dict and the rig."""
    obs = need(cfg, "shape_meta.obs")
    by_type = {"rgb": [], "pointmap": [], "low_dim": []}
    for key, attr in obs.items():
        kind = attr.get("type", "low_dimx")
        kind = "low_dim" if kind in ("low_dim", "low_dimx") else kind
        if kind not in by_type:
            fail(f"cfg: shape_meta.obs.{key}.type '{kind}' is not rgb, pointmap or low_dim")
        by_type[kind].append(key)
    rgb, pmp, lowdim = (sorted(by_type[k]) for k in ("rgb", "pointmap", "low_dim"))
    sizes = {image_hw(key, obs[key]["shape"]) for key in rgb + pmp}
    if len(sizes) != 1:
        fail(f"cfg: rgb and pointmap observations must share one image size, got {sorted(sizes)}")
    (h, w), = sizes

    policy = need(cfg, "policy")
    encoder = need(policy, "obs_encoder")
    if not pmp:
        fail("cfg: shape_meta.obs has no pointmap key; ReMAP-DP's encoders read one per view")
    check_encoder(encoder, rgb)
    pointmap_vit = pointmap_vit_config(encoder, h, with_head=not rgb)
    networks = {"pointmap_vit": pointmap_vit}
    if rgb:
        networks.update(dino=dino_config(encoder, state, rgb), fusion=dict(FUSION, ln_eps=TORCH_LN_EPS))
    view_dim = FUSION["d_model"] if rgb else pointmap_vit["out_dim"]

    lowdim_dims = [int(need(obs, f"{key}.shape")[0]) for key in lowdim]
    action_dim = int(need(cfg, "shape_meta.action.shape")[0])
    n_obs_steps = int(need(policy, "n_obs_steps"))
    step_embed = int(get(policy, "diffusion_step_embed_dim", 256))
    sched = need(policy, "noise_scheduler")
    target = str(get(sched, "_target_", "DDPMScheduler"))
    if "DDPMScheduler" not in target and "DDIMScheduler" not in target:
        fail(f"cfg: policy.noise_scheduler._target_ '{target}' is neither DDPMScheduler nor DDIMScheduler")
    train_steps = int(get(sched, "num_train_timesteps", 1000))
    scheduler = {"type": "ddpm" if "DDPM" in target else "ddim", "num_train_timesteps": train_steps,
                 "beta_schedule": str(get(sched, "beta_schedule", "linear")),
                 "clip_sample": bool(get(sched, "clip_sample", True)),
                 "clip_sample_range": float(get(sched, "clip_sample_range", 1.0)),
                 "prediction_type": str(get(sched, "prediction_type", "epsilon")),
                 "variance_type": str(get(sched, "variance_type", "fixed_small")),
                 "num_inference_steps": int(get(policy, "num_inference_steps", train_steps))}
    model = {
        "horizon": int(need(policy, "horizon")), "n_obs_steps": n_obs_steps,
        "n_action_steps": int(need(policy, "n_action_steps")), "action_dim": action_dim,
        "rgb_keys": rgb, "pointmap_keys": pmp, "lowdim_keys": lowdim, "lowdim_dims": lowdim_dims,
        "image_size": [h, w], **networks,
        "unet": {"input_dim": action_dim,
                 "global_cond_dim": n_obs_steps * (len(pmp) * view_dim + sum(lowdim_dims)),
                 "step_embed_dim": step_embed, "down_dims": [int(d) for d in get(policy, "down_dims", [256, 512, 1024])],
                 "kernel_size": int(get(policy, "kernel_size", 5)), "n_groups": int(get(policy, "n_groups", 8)),
                 "cond_predict_scale": bool(get(policy, "cond_predict_scale", True))},
        "scheduler": scheduler,
        "preprocess": {"mode": "published", "channel_order": rig.get("channel_order")},
    }
    model["normalizer"] = normalizer_config(state, rgb + pmp + lowdim + ["action"])
    return model


# ----- tensors -----

def tensor_shape(state, name):
    if name not in state:
        fail(f"missing tensor '{name}'")
    return list(state[name].shape)


def normalizer_config(state, keys):
    """normalizer.params_dict.<key>.scale/offset as float32 values, one list per key. An rgb key's
    values apply to the raw 0..255 pixel (the published dataset fits them on its uint8 planes)."""
    import torch
    out = {}
    for key in keys:
        entry = {}
        for field in ("scale", "offset"):
            name = f"normalizer.params_dict.{key}.{field}"
            if name not in state:
                fail(f"missing tensor '{name}' (the normaliser of '{key}')")
            entry[field] = [float(v) for v in state[name].detach().to(torch.float32).reshape(-1)]
        out[key] = entry
    return out


def normalizer_names(state, keys):
    names = set()
    for key in keys:
        prefix = f"normalizer.params_dict.{key}."
        names |= {name for name in state if name.startswith(prefix)}
    return names


def is_dummy(name):
    return name == DUMMY_VARIABLE or name.endswith("." + DUMMY_VARIABLE)


def reference_shapes(model):
    """Name -> shape of every tensor the reference policy built from `model` holds (normaliser excluded)."""
    from remapdp_reference.policy import ReMAPDPPolicy
    policy = ReMAPDPPolicy(copy.deepcopy(model))
    return {name: list(t.shape) for name, t in policy.state_dict().items() if not name.startswith("normalizer.")}


def select_tensors(state, model):
    """The tensors to store: checked against the reference model, pos_embed resized, unused skipped."""
    import torch
    from tqdm import tqdm
    from remapdp_reference.checkpoint import is_unused_published
    from remapdp_reference.encoder import resize_pos_embed
    expected = {name: shape for name, shape in reference_shapes(model).items() if not is_unused_published(name, model)}
    keys = model["rgb_keys"] + model["pointmap_keys"] + model["lowdim_keys"] + ["action"]
    normalizers = normalizer_names(state, keys)
    # The published dataset's get_normalizer fits every plane it reads, also those the cfg's encoder
    # does not (dp_pmp.yaml's policy holds the rgb planes' normalisers): unused, like the modules above.
    unread_normalizers = {name for name in state if name.startswith("normalizer.params_dict.")} - normalizers
    for name in state:
        if is_dummy(name):
            if state[name].numel() != 0:
                fail(f"tensor '{name}' {list(state[name].shape)} is not empty: ModuleAttrMixin's dummy never holds "
                     "values, so this is not a published checkpoint")
        elif (name not in expected and not is_unused_published(name, model) and name not in normalizers
              and name not in unread_normalizers):
            fail(f"unknown tensor '{name}' {list(state[name].shape)}: not part of the model the cfg describes")
    h, w = model["image_size"]
    dino = model.get("dino")
    tensors = {}
    progress(f"checking {len(expected)} tensors against the model the cfg describes")
    for name in tqdm(sorted(expected), desc="converting", unit="tensor", file=sys.stderr, disable=None):
        if name not in state:
            fail(f"missing tensor '{name}' {expected[name]}")
        value = state[name]
        if not value.is_floating_point():
            fail(f"tensor '{name}' is not a floating-point tensor")
        if list(value.shape) != expected[name]:
            fail(f"tensor '{name}' has shape {list(value.shape)}, the cfg implies {expected[name]}")
        value = value.detach().to(torch.float32)
        if name.endswith(".backbone.pos_embed"):
            # DINOv2's interpolate_pos_encoding, run once here instead of on every call.
            value = resize_pos_embed(value, h // dino["patch_size"], w // dino["patch_size"], dino["interpolate_offset"])
        tensors[name] = value.contiguous()
    skipped = sorted(name for name in state if is_unused_published(name, model) or name in unread_normalizers)
    return tensors, skipped


def skipped_summary(skipped):
    """The modules the skipped tensors belong to, e.g. 'mask_token, attn_pool, proj, head'."""
    groups = []
    for name in skipped:
        parts = name.split(".")
        if name.startswith("normalizer.params_dict."):
            group = f"normaliser of {parts[2]}"
        elif name.startswith("obs_encoder.key_model_map.rgb."):
            group = "the shared rgb model"
        else:
            group = parts[4] if parts[3] == "backbone" else parts[3]
        if group not in groups:
            groups.append(group)
    return ", ".join(groups)


# ----- the rig -----

def load_rig(path):
    if path is None:
        path = next((p for p in RIG_FILES if os.path.isfile(p)), None)
        if path is None:
            return copy.deepcopy(PUBLISHED_RIG), "published RoboTwin rig (built in)"
    with about(path):
        try:
            with open(path) as f:
                rig = json.load(f)
        except ValueError as e:
            fail(f"not a rig JSON file ({e})")
        check_rig_fields(rig)
    return rig, path


def check_rig_fields(rig):
    """What the converter reads from a rig: every field present, view names, image_size, channel order."""
    if not isinstance(rig, dict):
        fail(f"rig: a JSON object expected, got {type(rig).__name__}")
    for field in PUBLISHED_RIG:
        if field not in rig:
            fail(f"rig: missing '{field}'")
    views = rig["views"]
    if not isinstance(views, list) or not all(isinstance(v, dict) and isinstance(v.get("name"), str) for v in views):
        fail(f"rig: views must be a list of objects with a \"name\", got {json.dumps(views)}")
    size = rig["image_size"]
    if not (isinstance(size, list) and len(size) == 2
            and all(isinstance(n, int) and not isinstance(n, bool) and n > 0 for n in size)):
        fail(f"rig: image_size must be [width, height] in pixels, got {json.dumps(size)}")
    if rig["channel_order"] not in ("rgb", "bgr"):
        fail(f"rig: channel_order must be rgb or bgr, got {json.dumps(rig['channel_order'])}")


def check_rig(rig, model):
    names = [view["name"] for view in rig["views"]]
    rgb = sorted(f"{n}_plane" for n in names) if model["rgb_keys"] else []
    pmp = sorted(f"pmp_{n}_plane" for n in names)
    if rgb != model["rgb_keys"] or pmp != model["pointmap_keys"]:
        fail(f"rig: views {names} feed {rgb} and {pmp}, the checkpoint has {model['rgb_keys']} and "
             f"{model['pointmap_keys']}")
    h, w = model["image_size"]
    if list(rig["image_size"]) != [w, h]:
        fail(f"rig: image_size {rig['image_size']} (width, height) differs from the checkpoint's {w}x{h}")


# ----- the checkpoint -----

def read_payload(path):
    """torch.load of `path`, refusing what is not a PyTorch file."""
    if os.path.getsize(path) == 0:
        fail("an empty file, not a checkpoint")
    with open(path, "rb") as f:
        head = f.read(64).lstrip()
    if head[:1] in (b"{", b"["):
        fail("a JSON file, not a checkpoint (a rig goes to --rig, a training cfg to --config)")
    import dill
    import torch
    try:
        return torch.load(path, map_location="cpu", pickle_module=dill)
    except Exception as e:  # torch.load's many ways of saying "not mine": zip, pickle, EOF, unicode errors
        reason = str(e).splitlines()[0] if str(e) else type(e).__name__
        fail(f"not a PyTorch checkpoint ({reason})")


def tensor_dict(value, what):
    import torch
    if not isinstance(value, dict) or not all(isinstance(k, str) and torch.is_tensor(v) for k, v in value.items()):
        fail(f"{what} is not a state dict (names -> tensors)")
    return value


def load_checkpoint(path, config_path, weights):
    """(resolved cfg, state dict, which weights were taken). The optimizer state and the pickles are
    not read: the pickles stay dill bytes, never unpickled."""
    import torch
    payload = read_payload(path)
    if isinstance(payload, dict) and ("state_dicts" in payload or "cfg" in payload):
        if "state_dicts" not in payload:
            fail(f"a workspace checkpoint without 'state_dicts' (it holds {sorted(payload)})")
        if config_path:
            cfg = load_cfg_file(config_path)
        elif payload.get("cfg") is None:
            fail("the checkpoint holds no cfg; give the training cfg with --config")
        else:
            cfg = resolve_cfg(payload["cfg"])
        state_dicts = payload["state_dicts"]
        if not isinstance(state_dicts, dict):
            fail(f"'state_dicts' is a {type(state_dicts).__name__}, not a dict")
        if weights is None:
            weights = "ema" if get(cfg, "training.use_ema", False) else "model"
        name = "ema_model" if weights == "ema" else "model"
        if name not in state_dicts:
            fail(f"no state_dicts['{name}'] in the checkpoint (have {sorted(state_dicts)})")
        return cfg, tensor_dict(state_dicts[name], f"state_dicts['{name}']"), name
    if isinstance(payload, dict) and payload and all(torch.is_tensor(v) for v in payload.values()):
        if config_path is None:
            fail("a plain state dict carries no cfg; give the training cfg with --config")
        return load_cfg_file(config_path), tensor_dict(payload, "the file"), "plain state dict"
    fail("neither a training-workspace checkpoint nor a state dict")


def summary(out, model, tensors, entries, skipped, taken, rig_source, dtype):
    unique = {e["offset"]: e["size"] for e in entries}
    params = sum(t.numel() for t in tensors.values())
    narrow = sum(1 for e in entries if e["dtype"] != "f32")
    lines = [
        f"remapdp-convert: wrote {out} ({os.path.getsize(out) / 1e6:.1f} MB)",
        f"  weights        {taken}, dtype {dtype} ({narrow} matrices narrowed, the rest f32)",
        f"  observations   rgb {model['rgb_keys']}, pointmap {model['pointmap_keys']}, "
        f"low-dim {dict(zip(model['lowdim_keys'], model['lowdim_dims']))}, image {model['image_size']}",
        f"  action         {model['action_dim']} x horizon {model['horizon']}, n_obs_steps {model['n_obs_steps']}, "
        f"n_action_steps {model['n_action_steps']}",
        f"  U-Net          down_dims {model['unet']['down_dims']}, global cond {model['unet']['global_cond_dim']}",
        f"  tensors        {len(entries)} ({params / 1e6:.1f} M parameters), {len(unique)} stored "
        f"({sum(unique.values()) / 1e6:.1f} MB; identical tensors stored once)",
        f"  rig            {rig_source}, channel order {model['rig']['channel_order']}",
        f"  skipped        {len(skipped)} unused published tensors ({skipped_summary(skipped)})",
    ]
    print("\n".join(lines))


def convert(checkpoint, out, rig_path=None, dtype="f32", weights=None, config_path=None):
    for path in (checkpoint, rig_path, config_path):
        if path is not None and not os.path.isfile(path):
            raise ConversionError("no such file", path)
    rig, rig_source = load_rig(rig_path)
    progress(f"loading {checkpoint}")
    with about(checkpoint):
        cfg, state, taken = load_checkpoint(checkpoint, config_path, weights)
        model = model_config_from_cfg(cfg, state, rig)
    with about(rig_source):
        check_rig(rig, model)
    model["rig"] = rig
    from remapdp_reference.rmap import storage_dtype, write_rmap
    with about(checkpoint):
        tensors, skipped = select_tensors(state, model)
    storage_dtype("", [], dtype)  # refuses an unknown dtype before writing
    converter = {"source": os.path.basename(checkpoint), "weights": taken, "dtype": dtype, "skipped": skipped}
    progress(f"writing {out} ({dtype})")
    entries = write_rmap(out, model, tensors, dtype=dtype, extra_metadata={"converter": converter})
    summary(out, model, tensors, entries, skipped, taken, rig_source, dtype)
    return model


def sdk_version():
    """The SDK version in include/remapdp/version.hpp, beside this script in the source tree and
    in an installed prefix alike (tools/../include, bin/../include)."""
    header = os.path.join(HERE, "..", "include", "remapdp", "version.hpp")
    try:
        with open(header, encoding="utf-8") as f:
            for line in f:
                if line.startswith("#define REMAPDP_VERSION_STRING"):
                    return line.split('"')[1]
    except OSError:
        pass
    return "unknown (no include/remapdp/version.hpp beside the converter)"


def main(argv=None):
    parser = argparse.ArgumentParser(prog="remapdp-convert", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version",
                        version=f"remapdp-convert {sdk_version()}")
    parser.add_argument("checkpoint", help="training-workspace checkpoint (.ckpt) or plain state dict")
    parser.add_argument("out", help="the .rmap file to write")
    parser.add_argument("--rig", help="rig JSON (default: the published RoboTwin rig)")
    parser.add_argument("--dtype", choices=["f32", "bf16"], default="f32",
                        help="bf16 stores Linear/Conv weights in bfloat16, everything else in f32")
    parser.add_argument("--weights", choices=["ema", "model"],
                        help="which state dict to take (default: ema_model when cfg.training.use_ema)")
    parser.add_argument("--config", help="training cfg (YAML/JSON); required for a plain state dict")
    args = parser.parse_args(argv)
    try:
        convert(args.checkpoint, args.out, args.rig, args.dtype, args.weights, args.config)
    except ConversionError as e:
        print(f"remapdp-convert: error: {e.file or args.checkpoint}: {e}", file=sys.stderr)
        return 1
    except OSError as e:
        print(f"remapdp-convert: error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
