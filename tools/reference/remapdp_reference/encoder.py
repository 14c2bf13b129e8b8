"""PyTorch reference of the ReMAP-DP observation encoder (published-semantics.md §2).

Built from the model config dict of docs/model-config.md with torch.nn's own layers and the
published submodule names, so a published state dict (prefix "obs_encoder.") loads into it.
forward() takes the observations after the normaliser and returns one feature row per frame:
[fused view 0 | ... | fused view V-1 | low-dim keys in order].
"""
import math

import torch
import torch.nn.functional as F
from torch import nn

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


def resize_pos_embed(pos_embed, grid_h, grid_w, offset):
    """DINOv2's interpolate_pos_encoding: bicubic by scale factor (grid + offset) / stored grid.

    pos_embed is (1, 1 + G*G, D); returns (1, 1 + grid_h*grid_w, D) with the class row kept.
    """
    n = pos_embed.shape[1] - 1
    if n == grid_h * grid_w and grid_h == grid_w:
        return pos_embed
    stored = int(math.sqrt(n))
    dim = pos_embed.shape[-1]
    pos = pos_embed.float()
    patch = pos[:, 1:].reshape(1, stored, stored, dim).permute(0, 3, 1, 2)
    patch = F.interpolate(patch, mode="bicubic", antialias=False,
                          scale_factor=(float(grid_h + offset) / stored, float(grid_w + offset) / stored))
    assert patch.shape[-2:] == (grid_h, grid_w)
    patch = patch.permute(0, 2, 3, 1).reshape(1, -1, dim)
    return torch.cat((pos[:, :1], patch), dim=1).to(pos_embed.dtype)


def imagenet_normalize(x, mean, std):
    """(x - mean) / std per channel index, as torchvision's Normalize computes it."""
    mean = torch.as_tensor(mean, dtype=x.dtype).view(1, -1, 1, 1)
    std = torch.as_tensor(std, dtype=x.dtype).view(1, -1, 1, 1)
    return (x - mean) / std


def rgb_chain(x, mean, std):
    """Steps 2-4 of the published RGB chain on the whole batch of one key (QUIRKs included)."""
    if x.max() > 1.0:
        x = x / 255.0
    x = imagenet_normalize(x, IMAGENET_MEAN, IMAGENET_STD)
    if x.max() > 1.0:
        x = x / 255.0
    return (x - mean) / std


