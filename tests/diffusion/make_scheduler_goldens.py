"""Golden data for the schedulers: remapdp_reference.scheduler tables and whole runs on recorded draws.

The "model" of these runs returns recorded eps arrays, so only the scheduler arithmetic is compared.
"""
import os
import sys

import numpy as np
import torch

from remapdp_reference.scheduler import DDIMScheduler, DDPMScheduler, sample

SHAPE = (16, 14)


def main(out_dir):
    os.makedirs(out_dir, exist_ok=True)
    ddpm = DDPMScheduler(num_train_timesteps=100)
    ddpm.set_timesteps(100)
    np.save(os.path.join(out_dir, "betas.npy"), ddpm.betas.numpy())
    np.save(os.path.join(out_dir, "alphas.npy"), ddpm.alphas.numpy())
    np.save(os.path.join(out_dir, "alphas_cumprod.npy"), ddpm.alphas_cumprod.numpy())

    generator = torch.Generator().manual_seed(7)
    eps = 1.5 * torch.randn((100,) + SHAPE, generator=generator)
    noise = torch.randn((100,) + SHAPE, generator=generator)
    np.save(os.path.join(out_dir, "eps.npy"), eps.numpy())
    np.save(os.path.join(out_dir, "noise.npy"), noise.numpy())

    def recorded_model(scheduler):
        index = {int(t): i for i, t in enumerate(scheduler.timesteps)}
        return lambda x, t: eps[index[t]]

    np.save(os.path.join(out_dir, "ddpm100.npy"), sample(ddpm, recorded_model(ddpm), noise, SHAPE).numpy())
    for steps in (10, 16, 100):
        ddim = DDIMScheduler(num_train_timesteps=100)
        ddim.set_timesteps(steps)
        np.save(os.path.join(out_dir, f"ddim{steps}.npy"), sample(ddim, recorded_model(ddim), noise, SHAPE).numpy())
        np.save(os.path.join(out_dir, f"ddim{steps}_timesteps.npy"), ddim.timesteps.numpy().astype(np.int64))


if __name__ == "__main__":
    main(os.path.join(os.environ["REMAPDP_TEST_DATA"], sys.argv[1]))
