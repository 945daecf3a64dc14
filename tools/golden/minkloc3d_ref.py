"""Pure-PyTorch gather/scatter reimplementation of MinkFPN + sparse GeM (MinkLoc3Dv2).

MinkowskiEngine 0.5.4 semantics (mssplace-reference.md §5, §6) without ME:
coordinate maps are sorted int64 keys searched with torch.searchsorted; a conv is,
per kernel index k, out.index_add_(out_rows, feats[in_rows] @ W[k]). Used twice:
  * golden values for tests/models/minkloc3d.test.cpp (eval mode, deterministic
    weights from `det_values`, which the C++ test reproduces bit for bit);
  * the PyTorch side of the `sparse cloud branch` row in benchmarks/compare/sparse.py.
Parameter names follow OpenPlaceRecognition's MinkLoc3Dv2 state dict (backbone.*, head.p).
Run: /usr/bin/python3 tools/golden/minkloc3d_ref.py  (writes tests/golden/minkloc3d.safetensors)
"""
import math
import os
import sys

import numpy as np
import torch
import torch.nn.functional as F

sys.path.insert(0, os.path.dirname(__file__))

R = 1 << 16  # key radix per spatial axis (|x| < 2^15, batch < 2^15)
OFF = 1 << 15


def keys(c):
    """int64 key of rows [b, x, y, z] (|x| < 2^15)."""
    c = c.long()
    return ((c[:, 0] * R + (c[:, 1] + OFF)) * R + (c[:, 2] + OFF)) * R + (c[:, 3] + OFF)