class DinoAttention(nn.Module):
    """DINOv2's Attention: fused qkv (rows q, k, v; heads contiguous), q scaled before q k^T."""

    def __init__(self, dim, num_heads):
        super().__init__()
        self.num_heads = num_heads
        self.scale = (dim // num_heads) ** -0.5
        self.qkv = nn.Linear(dim, 3 * dim, bias=True)
        self.proj = nn.Linear(dim, dim)

    def forward(self, x):
        b, n, c = x.shape
        qkv = self.qkv(x).reshape(b, n, 3, self.num_heads, c // self.num_heads).permute(2, 0, 3, 1, 4)
        q, k, v = qkv[0] * self.scale, qkv[1], qkv[2]
        attn = (q @ k.transpose(-2, -1)).softmax(dim=-1)
        return self.proj((attn @ v).transpose(1, 2).reshape(b, n, c))


class LayerScale(nn.Module):
    def __init__(self, dim, init_values=1e-5):
        super().__init__()
        self.gamma = nn.Parameter(init_values * torch.ones(dim))

    def forward(self, x):
        return x * self.gamma


class Mlp(nn.Module):
    def __init__(self, dim, hidden):
        super().__init__()
        self.fc1 = nn.Linear(dim, hidden)
        self.act = nn.GELU()
        self.fc2 = nn.Linear(hidden, dim)

    def forward(self, x):
        return self.fc2(self.act(self.fc1(x)))


class DinoBlock(nn.Module):
    """Pre-norm block with LayerScale: x += ls1(attn(norm1(x))); x += ls2(mlp(norm2(x)))."""

    def __init__(self, dim, num_heads, mlp_dim, eps):
        super().__init__()
        self.norm1 = nn.LayerNorm(dim, eps=eps)
        self.attn = DinoAttention(dim, num_heads)
        self.ls1 = LayerScale(dim)
        self.norm2 = nn.LayerNorm(dim, eps=eps)
        self.mlp = Mlp(dim, mlp_dim)
        self.ls2 = LayerScale(dim)

    def forward(self, x):
        x = x + self.ls1(self.attn(self.norm1(x)))
        return x + self.ls2(self.mlp(self.norm2(x)))


class PatchEmbed(nn.Module):
    def __init__(self, dim, patch):
        super().__init__()
        self.proj = nn.Conv2d(3, dim, kernel_size=patch, stride=patch)

    def forward(self, x):
        return self.proj(x).flatten(2).transpose(1, 2)


class DinoV2Backbone(nn.Module):
    """DINOv2 ViT-S/14 as the published model runs it; returns the normed patch tokens."""

    def __init__(self, cfg):
        super().__init__()
        dim, grid = cfg["embed_dim"], cfg["pos_embed_grid"]
        self.patch_size = cfg["patch_size"]
        self.interpolate_offset = cfg["interpolate_offset"]
        self.patch_embed = PatchEmbed(dim, self.patch_size)
        self.cls_token = nn.Parameter(torch.zeros(1, 1, dim))
        self.pos_embed = nn.Parameter(torch.zeros(1, 1 + grid * grid, dim))
        self.mask_token = nn.Parameter(torch.zeros(1, dim))
        self.blocks = nn.ModuleList(
            DinoBlock(dim, cfg["num_heads"], cfg["mlp_dim"], cfg["ln_eps"]) for _ in range(cfg["depth"]))
        self.norm = nn.LayerNorm(dim, eps=cfg["ln_eps"])

    def forward(self, x):
        grid_h, grid_w = x.shape[-2] // self.patch_size, x.shape[-1] // self.patch_size
        x = self.patch_embed(x)
        x = torch.cat((self.cls_token.expand(x.shape[0], -1, -1), x), dim=1)
        x = x + resize_pos_embed(self.pos_embed, grid_h, grid_w, self.interpolate_offset)
        for block in self.blocks:
            x = block(x)
        return self.norm(x)[:, 1:]


class DinoV2Encoder(nn.Module):
    """The published wrapper: RGB chain steps 2-4 on the batch, then the frozen backbone."""

    def __init__(self, cfg, out_dim):
        super().__init__()
        dim = cfg["embed_dim"]
        self.backbone = DinoV2Backbone(cfg)
        self.attn_pool = nn.Sequential(nn.Linear(dim, 1))  # unused by the published forward
        self.proj = nn.Linear(dim, out_dim)  # unused by the published forward
        self.register_buffer("mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1))
        self.register_buffer("std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1))

    def forward(self, x):
        return self.backbone(rgb_chain(x, self.mean, self.std))


def post_norm_encoder(d_model, num_heads, ff_dim, depth, eps):
    layer = nn.TransformerEncoderLayer(d_model, num_heads, ff_dim, dropout=0.0, activation="gelu",
                                       layer_norm_eps=eps, batch_first=True, norm_first=False)
    return nn.TransformerEncoder(layer, depth, enable_nested_tensor=False)


class PointMapViT(nn.Module):
    """Patch embedding + class token + pos_embed, post-norm TransformerEncoder, final norm; its
    patch tokens (forward) or its head over the class token (global_feature)."""

    def __init__(self, cfg, image_size, out_dim):
        super().__init__()
        dim, patch = cfg["embed_dim"], cfg["patch_size"]
        tokens = (image_size[0] // patch) * (image_size[1] // patch)
        self.patch_embed = nn.Conv2d(3, dim, kernel_size=patch, stride=patch)
        self.cls_token = nn.Parameter(torch.zeros(1, 1, dim))
        self.pos_embed = nn.Parameter(torch.zeros(1, 1 + tokens, dim))
        self.blocks = post_norm_encoder(dim, cfg["num_heads"], cfg["ff_dim"], cfg["depth"], cfg["ln_eps"])
        self.norm = nn.LayerNorm(dim, eps=cfg["ln_eps"])
        self.head = nn.Linear(dim, out_dim)  # read only by global_feature

    def _tokens(self, x):
        x = self.patch_embed(x).flatten(2).transpose(1, 2)
        x = torch.cat((self.cls_token.expand(x.shape[0], -1, -1), x), dim=1) + self.pos_embed
        return self.norm(self.blocks(x))

    def forward(self, x):
        return self._tokens(x)[:, 1:]

    def global_feature(self, x):
        return self.head(self._tokens(x)[:, 0])


class ObsEncoder(nn.Module):
    """The whole observation encoder: per view DINOv2 + PointMap ViT + fusion (or, without rgb
    keys, the PointMap ViT's head over its class token), then low-dim keys."""

    def __init__(self, model_cfg):
        super().__init__()
        self.rgb_keys = sorted(model_cfg["rgb_keys"])
        self.pointmap_keys = sorted(model_cfg["pointmap_keys"])
        self.lowdim_keys = list(model_cfg["lowdim_keys"])
        pmp = model_cfg["pointmap_vit"]
        self.key_model_map = nn.ModuleDict()
        if not self.rgb_keys:
            for key in self.pointmap_keys:
                self.key_model_map[key] = PointMapViT(pmp, model_cfg["image_size"], pmp["out_dim"])
            return
        dino, fusion = model_cfg["dino"], model_cfg["fusion"]
        d = fusion["d_model"]
        for key in self.rgb_keys:
            self.key_model_map[key] = DinoV2Encoder(dino, d)
        for key in self.pointmap_keys:
            self.key_model_map[key] = PointMapViT(pmp, model_cfg["image_size"], d)
        self.rgb_proj = nn.Linear(dino["embed_dim"], d)
        self.pmp_proj = nn.Linear(pmp["embed_dim"], d)
        self.modality_embed = nn.Parameter(torch.zeros(1, 2, d))
        self.fusion_transformer = post_norm_encoder(d, fusion["num_heads"], fusion["ff_dim"], fusion["depth"],
                                                    fusion["ln_eps"])

    def fuse(self, rgb_tokens, pmp_tokens):
        rgb = self.rgb_proj(rgb_tokens) + self.modality_embed[:, 0]
        pmp = self.pmp_proj(pmp_tokens) + self.modality_embed[:, 1]
        return self.fusion_transformer(torch.cat((rgb, pmp), dim=1)).mean(dim=1)

    def forward(self, nobs):
        features = []
        if not self.rgb_keys:
            features = [self.key_model_map[key].global_feature(nobs[key]) for key in self.pointmap_keys]
        for rgb_key, pmp_key in zip(self.rgb_keys, self.pointmap_keys):
            rgb_tokens = self.key_model_map[rgb_key](nobs[rgb_key])
            pmp_tokens = self.key_model_map[pmp_key](nobs[pmp_key])
            features.append(self.fuse(rgb_tokens, pmp_tokens))
        features.extend(nobs[key] for key in self.lowdim_keys)
        return torch.cat(features, dim=-1)
