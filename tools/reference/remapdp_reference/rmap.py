"""The .rmap weights file (docs/format.md): writer and reader, the Python side of io/weights.hpp.

A file is a 64-byte header, a JSON metadata block, a binary tensor table and 64-byte aligned
tensor data. Identical tensors (same stored dtype and bytes) are written once and shared by
several table entries.
"""

import json
import struct
import zlib

import numpy as np
import torch

MAGIC = b"\x89RMAP\r\n\x1a"
VERSION = 1
ALIGNMENT = 64
HEADER = struct.Struct("<8sIIQQQQQQ")  # magic, version, tensor count, (offset, size) x 3 regions
DTYPES = {"f32": 0, "bf16": 1, "f16": 2}
DTYPE_NAMES = {code: name for name, code in DTYPES.items()}
ITEM_SIZE = {"f32": 4, "bf16": 2, "f16": 2}


def is_matrix(name, shape):
    """Linear and Conv weights: the tensors stored as bf16 when a file is written with dtype bf16."""
    return len(shape) >= 2 and name.endswith("weight")


def storage_dtype(name, shape, dtype):
    """The dtype a tensor is stored in: `dtype` for matrices, always f32 for the small rest."""
    if dtype not in DTYPES:
        raise ValueError(f"unknown .rmap dtype '{dtype}', expected one of {sorted(DTYPES)}")
    return dtype if is_matrix(name, shape) else "f32"


def _as_float32_tensor(name, value):
    tensor = torch.from_numpy(np.ascontiguousarray(value)) if isinstance(value, np.ndarray) else value
    if not isinstance(tensor, torch.Tensor):
        raise TypeError(f"tensor '{name}': expected a torch.Tensor or numpy array, got {type(value).__name__}")
    if not tensor.is_floating_point():
        raise TypeError(f"tensor '{name}': expected floating point values, got {tensor.dtype}")
    return tensor.detach().to("cpu", torch.float32).contiguous()


def encode(tensor, dtype):
    """Little-endian bytes of a float32 tensor in `dtype`, rounding as torch does (to nearest even)."""
    if dtype == "f32":
        return tensor.numpy().astype("<f4").tobytes()
    if dtype == "bf16":
        return tensor.to(torch.bfloat16).view(torch.int16).numpy().astype("<i2").tobytes()
    return tensor.to(torch.float16).numpy().astype("<f2").tobytes()


def _pad(size):
    return (ALIGNMENT - size % ALIGNMENT) % ALIGNMENT


def write_rmap(path, model_config, tensors, dtype="f32", extra_metadata=None):
    """Writes `tensors` (name -> tensor/array) and metadata {"model": model_config, ...} to `path`.

    With dtype "bf16" or "f16", matrices (see is_matrix) are stored in that dtype and every other
    tensor in f32. Returns the table: a list of dicts (name, dtype, shape, offset, size, crc32).
    """
    metadata = {"format": "remapdp.rmap", "model": model_config}
    metadata.update(extra_metadata or {})
    meta_bytes = json.dumps(metadata, allow_nan=False, sort_keys=True, separators=(",", ":")).encode("utf-8")

    blobs = []  # unique payloads, in first-use order
    where = {}  # (dtype, crc32, size) -> indices into blobs with that key
    entries = []
    data_size = 0
    for name, value in tensors.items():
        tensor = _as_float32_tensor(name, value)
        shape = list(tensor.shape)
        stored = storage_dtype(name, shape, dtype)
        payload = encode(tensor, stored)
        crc = zlib.crc32(payload)
        key = (stored, crc, len(payload))
        match = next((i for i in where.get(key, []) if blobs[i][1] == payload), None)
        if match is None:
            match = len(blobs)
            blobs.append((data_size, payload))
            where.setdefault(key, []).append(match)
            data_size += len(payload) + _pad(len(payload))
        entries.append({"name": name, "dtype": stored, "shape": shape, "offset": blobs[match][0],
                        "size": len(payload), "crc32": crc})

    table = bytearray()
    for e in entries:
        name = e["name"].encode("utf-8")
        table += struct.pack("<I", len(name)) + name
        table += struct.pack("<II", DTYPES[e["dtype"]], len(e["shape"]))
        table += struct.pack(f"<{len(e['shape'])}q", *e["shape"])
        table += struct.pack("<QQII", e["offset"], e["size"], e["crc32"], 0)

    meta_offset = HEADER.size
    table_offset = meta_offset + len(meta_bytes)
    data_offset = table_offset + len(table)
    data_offset += _pad(data_offset)
    with open(path, "wb") as out:
        out.write(HEADER.pack(MAGIC, VERSION, len(entries), meta_offset, len(meta_bytes), table_offset,
                              len(table), data_offset, data_size))
        out.write(meta_bytes)
        out.write(table)
        out.write(b"\0" * (data_offset - out.tell()))
        for _, payload in blobs:
            out.write(payload)
            out.write(b"\0" * _pad(len(payload)))
    return entries


def read_table(path):
    """(metadata, table entries, the file's bytes, data offset), checking magic, version and sizes.

    Entry offsets are relative to the data region, as in the file and as write_rmap returns them.
    """
    with open(path, "rb") as f:
        content = f.read()
    if len(content) < HEADER.size:
        raise ValueError(f"{path}: truncated .rmap header")
    magic, version, count, meta_off, meta_size, table_off, table_size, data_off, data_size = \
        HEADER.unpack_from(content)
    if magic != MAGIC:
        raise ValueError(f"{path}: not a .rmap file (bad magic)")
    if version != VERSION:
        raise ValueError(f"{path}: unsupported .rmap version {version}, expected {VERSION}")
    if data_off + data_size != len(content):
        raise ValueError(f"{path}: file is {len(content)} bytes, header says {data_off + data_size}")
    metadata = json.loads(content[meta_off:meta_off + meta_size].decode("utf-8"))
    entries = []
    pos = table_off
    for _ in range(count):
        (name_len,) = struct.unpack_from("<I", content, pos)
        name = content[pos + 4:pos + 4 + name_len].decode("utf-8")
        pos += 4 + name_len
        code, ndim = struct.unpack_from("<II", content, pos)
        shape = list(struct.unpack_from(f"<{ndim}q", content, pos + 8))
        pos += 8 + 8 * ndim
        offset, size, crc, _ = struct.unpack_from("<QQII", content, pos)
        pos += 24
        entries.append({"name": name, "dtype": DTYPE_NAMES[code], "shape": shape,
                        "offset": offset, "size": size, "crc32": crc})
    if pos != table_off + table_size:
        raise ValueError(f"{path}: tensor table is {pos - table_off} bytes, header says {table_size}")
    return metadata, entries, content, data_off


def read_rmap(path, widen=True):
    """(metadata, {name: numpy array}); bf16 widened to float32 (exact), or raw uint16 if not widen."""
    metadata, entries, content, data_offset = read_table(path)
    arrays = {}
    for e in entries:
        begin = data_offset + e["offset"]
        payload = content[begin:begin + e["size"]]
        if zlib.crc32(payload) != e["crc32"]:
            raise ValueError(f"{path}: tensor '{e['name']}' fails its checksum")
        if e["dtype"] == "f32":
            array = np.frombuffer(payload, dtype="<f4")
        elif e["dtype"] == "f16":
            array = np.frombuffer(payload, dtype="<f2")
        else:
            array = np.frombuffer(payload, dtype="<u2")
            if widen:
                array = (array.astype(np.uint32) << 16).view(np.float32)
        arrays[e["name"]] = array.reshape(e["shape"]).copy()
    return metadata, arrays
