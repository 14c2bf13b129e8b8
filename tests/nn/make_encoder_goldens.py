"""Golden data for the encoder tests: seeded random encoders run by the PyTorch reference.

Writes, under OUT/<case>/: model.rmap (what the converter would store: pos_embed resized, unused
tensors dropped) and .npy inputs/outputs. Cases: "published_view" (one view at the published sizes,
on random inputs and, as real_*, on the xy view reprojected from the sample episode's first two
frames), "three_views" (three small views, keys listed unsorted), and "exact_one" (an RGB
normaliser whose maximum lands exactly on 1.0 in float32, where a fused multiply-add would exceed it).
"""
import copy
import os
import sys
from fractions import Fraction

import numpy as np
import torch

from remapdp_reference import geometry
from remapdp_reference.checkpoint import model_config, randomize, range_normalizer
from remapdp_reference.encoder import ObsEncoder, resize_pos_embed, rgb_chain
from remapdp_reference.episode import load_episode
from remapdp_reference.rmap import write_rmap

SAMPLE_EPISODE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "examples", "data",
                              "sample_episode", "episode.json")

UNUSED = ("backbone.mask_token", "attn_pool.", "proj.", "head.")  # after key_model_map.<key>.


def save(out, name, tensor):
    array = tensor.detach().numpy() if torch.is_tensor(tensor) else tensor
    np.save(os.path.join(out, name + ".npy"), np.ascontiguousarray(array, dtype=np.float32))


