"""Golden data for the conv1d kernels: torch.nn.Conv1d / ConvTranspose1d on seeded random inputs.

Writes, per case, <case>.weight/.bias (PyTorch layouts), <case>.x ([L][in]) and <case>.y ([Lout][out]).
"""
import os
import sys

import numpy as np
import torch

CASES = {
    # name: (module, in, out, length)
    "same_k5": (lambda i, o: torch.nn.Conv1d(i, o, 5, padding=2), 19, 37, 16),
    "same_k3": (lambda i, o: torch.nn.Conv1d(i, o, 3, padding=1), 40, 16, 8),
    "same_k1": (lambda i, o: torch.nn.Conv1d(i, o, 1), 33, 14, 4),
    "same_k5_long": (lambda i, o: torch.nn.Conv1d(i, o, 5, padding=2), 24, 48, 37),
    "downsample": (lambda i, o: torch.nn.Conv1d(i, o, 3, 2, 1), 32, 32, 16),
    "upsample": (lambda i, o: torch.nn.ConvTranspose1d(i, o, 4, 2, 1), 48, 48, 8),
}


def main(out_dir):
    os.makedirs(out_dir, exist_ok=True)
    torch.manual_seed(5)
    for name, (make, cin, cout, length) in CASES.items():
        module = make(cin, cout)
        x = torch.randn(1, cin, length)
        with torch.no_grad():
            y = module(x)
        prefix = os.path.join(out_dir, name)
        np.save(prefix + ".weight.npy", module.weight.detach().numpy())
        np.save(prefix + ".bias.npy", module.bias.detach().numpy())
        np.save(prefix + ".x.npy", x[0].T.contiguous().numpy())
        np.save(prefix + ".y.npy", y[0].T.contiguous().numpy())


if __name__ == "__main__":
    main(os.path.join(os.environ["REMAPDP_TEST_DATA"], sys.argv[1]))
