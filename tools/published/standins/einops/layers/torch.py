"""einops.layers.torch.Rearrange for 'a b -> a b 1' (a trailing unit axis)."""
import torch


class Rearrange(torch.nn.Module):
    def __init__(self, pattern):
        super().__init__()
        left, right = (s.split() for s in pattern.split("->"))
        if right != left + ["1"]:
            raise NotImplementedError(f"einops stand-in: unsupported Rearrange '{pattern}'")
        self.pattern = pattern

    def forward(self, x):
        return x.unsqueeze(-1)
