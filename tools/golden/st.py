"""Minimal safetensors writer/reader for the golden-file generators.

Debian has no python3-safetensors, and the format is tiny: 8-byte little-endian
header length, a JSON header {name: {dtype, shape, data_offsets}}, then raw
little-endian data. Used by tools/golden/*.py (run with /usr/bin/python3,
which sees Debian's python3-torch) to write tests/golden/*.safetensors.
"""
import json
import struct

import numpy as np

_DTYPES = {np.dtype("float32"): "F32", np.dtype("float64"): "F64",
           np.dtype("int32"): "I32", np.dtype("int64"): "I64", np.dtype("uint8"): "U8"}
_NP = {v: k for k, v in _DTYPES.items()}


def _to_numpy(v):
    if hasattr(v, "detach"):  # torch.Tensor
        v = v.detach().cpu().numpy()
    a = np.asarray(v)  # keeps 0-d arrays 0-d (np.ascontiguousarray would make them [1])
    return a if a.flags.c_contiguous else a.copy(order="C")


def save(path, tensors, metadata=None):
    """tensors: dict name -> numpy array or torch tensor (keys sorted in the file)."""
    header, blobs, off = {}, [], 0
    if metadata:
        header["__metadata__"] = {str(k): str(v) for k, v in metadata.items()}
    for name in sorted(tensors):
        a = _to_numpy(tensors[name])
        if a.dtype == np.bool_:
            a = a.astype(np.uint8)
        if a.dtype not in _DTYPES:
            raise TypeError(f"{name}: unsupported dtype {a.dtype}")
        b = a.astype(a.dtype.newbyteorder("<"), copy=False).tobytes()
        header[name] = {"dtype": _DTYPES[a.dtype], "shape": list(a.shape), "data_offsets": [off, off + len(b)]}
        blobs.append(b)
        off += len(b)
    h = json.dumps(header, separators=(",", ":")).encode()
    h += b" " * ((8 - (len(h) + 8) % 8) % 8)
    with open(path, "wb") as f:
        f.write(struct.pack("<Q", len(h)))
        f.write(h)
        for b in blobs:
            f.write(b)


def load(path):
    """Returns (dict name -> numpy array, metadata dict)."""
    with open(path, "rb") as f:
        data = f.read()
    (n,) = struct.unpack("<Q", data[:8])
    header = json.loads(data[8:8 + n])
    meta = header.pop("__metadata__", {})
    out = {}
    for name, e in header.items():
        b, en = e["data_offsets"]
        out[name] = np.frombuffer(data[8 + n + b:8 + n + en], dtype=_NP[e["dtype"]]).reshape(e["shape"]).copy()
    return out, meta
