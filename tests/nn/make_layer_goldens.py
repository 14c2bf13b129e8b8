"""Golden data for the nn layer tests: random inputs through torch.nn's own layers, saved as .npy."""
import os
import sys

import numpy as np
import torch
import torch.nn.functional as F

from remapdp_reference.encoder import DinoAttention


def save(out, name, tensor):
    np.save(os.path.join(out, name + ".npy"), np.ascontiguousarray(tensor.detach().numpy(), dtype=np.float32))


def main(out):
    os.makedirs(out, exist_ok=True)
    torch.manual_seed(0)
    with torch.no_grad():
        x = torch.randn(257, 384)
        save(out, "tokens", x)

        linear = torch.nn.Linear(384, 1152)
        save(out, "linear_weight", linear.weight)
        save(out, "linear_bias", linear.bias)
        save(out, "linear_out", linear(x))

        norm = torch.nn.LayerNorm(384, eps=1e-6)
        norm.weight.uniform_(0.5, 1.5)
        norm.bias.uniform_(-0.5, 0.5)
        shifted = x * 3.0 + 2.0
        save(out, "layer_norm_in", shifted)
        save(out, "layer_norm_weight", norm.weight)
        save(out, "layer_norm_bias", norm.bias)
        save(out, "layer_norm_out", norm(shifted))

        g = torch.linspace(-8.0, 8.0, 1001).reshape(7, 143)
        save(out, "gelu_in", g)
        save(out, "gelu_out", F.gelu(g))

        s = torch.randn(257, 257) * 10.0
        save(out, "softmax_in", s)
        save(out, "softmax_out", torch.softmax(s * 0.125, dim=-1))

        attn = DinoAttention(384, 6)
        save(out, "dino_attn_qkv_weight", attn.qkv.weight)
        save(out, "dino_attn_qkv_bias", attn.qkv.bias)
        save(out, "dino_attn_proj_weight", attn.proj.weight)
        save(out, "dino_attn_proj_bias", attn.proj.bias)
        save(out, "dino_attn_out", attn(x[None])[0])

        mha = torch.nn.MultiheadAttention(128, 4, batch_first=True)
        mha.in_proj_bias.uniform_(-0.2, 0.2)
        mha.out_proj.bias.uniform_(-0.2, 0.2)
        y = torch.randn(257, 128)
        save(out, "mha_in", y)
        save(out, "mha_in_proj_weight", mha.in_proj_weight)
        save(out, "mha_in_proj_bias", mha.in_proj_bias)
        save(out, "mha_out_proj_weight", mha.out_proj.weight)
        save(out, "mha_out_proj_bias", mha.out_proj.bias)
        save(out, "mha_out", mha(y[None], y[None], y[None], need_weights=False)[0][0])

        conv = torch.nn.Conv2d(3, 384, kernel_size=14, stride=14)
        image = torch.rand(3, 224, 224)
        save(out, "patch_image", image)
        save(out, "patch_weight", conv.weight.reshape(384, -1))
        save(out, "patch_bias", conv.bias)
        save(out, "patch_out", conv(image[None]).flatten(2).transpose(1, 2)[0])


if __name__ == "__main__":
    main(sys.argv[1])
