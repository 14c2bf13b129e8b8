"""Zarr v2 arrays as zarr-python 2.x writes them, each beside the same data as .npy, for io/zarr.hpp.

    make_zarr_fixtures.py OUT_DIR

Writes OUT_DIR/group.zarr/NAME (a zarr group) and OUT_DIR/NAME.npy for every NAME below, plus
arrays the reader must refuse (a filter, a dtype, Fortran order).
"""

import os
import shutil
import sys

import numcodecs
import numpy as np
import zarr


def main():
    out = sys.argv[1]
    shutil.rmtree(out, ignore_errors=True)
    os.makedirs(out)
    group = zarr.open_group(os.path.join(out, "group.zarr"), mode="w")
    rng = np.random.default_rng(5)
    lz4 = numcodecs.Blosc(cname="lz4", clevel=5, shuffle=numcodecs.Blosc.SHUFFLE)
    zstd = numcodecs.Blosc(cname="zstd", clevel=3, shuffle=numcodecs.Blosc.BITSHUFFLE)

    # Values on a coarse grid compress, so blosc stores its chunks compressed, not copied.
    def coarse(shape, dtype):
        return (rng.integers(-8, 8, shape) / 4).astype(dtype)

    arrays = {
        # (data, zarr.create keyword arguments): chunks that do not divide the shape on every axis
        "blosc_f4": (coarse((7, 50, 30), np.float32), dict(chunks=(3, 20, 16), compressor=lz4)),
        "raw_u1": (rng.integers(0, 256, (10, 4), dtype=np.uint8), dict(chunks=(4, 3), compressor=None)),
        "zstd_f8": (coarse((50, 30), np.float64), dict(chunks=(20, 16), compressor=zstd)),
        "blosc_i8": (rng.integers(-2**40, 2**40, 1) + rng.integers(0, 16, 900), dict(chunks=(400,), compressor=lz4)),
        "slash_i4": (rng.integers(-2**20, 2**20, 1).astype(np.int32) + rng.integers(0, 16, (60, 40), dtype=np.int32),
                     dict(chunks=(40, 30), compressor=lz4, dimension_separator="/")),
    }
    # Rows 2 and 3 hold only the fill value: zarr leaves chunk 1.0 unwritten.
    missing = rng.standard_normal((6, 4)).astype(np.float32)
    missing[2:4] = 7.5
    arrays["missing_chunk_f4"] = (missing, dict(chunks=(2, 4), compressor=lz4, fill_value=7.5,
                                                write_empty_chunks=False))

    for name, (data, options) in arrays.items():
        array = group.create(name, shape=data.shape, dtype=data.dtype, **options)
        array[...] = data
        np.save(os.path.join(out, name + ".npy"), data)
    assert not os.path.exists(os.path.join(out, "group.zarr", "missing_chunk_f4", "1.0"))
    assert os.path.exists(os.path.join(out, "group.zarr", "slash_i4", "1", "1"))
    for chunk in ["blosc_f4/0.0.0", "zstd_f8/0.0", "blosc_i8/0", "slash_i4/0/0"]:
        with open(os.path.join(out, "group.zarr", chunk), "rb") as f:
            assert not f.read(4)[2] & 0x02, chunk + ": blosc copied the chunk instead of compressing it"

    group.create("delta_filter", shape=(4,), dtype=np.int64, chunks=(4,),
                 filters=[numcodecs.Delta(dtype=np.int64)])[...] = np.arange(4)
    group.create("u2", shape=(4,), dtype=np.uint16, chunks=(4,))[...] = np.arange(4)
    group.create("fortran_f4", shape=(2, 3), dtype=np.float32, chunks=(2, 3), order="F")[...] = 1


if __name__ == "__main__":
    main()
