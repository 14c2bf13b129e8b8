"""zarr-python opens a `remapdp record-dataset` training set as the published ReplayBuffer layout.

    check_dataset.py OUT_DIR

Records two episodes into OUT_DIR/python.zarr with the built tool ($REMAPDP_CLI), then checks
with zarr.open the keys, dtypes, shapes and episode_ends the published ManiSkillDataset
(diffusion_policy/dataset/pmp_dataset.py) reads. With REMAPDP_PUBLISHED naming a checkout of
ICR-Lab/ReMAP-DP, the published ReplayBuffer.copy_from_path loads it too.
"""

import os
import shutil
import subprocess
import sys

import numpy as np
import zarr

# The keys the published ManiSkillDataset asks ReplayBuffer.copy_from_path for.
PUBLISHED_KEYS = ["state", "action", "pmp_xy_plane", "pmp_xz_plane", "pmp_yz_plane", "xy_plane", "xz_plane",
                  "yz_plane"]


def check_layout(path):
    root = zarr.open(path, "r")
    data = root["data"]
    assert sorted(data.array_keys()) == sorted(PUBLISHED_KEYS), sorted(data.array_keys())
    ends = root["meta"]["episode_ends"][:]
    assert ends.dtype == np.int64 and ends.shape == (2,) and 0 < ends[0] < ends[1], ends
    rows = int(ends[-1])
    for key in PUBLISHED_KEYS:
        array = data[key]
        if key in ("state", "action"):
            assert array.dtype == np.float32 and array.shape == (rows, 4), (key, array.dtype, array.shape)
        else:
            dtype = np.float32 if key.startswith("pmp_") else np.uint8
            assert array.dtype == dtype and array.shape == (rows, 84, 84, 3), (key, array.dtype, array.shape)
    state, action = data["state"][:], data["action"][:]
    assert np.all(np.isfinite(state)) and np.all(np.isfinite(action))
    # the expert's targets are where the gripper is one step later
    first = slice(0, int(ends[0]) - 1)
    assert np.allclose(action[first, :3], state[1:int(ends[0]), :3], atol=1e-6)
    assert data["xy_plane"][0].max() > 0 and np.abs(data["pmp_xy_plane"][0]).max() > 0
    return rows


def check_published_replay_buffer(path, rows):
    published = os.environ.get("REMAPDP_PUBLISHED")
    if not published:
        print("REMAPDP_PUBLISHED not set: the published ReplayBuffer check is left out")
        return
    sys.path.insert(0, os.path.join(published, "diffusion_policy"))
    from common.replay_buffer import ReplayBuffer
    buffer = ReplayBuffer.copy_from_path(path, keys=PUBLISHED_KEYS)
    assert buffer.n_episodes == 2 and buffer.n_steps == rows, (buffer.n_episodes, buffer.n_steps)
    print("the published ReplayBuffer loads it:", buffer.n_episodes, "episodes,", buffer.n_steps, "steps")


def main():
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)
    path = os.path.join(out, "python.zarr")
    shutil.rmtree(path, ignore_errors=True)
    subprocess.run([os.environ["REMAPDP_CLI"], "record-dataset", "--episodes", "2", "--seed", "30", "--out", path],
                   check=True)
    rows = check_layout(path)
    check_published_replay_buffer(path, rows)
    print(path, "opens with zarr", zarr.__version__, "as the published layout:", rows, "steps")


if __name__ == "__main__":
    main()