def unkeys(k):
    """Inverse of keys."""
    z = k % R - OFF
    k = k // R
    y = k % R - OFF
    k = k // R
    x = k % R - OFF
    return torch.stack([k // R, x, y, z], 1)


class Map:
    def __init__(self, coords, stride):
        self.coords = coords  # int64 [N, 4]
        self.stride = stride
        k = keys(coords)
        self.sorted, self.perm = torch.sort(k)

    def find(self, q):
        """Rows of query coordinates (-1 where absent)."""
        qk = keys(q)
        idx = torch.searchsorted(self.sorted, qk).clamp(max=self.sorted.numel() - 1)
        hit = self.sorted[idx] == qk
        return torch.where(hit, self.perm[idx], torch.full_like(idx, -1))


def offsets(K, s):
    """(K^3, 3) offsets, x fastest; odd K centred, even K in {0..K-1}*s."""
    r = torch.arange(K)
    r = (r - K // 2) if K % 2 else r
    z, y, x = torch.meshgrid(r, r, r, indexing="ij")
    return torch.stack([x.reshape(-1), y.reshape(-1), z.reshape(-1)], 1) * s


class Manager:
    def __init__(self, coords):
        self.maps = {1: Map(coords.long(), 1)}
        self.kmaps = {}
        self.B = int(coords[:, 0].max()) + 1

    def strided(self, s, factor):
        t = s * factor
        if t not in self.maps:
            c = self.maps[s].coords.clone()
            c[:, 1:] = torch.div(c[:, 1:], t, rounding_mode="floor") * t
            self.maps[t] = Map(unkeys(torch.unique(keys(c))), t)
        return t

    def kernel_map(self, s_in, s_out, K, transposed):
        key = (s_in, s_out, K, transposed)
        if key in self.kmaps:
            return self.kmaps[key]
        if not transposed:
            src, dst, s = self.maps[s_in], self.maps[s_out], s_in
        else:  # forward map from the finer output map to the input map, then swapped
            src, dst, s = self.maps[s_out], self.maps[s_in], s_out
        pairs = []
        for d in offsets(K, s):
            q = dst.coords.clone()
            q[:, 1:] += d
            rows = src.find(q)
            ok = rows >= 0
            i, o = rows[ok], torch.nonzero(ok).squeeze(1)
            pairs.append((o, i) if transposed else (i, o))
        self.kmaps[key] = pairs
        return pairs


def conv(mgr, x, s, w, K, stride=1, transposed=False):
    """Sparse conv of features x at tensor stride s; returns (features, output stride)."""
    if K == 1 and stride == 1:
        return x @ w, s
    s_out = (s // stride) if transposed else mgr.strided(s, stride)
    n_out = mgr.maps[s_out].coords.shape[0]
    out = x.new_zeros(n_out, w.shape[-1])
    for k, (i, o) in enumerate(mgr.kernel_map(s, s_out, K, transposed)):
        if i.numel():
            out = out.index_add(0, o, x[i] @ w[k])
    return out, s_out


def bn(x, P, name, training):
    return F.batch_norm(x, P[name + ".bn.running_mean"], P[name + ".bn.running_var"], P[name + ".bn.weight"],
                        P[name + ".bn.bias"], training=training, momentum=0.1, eps=1e-5)


def per_sample_mean(mgr, s, x):
    b = mgr.maps[s].coords[:, 0]
    n = torch.bincount(b, minlength=mgr.B).to(x.dtype)
    return x.new_zeros(mgr.B, x.shape[1]).index_add(0, b, x) / n[:, None], b


def eca(mgr, s, x, w):
    m, b = per_sample_mean(mgr, s, x)
    k = w.shape[-1]
    a = torch.sigmoid(F.conv1d(m[:, None, :], w, padding=(k - 1) // 2)[:, 0, :])
    return x * a[b]


def block(mgr, s, x, P, name, cin, planes, use_eca, training):
    h, _ = conv(mgr, x, s, P[name + ".conv1.kernel"], 3)
    h = F.relu(bn(h, P, name + ".norm1", training))
    h, _ = conv(mgr, h, s, P[name + ".conv2.kernel"], 3)
    h = bn(h, P, name + ".norm2", training)
    if use_eca:
        h = eca(mgr, s, h, P[name + ".eca.conv.weight"])
    r = x
    if cin != planes:
        r = bn(x @ P[name + ".downsample.0.kernel"], P, name + ".downsample.1", training)
    return F.relu(h + r)


class Config:
    def __init__(self, planes=(64, 128, 64, 32), layers=(1, 1, 1, 1), num_top_down=2, conv0_kernel=5,
                 in_channels=1, out_channels=256, eca=True):
        self.planes, self.layers, self.ntd, self.k0 = planes, layers, num_top_down, conv0_kernel
        self.cin, self.cout, self.eca = in_channels, out_channels, eca


def eca_k(c):
    t = int(abs((math.log2(c) + 1) / 2))
    return t if t % 2 else t + 1


def param_shapes(cfg):
    """State-dict names and shapes (OpenPlaceRecognition MinkLoc3D/v2), in model order."""
    out = []

    def bnp(n, c):
        for s in ("weight", "bias", "running_mean", "running_var"):
            out.append((f"{n}.bn.{s}", (c,)))

    P, L = cfg.planes, len(cfg.planes)
    out.append(("backbone.conv0.kernel", (cfg.k0 ** 3, cfg.cin, P[0])))
    bnp("backbone.bn0", P[0])
    inpl = P[0]
    for i in range(L):
        out.append((f"backbone.convs.{i}.kernel", (8, inpl, inpl)))
        bnp(f"backbone.bn.{i}", inpl)
        for j in range(cfg.layers[i]):
            n = f"backbone.blocks.{i}.{j}"
            cin = inpl if j == 0 else P[i]
            out.append((n + ".conv1.kernel", (27, cin, P[i])))
            bnp(n + ".norm1", P[i])
            out.append((n + ".conv2.kernel", (27, P[i], P[i])))
            bnp(n + ".norm2", P[i])
            if cfg.eca:
                out.append((n + ".eca.conv.weight", (1, 1, eca_k(P[i]))))
            if cin != P[i]:
                out.append((n + ".downsample.0.kernel", (cin, P[i])))
                bnp(n + ".downsample.1", P[i])
        inpl = P[i]
    out.append(("backbone.conv1x1.0.kernel", (P[-1], cfg.cout)))
    for j in range(cfg.ntd):
        out.append((f"backbone.tconvs.{j}.kernel", (8, cfg.cout, cfg.cout)))
        lat = P[L - 2 - j] if j < L - 1 else P[0]
        out.append((f"backbone.conv1x1.{j + 1}.kernel", (lat, cfg.cout)))
    out.append(("head.p", (1,)))
    return out


def forward(P, coords, feats, cfg, training=False):
    """Descriptor [B, cout] of a batch: coords int [N, 4] (batch first), feats [N, cin]."""
    mgr = Manager(coords)
    L = len(cfg.planes)
    x, s = conv(mgr, feats, 1, P["backbone.conv0.kernel"], cfg.k0)
    x = F.relu(bn(x, P, "backbone.bn0", training))
    fmaps = [(x, s)] if cfg.ntd == L else []
    inpl = cfg.planes[0]
    for i in range(L):
        x, s = conv(mgr, x, s, P[f"backbone.convs.{i}.kernel"], 2, stride=2)
        x = F.relu(bn(x, P, f"backbone.bn.{i}", training))
        for j in range(cfg.layers[i]):
            cin = inpl if j == 0 else cfg.planes[i]
            x = block(mgr, s, x, P, f"backbone.blocks.{i}.{j}", cin, cfg.planes[i], cfg.eca, training)
        inpl = cfg.planes[i]
        if L - 1 - cfg.ntd <= i < L - 1:
            fmaps.append((x, s))
    x = x @ P["backbone.conv1x1.0.kernel"]
    for j in range(cfg.ntd):
        x, s = conv(mgr, x, s, P[f"backbone.tconvs.{j}.kernel"], 2, stride=2, transposed=True)
        f, fs = fmaps[-j - 1]
        assert fs == s
        x = x + f @ P[f"backbone.conv1x1.{j + 1}.kernel"]
    p = P["head.p"]
    m, _ = per_sample_mean(mgr, s, x.clamp(min=1e-6).pow(p))
    return m.pow(1.0 / p)


def det_values(name, n):
    """Deterministic uniform values in [-0.5, 0.5) from the parameter name (same formula in C++)."""
    h = 2166136261
    for ch in name.encode():
        h = ((h ^ ch) * 16777619) & 0xFFFFFFFF
    i = np.arange(n, dtype=np.uint64)
    x = (np.uint64(h) ^ ((i * np.uint64(0x9E3779B1)) & np.uint64(0xFFFFFFFF))) & np.uint64(0xFFFFFFFF)
    x ^= x >> np.uint64(16)
    x = (x * np.uint64(0x85EBCA6B)) & np.uint64(0xFFFFFFFF)
    x ^= x >> np.uint64(13)
    x = (x * np.uint64(0xC2B2AE35)) & np.uint64(0xFFFFFFFF)
    x ^= x >> np.uint64(16)
    return x.astype(np.float64) / 4294967296.0 - 0.5


def det_param(name, shape):
    """The test weights: kernels ~ U(+-1.7/sqrt(fan_in)), BN affine/stats non-trivial, p = 2.5 + u."""
    u = det_values(name, int(np.prod(shape))).reshape(shape)
    if name.endswith("kernel"):
        fan = shape[0] * shape[1] if len(shape) == 3 else shape[0]
        v = u * 2 * 1.7 / math.sqrt(fan)
    elif name.endswith("bn.weight"):
        v = 1.0 + 0.4 * u
    elif name.endswith("bn.bias"):
        v = 0.2 * u
    elif name.endswith("running_mean"):
        v = 0.2 * u
    elif name.endswith("running_var"):
        v = 1.0 + u
    elif name.endswith("eca.conv.weight"):
        v = u
    elif name == "head.p":
        v = 2.5 + u
    else:
        raise KeyError(name)
    return v.astype(np.float32)


def det_params(cfg, dtype=torch.float64):
    return {n: torch.tensor(det_param(n, s), dtype=dtype) for n, s in param_shapes(cfg)}


def oxford_like(n_clouds, n_points, seed):
    """Clouds of n_points in [-1, 1] on a few surfaces (ground, walls, boxes), like PointNetVLAD Oxford."""
    rng = np.random.default_rng(seed)
    clouds = []
    for _ in range(n_clouds):
        u = rng.uniform(-1, 1, (n_points, 3))
        kind = rng.integers(0, 4, n_points)
        p = u.copy()
        p[kind == 0, 2] = -0.6 + 0.02 * u[kind == 0, 2]           # ground
        p[kind == 1, 0] = 0.8 * np.sign(u[kind == 1, 0])          # side walls
        p[kind == 2, 1] = 0.5 * np.round(u[kind == 2, 1] * 2) / 2  # facades
        p[kind == 3] *= 0.3                                        # clutter near the centre
        clouds.append(p.astype(np.float32))
    return clouds


def det_cloud(c, n):
    """Oxford-like cloud c of n points in [-1, 1] from det_values (bench_sparse.cpp det_cloud: same voxels)."""
    u = det_values(f"cloud{c}", n * 4).reshape(n, 4)
    x, y, z = 2 * u[:, 0], 2 * u[:, 1], 2 * u[:, 2]
    kind = ((u[:, 3] + 0.5) * 4).astype(np.int64)
    z = np.where(kind == 0, -0.6 + 0.02 * z, z)
    x = np.where(kind == 1, np.where(x < 0, -0.8, 0.8), x)
    y = np.where(kind == 2, 0.5 * np.round(y * 2) / 2, y)
    x, y, z = [np.where(kind == 3, v * 0.3, v) for v in (x, y, z)]
    # x 0.35 concentrates the surfaces like a real scan: 2.5 occupied 3x3x3 neighbours per
    # voxel at q = 0.01, the "sparse" regime of pytorch-baseline.md §4.
    return (np.stack([x, y, z], 1) * 0.35).astype(np.float32)


def quantize_batch(clouds, q):
    rows = []
    for b, p in enumerate(clouds):
        v = np.floor(p / np.float32(q)).astype(np.int32)
        v = np.unique(v, axis=0)
        rows.append(np.concatenate([np.full((v.shape[0], 1), b, np.int32), v], 1))
    return np.concatenate(rows)


def main():
    import st
    cfg = Config()
    P = det_params(cfg)
    clouds = oxford_like(3, 400, 7)
    clouds[1] = clouds[1][:250]  # samples of different sizes
    coords = quantize_batch(clouds, 0.02)
    rng = np.random.default_rng(3)
    coords = coords[rng.permutation(coords.shape[0])]  # interleave samples
    feats = rng.uniform(0.5, 1.5, (coords.shape[0], 1)).astype(np.float32)
    with torch.no_grad():
        d = forward(P, torch.tensor(coords), torch.tensor(feats, dtype=torch.float64), cfg)
    # A MinkLoc3D variant (BasicBlock, planes 32/64/64, one top-down level): a type alias in C++.
    cfg3 = Config(planes=(32, 64, 64), layers=(1, 1, 1), num_top_down=1, eca=False)
    with torch.no_grad():
        d3 = forward(det_params(cfg3), torch.tensor(coords), torch.tensor(feats, dtype=torch.float64), cfg3)
    path = os.path.join(os.path.dirname(__file__), "..", "..", "tests", "golden", "minkloc3d.safetensors")
    st.save(path, {"coords": coords, "feats": feats, "descriptor": d, "descriptor_minkloc3d": d3},
            metadata={"generator": "tools/golden/minkloc3d_ref.py"})
    print("wrote", path, coords.shape, d.shape, float(d.abs().mean()), float(d3.abs().mean()),
          sum(int(np.prod(s)) for n, s in param_shapes(cfg) if "running" not in n))


if __name__ == "__main__":
    main()
