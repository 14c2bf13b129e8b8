"""zarr-python reads the arrays io/zarr_writer.hpp wrote (test_zarr_writer.cpp, WritesTheGroupZarrPythonChecks).

    check_zarr_writer.py GROUP.zarr
"""

import sys

import numpy as np
import zarr


def main():
    group = zarr.open(sys.argv[1], "r")
    expected = {
        "f4": (np.arange(60) * 0.5 - 3).astype(np.float32).reshape(5, 4, 3),
        "u1": np.arange(10, dtype=np.uint8),
        "i8": (np.arange(6) + 2**40).astype(np.int64).reshape(3, 2),
    }
    assert sorted(group.array_keys()) == sorted(expected), sorted(group.array_keys())
    for name, values in expected.items():
        array = group[name]
        assert array.dtype == values.dtype and array.shape == values.shape, (name, array.dtype, array.shape)
        assert array.compressor is None and array.order == "C", name
        np.testing.assert_array_equal(array[...], values, err_msg=name)
    print(sys.argv[1], ": zarr", zarr.__version__, "reads", len(expected), "arrays exactly")


if __name__ == "__main__":
    main()
