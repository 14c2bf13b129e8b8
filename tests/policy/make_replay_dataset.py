"""A small training set in diffusion_policy's ReplayBuffer layout, made of the small policy goldens'
views, for `remapdp replay` and `remapdp predict --views`.

    make_replay_dataset.py OUT_DIR GOLDENS_DIR

GOLDENS_DIR is make_policy_goldens.py's OUT_DIR/small. Writes OUT_DIR/dataset.zarr with two
episodes of golden frames (EPISODES below): data/state, data/action, data/NAME_plane,
data/pmp_NAME_plane, meta/episode_ends; OUT_DIR/frames/ROW/ with each buffer row's obs arrays as
`predict --views` reads them (NAME_plane.npy, pmp_NAME_plane.npy, agent_pos.npy); and
OUT_DIR/actions.npy, the buffer's actions.
"""

import json
import os
import shutil
import sys

import numcodecs
import numpy as np
import zarr

EPISODES = [[0, 1], [2, 0, 1]]  # golden frame of each step
VIEWS = ["xy", "xz", "yz"]


def main():
    out, goldens = sys.argv[1], sys.argv[2]
    shutil.rmtree(out, ignore_errors=True)
    os.makedirs(out)
    with open(os.path.join(goldens, "episode.json")) as f:
        states = [np.asarray(frame["state"], dtype=np.float32) for frame in json.load(f)["frames"]]
    frames = [k for episode in EPISODES for k in episode]
    rows = len(frames)

    data = {"state": np.stack([states[k] for k in frames])}
    data["action"] = np.random.default_rng(3).uniform(-1, 1, (rows, 14)).astype(np.float32)
    for name in VIEWS:
        data[name + "_plane"] = np.stack([np.load(os.path.join(goldens, f"views_f{k}_{name}_rgb.npy")) for k in frames])
        data["pmp_" + name + "_plane"] = np.stack(
            [np.load(os.path.join(goldens, f"views_f{k}_{name}_pointmap.npy")) for k in frames])

    root = zarr.open_group(os.path.join(out, "dataset.zarr"), mode="w")
    group = root.require_group("data")
    blosc = numcodecs.Blosc(cname="lz4", clevel=5, shuffle=numcodecs.Blosc.SHUFFLE)
    for key, value in data.items():
        # chunks of 2 rows: episodes start inside a chunk
        group.array(key, value, chunks=(2,) + value.shape[1:], compressor=blosc)
    ends = np.cumsum([len(e) for e in EPISODES]).astype(np.int64)
    root.require_group("meta").array("episode_ends", ends, chunks=ends.shape)

    for row in range(rows):
        folder = os.path.join(out, "frames", str(row))
        os.makedirs(folder)
        for key, value in data.items():
            if key != "action":
                np.save(os.path.join(folder, ("agent_pos" if key == "state" else key) + ".npy"), value[row])
    np.save(os.path.join(out, "actions.npy"), data["action"])


if __name__ == "__main__":
    main()
