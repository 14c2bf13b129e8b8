"""Makes the published ReMAP-DP code importable on Debian's Python, with nothing of it copied here.

    REMAPDP_PUBLISHED=/path/to/ReMAP-DP      a checkout of ICR-Lab/ReMAP-DP
    REMAPDP_DINOV2=/path/to/dinov2           a checkout of facebookresearch/dinov2

Importing this module puts both checkouts and tools/published/standins (einops, diffusers, hydra,
wandb: packages Debian lacks) on sys.path, and patches what the published code fetches from the
network or takes from a newer PyTorch:
- torch.hub.load('facebookresearch/dinov2', 'dinov2_vits14') builds the model from the dinov2
  checkout without pretrained weights (the caller loads its own); `dinov2_sizes` picks its size;
- torch.nn.functional.scaled_dot_product_attention (PyTorch >= 2.0, used by dinov2's attention)
  is the reference formula softmax(q k^T / sqrt(d)) v;
- two packages whose __init__ imports modules the repository does not contain (so the published
  train.py and deploy_policy.py fail on them too) are entered without it:
  diffusion_policy.workspace, and diffusion_policy.model.vision.models, which then exports what its
  __init__ exports from the modules that exist (dino_encoder, RGB_extractor);
- the published diffusion_policy folder itself goes last on sys.path: the published dataset
  (dataset/pmp_dataset.py) imports `common.*` and `model.*` from it, through a sys.path entry of
  its authors' machine.
"""
import functools
import importlib
import os
import sys
import types

import torch

HERE = os.path.dirname(os.path.abspath(__file__))


def _checkout(variable):
    path = os.environ.get(variable)
    if not path or not os.path.isdir(path):
        sys.exit(f"published_env: set {variable} to a checkout (see {__file__})")
    return os.path.abspath(path)


PUBLISHED = _checkout("REMAPDP_PUBLISHED")
DINOV2 = _checkout("REMAPDP_DINOV2")
os.environ.setdefault("XFORMERS_DISABLED", "1")
for path in (os.path.join(HERE, "standins"), DINOV2, os.path.join(PUBLISHED, "ReMAP-DP"), PUBLISHED):
    if path not in sys.path:
        sys.path.insert(0, path)
if os.path.join(PUBLISHED, "diffusion_policy") not in sys.path:
    sys.path.append(os.path.join(PUBLISHED, "diffusion_policy"))

# None: DINOv2 ViT-S/14 as dinov2's hub builds it; else the sizes of a test model
# (embed_dim, depth, num_heads, mlp_ratio, img_size).
dinov2_sizes = None


def _hub_load(repo, model, *args, **kwargs):
    if repo != "facebookresearch/dinov2" or model != "dinov2_vits14":
        raise RuntimeError(f"published_env: no stand-in for torch.hub.load({repo!r}, {model!r})")
    from dinov2.hub.backbones import dinov2_vits14
    from dinov2.layers import MemEffAttention, NestedTensorBlock
    from dinov2.models.vision_transformer import DinoVisionTransformer
    if dinov2_sizes is None:
        return dinov2_vits14(pretrained=False)
    # The keyword arguments dinov2's hub passes for dinov2_vits14, at another width and depth.
    return DinoVisionTransformer(patch_size=14, init_values=1.0, ffn_layer="mlp", block_chunks=0,
                                 num_register_tokens=0, interpolate_antialias=False, interpolate_offset=0.1,
                                 block_fn=functools.partial(NestedTensorBlock, attn_class=MemEffAttention),
                                 **dinov2_sizes)


def _scaled_dot_product_attention(q, k, v, attn_mask=None, dropout_p=0.0, is_causal=False, scale=None):
    if attn_mask is not None or is_causal or dropout_p:
        raise NotImplementedError("published_env: attention masks and dropout are not needed for inference")
    scale = q.shape[-1] ** -0.5 if scale is None else scale
    return torch.softmax(q @ k.transpose(-2, -1) * scale, dim=-1) @ v


def _package_without_init(name, exporting=()):
    """Package `name` of the published tree, without its __init__, exporting the public names of
    its submodules `exporting`."""
    package = types.ModuleType(name)
    package.__path__ = [os.path.join(PUBLISHED, *name.split("."))]
    sys.modules[name] = package
    for submodule in exporting:
        module = importlib.import_module(f"{name}.{submodule}")
        for attribute in dir(module):
            if not attribute.startswith("_"):
                setattr(package, attribute, getattr(module, attribute))


torch.hub.load = _hub_load
_package_without_init("diffusion_policy.workspace")
_package_without_init("diffusion_policy.model.vision.models", exporting=("dino_encoder", "RGB_extractor"))
if not hasattr(torch.nn.functional, "scaled_dot_product_attention"):
    torch.nn.functional.scaled_dot_product_attention = _scaled_dot_product_attention
