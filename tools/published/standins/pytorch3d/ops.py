"""pytorch3d.ops, imported by diffusion_policy.common.utils for farthest-point sampling, a CUDA path
the ReMAP-DP deployment disables (target_points=0)."""


def sample_farthest_points(*args, **kwargs):
    raise RuntimeError("pytorch3d stand-in: farthest-point sampling is not used by ReMAP-DP inference")
