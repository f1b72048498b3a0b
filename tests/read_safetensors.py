#!/usr/bin/env python3
"""Reads a weights file by the safetensors format's own rules, with the standard
library only (the safetensors package is neither in Debian 12 nor reachable from CI).
It applies the checks safetensors' reader makes: little-endian u64 header size, a
JSON object header whose "__metadata__" maps strings to strings, known dtypes, byte
ranges that match shapes and tile the data buffer exactly."""
import json
import struct
import sys

SIZES = {"F64": 8, "F32": 4, "F16": 2, "BF16": 2, "I64": 8, "I32": 4, "I16": 2, "I8": 1, "U8": 1, "BOOL": 1}

def read(path):
    with open(path, "rb") as f:
        raw = f.read()
    (n,) = struct.unpack("<Q", raw[:8])
    header = json.loads(raw[8:8 + n].decode("utf-8"))
    assert isinstance(header, dict), "header must be an object"
    meta = header.pop("__metadata__", {})
    assert all(isinstance(k, str) and isinstance(v, str) for k, v in meta.items()), "metadata must map str to str"
    data = raw[8 + n:]
    spans = []
    tensors = {}
    for name, info in header.items():
        dtype, shape, (begin, end) = info["dtype"], info["shape"], info["data_offsets"]
        count = 1
        for d in shape:
            count *= d
        assert end - begin == count * SIZES[dtype], f"{name}: size mismatch"
        spans.append((begin, end))
        if dtype == "F32":
            tensors[name] = struct.unpack(f"<{count}f", data[begin:end])
    spans.sort()
    cursor = 0
    for b, e in spans:
        assert b == cursor, "data must be contiguous"
        cursor = e
    assert cursor == len(data), "data must be fully covered"
    return meta, tensors

if __name__ == "__main__":
    for path in sys.argv[1:]:
        meta, tensors = read(path)
        assert meta["format"] == "specden.unet", meta
        json.loads(meta["network"])
        assert "enc_conv0.weight" in tensors and "dec_conv0.bias" in tensors
        print(f"{path}: {len(tensors)} tensors, network {json.loads(meta['network'])['name']}, trained={meta['trained']}")