def stored_tensors(encoder, cfg):
    """obs_encoder.* tensors as the converter stores them."""
    h, w = cfg["image_size"]
    dino = cfg["dino"]
    tensors = {}
    for name, value in encoder.state_dict().items():
        if name.startswith("key_model_map.") and name.split(".", 2)[2].startswith(UNUSED):
            continue
        if name.endswith("backbone.pos_embed"):
            p = dino["patch_size"]
            value = resize_pos_embed(value, h // p, w // p, dino["interpolate_offset"])
        tensors["obs_encoder." + name] = value
    return tensors


def normalizers(cfg, rng):
    out = {}
    for key in cfg["rgb_keys"]:
        scale, offset, _ = range_normalizer([0, 0, 0], [255, 255, 255])  # fitted on raw uint8, as published
        out[key] = (scale, offset)
    for key in cfg["pointmap_keys"]:
        scale, offset, _ = range_normalizer([-0.6, -0.5, 0.0], [0.6, 0.38, 1.5])
        out[key] = (scale, offset)
    for key, dim in zip(cfg["lowdim_keys"], cfg["lowdim_dims"]):
        low = rng.uniform(-3, 0, dim)
        scale, offset, _ = range_normalizer(low, low + rng.uniform(0.5, 3, dim))
        out[key] = (scale, offset)
    cfg["normalizer"] = {k: {"scale": [float(v) for v in s], "offset": [float(v) for v in o]}
                         for k, (s, o) in out.items()}
    # The encoder reads no action normaliser, but a model file holds one: identity.
    cfg["normalizer"]["action"] = {"scale": [1.0] * cfg["action_dim"], "offset": [0.0] * cfg["action_dim"]}
    return out


def normalize(x, scale, offset, planes):
    shape = (1, -1, 1, 1) if planes else (1, -1)
    return x * torch.from_numpy(scale).view(shape) + torch.from_numpy(offset).view(shape)


def make_case(out, cfg, frames, seed):
    os.makedirs(out, exist_ok=True)
    rng = np.random.default_rng(seed)
    generator = torch.Generator().manual_seed(seed)
    torch.manual_seed(seed)
    encoder = ObsEncoder(cfg).eval()
    randomize(encoder, generator)
    norms = normalizers(cfg, rng)
    h, w = cfg["image_size"]
    raw, nobs = {}, {}
    for key in encoder.rgb_keys:
        image = rng.integers(0, 256, size=(frames, 3, h, w)).astype(np.uint8)
        raw[key] = torch.from_numpy(image.astype(np.float32))
    for key in encoder.pointmap_keys:
        raw[key] = torch.from_numpy(rng.uniform(-0.6, 1.5, size=(frames, 3, h, w)).astype(np.float32))
    for key, dim in zip(cfg["lowdim_keys"], cfg["lowdim_dims"]):
        raw[key] = torch.from_numpy(rng.normal(size=(frames, dim)).astype(np.float32))
    for key, x in raw.items():
        nobs[key] = normalize(x, *norms[key], planes=x.dim() == 4)
        save(out, key, x)
    with torch.no_grad():
        features = encoder(nobs)
        save(out, "features", features)
        for i, (rgb_key, pmp_key) in enumerate(zip(encoder.rgb_keys, encoder.pointmap_keys)):
            dino = encoder.key_model_map[rgb_key]
            chained = rgb_chain(nobs[rgb_key], dino.mean, dino.std)
            rgb_tokens = dino.backbone(chained)
            pmp_tokens = encoder.key_model_map[pmp_key](nobs[pmp_key])
            save(out, f"view{i}_rgb_chain", chained)
            save(out, f"view{i}_rgb_tokens", rgb_tokens)
            save(out, f"view{i}_pointmap_tokens", pmp_tokens)
            save(out, f"view{i}_fused", encoder.fuse(rgb_tokens, pmp_tokens))
    write_rmap(os.path.join(out, "model.rmap"), cfg, stored_tensors(encoder, cfg))
    return encoder, norms


def add_real_views(out, encoder, cfg, norms):
    """real_<key>.npy inputs from the reprojected sample episode and real_features.npy."""
    views = [(geometry.observation(cameras, geometry.ROBOTWIN_RIG), state)
             for cameras, state in load_episode(SAMPLE_EPISODE)[:2]]
    raw = {"agent_pos": torch.from_numpy(np.stack([state for _, state in views]))}
    for rgb_key, pmp_key in zip(encoder.rgb_keys, encoder.pointmap_keys):
        name = rgb_key[:-len("_plane")]
        rgb = np.stack([v[name]["rgb"] for v, _ in views]).transpose(0, 3, 1, 2).astype(np.float32)
        raw[rgb_key] = torch.from_numpy(rgb)
        raw[pmp_key] = torch.from_numpy(np.stack([v[name]["pointmap"] for v, _ in views]).transpose(0, 3, 1, 2).copy())
    nobs = {key: normalize(x, *norms[key], planes=x.dim() == 4) for key, x in raw.items()}
    for key, x in raw.items():
        save(out, "real_" + key, x)
    with torch.no_grad():
        save(out, "real_features", encoder(nobs))


def exact_one_normalizer():
    """(pixel, scale, offset): round(round(pixel * scale) + offset) == 1.0 while the exact
    pixel * scale + offset (one rounding, as an FMA computes it) rounds above 1.0."""
    pixel = np.float32(254)
    rng = np.random.default_rng(7)
    for _ in range(100000):
        lo = np.float32(rng.integers(0, 13))
        scale, offset, _ = range_normalizer([lo], [pixel])
        scale, offset = scale[0], offset[0]
        two_roundings = np.float32(np.float32(pixel * scale) + offset)
        fused = np.float32(Fraction(float(pixel)) * Fraction(float(scale)) + Fraction(float(offset)))
        if two_roundings == np.float32(1.0) and fused > np.float32(1.0):
            return pixel, scale, offset
    raise RuntimeError("no normaliser found whose maximum lands exactly on 1.0")


def make_exact_one(out):
    os.makedirs(out, exist_ok=True)
    pixel, scale, offset = exact_one_normalizer()
    rng = np.random.default_rng(3)
    image = rng.integers(0, 255, size=(2, 3, 56, 56)).astype(np.uint8)
    image[1, :, 5, 7] = 254
    x = torch.from_numpy(image.astype(np.float32))
    assert torch.all(x[1, :, 5, 7] == torch.tensor(pixel))
    scales, offsets = np.full(3, scale, np.float32), np.full(3, offset, np.float32)
    nobs = normalize(x, scales, offsets, planes=True)
    assert nobs.max().item() == 1.0
    mean = torch.tensor((0.485, 0.456, 0.406)).view(1, 3, 1, 1)
    std = torch.tensor((0.229, 0.224, 0.225)).view(1, 3, 1, 1)
    save(out, "image", x)
    save(out, "scale", scales)
    save(out, "offset", offsets)
    save(out, "chain", rgb_chain(nobs, mean, std))


def main(out):
    published = model_config("published")
    published.update({"rgb_keys": ["xy_plane"], "pointmap_keys": ["pmp_xy_plane"]})
    # One view: the U-Net's condition (not encoded here) shrinks with it, as the config checks.
    frame = len(published["rgb_keys"]) * published["fusion"]["d_model"] + sum(published["lowdim_dims"])
    published["unet"]["global_cond_dim"] = published["n_obs_steps"] * frame
    encoder, norms = make_case(os.path.join(out, "published_view"), published, frames=2, seed=1)
    add_real_views(os.path.join(out, "published_view"), encoder, published, norms)

    small = copy.deepcopy(model_config("published"))
    small["image_size"] = [56, 42]
    small["dino"].update({"depth": 2})
    small["pointmap_vit"].update({"depth": 1})
    small["fusion"].update({"depth": 1})
    small["rgb_keys"] = ["yz_plane", "xy_plane", "xz_plane"]
    small["pointmap_keys"] = ["pmp_xz_plane", "pmp_yz_plane", "pmp_xy_plane"]
    make_case(os.path.join(out, "three_views"), small, frames=3, seed=2)

    make_exact_one(os.path.join(out, "exact_one"))


if __name__ == "__main__":
    main(sys.argv[1])
