"""einops.rearrange for the patterns the published code uses: pure permutations of named axes."""


def _axes(side):
    return side.split()


def rearrange(tensor, pattern):
    left, right = (_axes(s) for s in pattern.split("->"))
    if sorted(left) != sorted(right):
        raise NotImplementedError(f"einops stand-in: only permutations are supported, got '{pattern}'")
    return tensor.permute(*[left.index(name) for name in right])


def reduce(tensor, pattern, reduction):
    left, right = pattern.split("->")
    if left.split() != ["b", "..."] or right.split() != ["b", "(...)"] or reduction != "mean":
        raise NotImplementedError(f"einops stand-in: unsupported reduce '{pattern}', '{reduction}'")
    return tensor.reshape(tensor.shape[0], -1)
