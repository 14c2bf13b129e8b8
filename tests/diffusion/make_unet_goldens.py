"""Golden data for the C++ ConditionalUnet1D: a seeded random remapdp_reference.unet model written
to <name>.rmap, its noise predictions, and a whole 100-step DDPM sample with recorded noise.

usage: make_unet_goldens.py NAME SIZE   (SIZE: small | published; published writes 1.17 GB)
Writes under $REMAPDP_TEST_DATA/unet/: NAME.rmap, NAME.x.npy (3, H, Da), NAME.timesteps.npy,
NAME.cond.npy (G), NAME.eps.npy (f32 weights), NAME.eps_bf16.npy (bf16-rounded matrices), and for
small models NAME.noise.npy (100, H, Da) and NAME.actions.npy (H, Da).
"""
import copy
import os
import sys

import numpy as np
import torch

from remapdp_reference.rmap import is_matrix, write_rmap
from remapdp_reference.scheduler import DDPMScheduler, sample
from remapdp_reference.unet import ConditionalUnet1D

SIZES = {
    "small": dict(horizon=16, unet=dict(input_dim=5, global_cond_dim=12, step_embed_dim=16, down_dims=[16, 32, 64],
                                        kernel_size=5, n_groups=8, cond_predict_scale=True)),
    "small_k3_bias": dict(horizon=8, unet=dict(input_dim=3, global_cond_dim=7, step_embed_dim=8, down_dims=[24, 40],
                                               kernel_size=3, n_groups=8, cond_predict_scale=False)),
    # n_groups 4: the final Conv1dBlock keeps Diffusion Policy's default 8 groups regardless.
    "small_groups4": dict(horizon=16, unet=dict(input_dim=4, global_cond_dim=9, step_embed_dim=8, down_dims=[16, 24],
                                                kernel_size=5, n_groups=4, cond_predict_scale=True)),
    # Falling widths and input_dim == down_dims[0]: identity residuals on the network's input and
    # on the up level's concatenation.
    "small_identity": dict(horizon=8, unet=dict(input_dim=32, global_cond_dim=6, step_embed_dim=8,
                                                down_dims=[32, 16], kernel_size=5, n_groups=8,
                                                cond_predict_scale=True)),
    "published": dict(horizon=16, unet=dict(input_dim=14, global_cond_dim=1592, step_embed_dim=128,
                                            down_dims=[512, 1024, 2048], kernel_size=5, n_groups=8,
                                            cond_predict_scale=True)),
}
TIMESTEPS = [0, 37, 99]


def model_config(size):
    config = copy.deepcopy(SIZES[size])
    config["scheduler"] = {"type": "ddpm", "num_train_timesteps": 100, "beta_schedule": "squaredcos_cap_v2",
                           "clip_sample": True, "clip_sample_range": 1.0, "prediction_type": "epsilon",
                           "variance_type": "fixed_small", "num_inference_steps": 100}
    return config


def seeded_model(config, seed):
    torch.manual_seed(seed)
    model = ConditionalUnet1D.from_config(config)
    with torch.no_grad():  # move GroupNorm affines and biases off their 1 / 0 defaults
        for name, p in model.named_parameters():
            if not is_matrix(name, list(p.shape)):
                p.add_(0.2 * torch.randn_like(p))
    return model.eval()


def round_matrices_to_bf16(model):
    """In place: what the C++ bf16 weight mode computes with (matrices bf16, the rest f32)."""
    with torch.no_grad():
        for name, p in model.named_parameters():
            if is_matrix(name, list(p.shape)):
                p.copy_(p.to(torch.bfloat16).to(torch.float32))


def main(name, size):
    out_dir = os.path.join(os.environ["REMAPDP_TEST_DATA"], "unet")
    os.makedirs(out_dir, exist_ok=True)
    prefix = os.path.join(out_dir, name)
    config = model_config(size)
    u = config["unet"]
    model = seeded_model(config, seed=11)
    tensors = {"model." + k: v for k, v in model.state_dict().items()}
    write_rmap(prefix + ".rmap", config, tensors, "f32")
    del tensors

    generator = torch.Generator().manual_seed(3)
    x = torch.randn((len(TIMESTEPS), config["horizon"], u["input_dim"]), generator=generator)
    cond = torch.randn((1, u["global_cond_dim"]), generator=generator)
    np.save(prefix + ".x.npy", x.numpy())
    np.save(prefix + ".timesteps.npy", np.array(TIMESTEPS, dtype=np.int64))
    np.save(prefix + ".cond.npy", cond[0].numpy())
    with torch.no_grad():
        def predict_all():
            return torch.stack([model(x[i:i + 1], t, cond)[0] for i, t in enumerate(TIMESTEPS)]).numpy()

        np.save(prefix + ".eps.npy", predict_all())
        if size != "published":
            noise = torch.randn((100, config["horizon"], u["input_dim"]), generator=generator)
            scheduler = DDPMScheduler(num_train_timesteps=100)
            scheduler.set_timesteps(100)
            actions = sample(scheduler, lambda s, t: model(s[None], t, cond)[0], noise, (config["horizon"], u["input_dim"]))
            np.save(prefix + ".noise.npy", noise.numpy())
            np.save(prefix + ".actions.npy", actions.numpy())
        round_matrices_to_bf16(model)
        np.save(prefix + ".eps_bf16.npy", predict_all())


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
