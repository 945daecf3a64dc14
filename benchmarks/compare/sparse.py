"""compare_torch.py rows for the sparse 3-D engine (bench_sparse), all named "sparse ...".

PyTorch side = gather/scatter implementations of the same computation (no MinkowskiEngine
on this machine): kernel map by sort + searchsorted over int64 voxel keys
(pytorch-baseline.md §4), conv as per-offset index_add of gathered rows times W[k], and the
whole MinkLoc3Dv2 branch from tools/golden/minkloc3d_ref.py. The clouds are the same voxels
as the C++ side (det_cloud: the integer hash both sides implement), 4096 points in [-1, 1]
at voxel 0.01.
"""
import os
import sys

import numpy as np
import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tools", "golden"))
import minkloc3d_ref as ref  # noqa: E402


def _batch(clouds, points=4096):
    return torch.tensor(ref.quantize_batch([ref.det_cloud(c, points) for c in range(clouds)], 0.01))


def _kernel_map(points):
    coords = _batch(1, points)

    def step():
        m = ref.Manager(coords)
        m.kernel_map(1, 1, 3, False)
    return step


def _conv(points, c, backward):
    coords = _batch(1, points)
    m = ref.Manager(coords)
    pairs = m.kernel_map(1, 1, 3, False)  # cached, as ME does
    n = coords.shape[0]
    g = torch.Generator().manual_seed(0)
    x = torch.rand(n, c, generator=g) * 2 - 1
    w = (torch.rand(27, c, c, generator=g) * 2 - 1) * 0.05
    gy = torch.rand(n, c, generator=g) * 2 - 1

    def run(x, w):
        out = x.new_zeros(n, c)
        for k, (i, o) in enumerate(pairs):
            if i.numel():
                out = out.index_add(0, o, x[i] @ w[k])
        return out

    if not backward:
        def fwd():
            with torch.no_grad():
                run(x, w)
        return fwd
    xg, wg = x.clone().requires_grad_(True), w.clone().requires_grad_(True)

    def fwd_bwd():
        xg.grad = wg.grad = None
        run(xg, wg).backward(gy)
    return fwd_bwd


def _cloud(clouds, train):
    coords = _batch(clouds)
    feats = torch.ones(coords.shape[0], 1)
    cfg = ref.Config()
    P = ref.det_params(cfg, dtype=torch.float32)
    if train:
        for k, v in P.items():
            if "running" not in k:
                v.requires_grad_(True)

    def step():
        if train:
            for v in P.values():
                v.grad = None
            ref.forward(P, coords, feats, cfg, training=True).sum().backward()
        else:
            with torch.no_grad():
                ref.forward(P, coords, feats, cfg, training=False)
    return step


def _maps(clouds):
    coords = _batch(clouds)

    def step():
        m = ref.Manager(coords)
        m.kernel_map(1, 1, 5, False)
        s = 1
        for _ in range(4):
            t = m.strided(s, 2)
            m.kernel_map(s, t, 2, False)
            m.kernel_map(t, t, 3, False)
            s = t
        m.kernel_map(16, 8, 2, True)
        m.kernel_map(8, 4, 2, True)
    return step


def rows(threads):
    b = "bench_sparse"
    return [
        {"name": "sparse kernel map 4096 k3", "bench": b, "filter": "^BM_SparseKernelMap/4096/real_time$",
         "torch": _kernel_map(4096)},
        {"name": "sparse conv fwd 4096 64->64 k3", "bench": b, "filter": "^BM_SparseConvFwd/4096/64/real_time$",
         "torch": _conv(4096, 64, False)},
        {"name": "sparse conv fwd+bwd 4096 64->64 k3", "bench": b,
         "filter": "^BM_SparseConvFwdBwd/4096/64/real_time$", "torch": _conv(4096, 64, True)},
        {"name": "sparse conv fwd+bwd 4096 32->32 k3", "bench": b,
         "filter": "^BM_SparseConvFwdBwd/4096/32/real_time$", "torch": _conv(4096, 32, True)},
        {"name": "sparse cloud maps 16x4096", "bench": b, "filter": "^BM_CloudMaps/16/real_time$",
         "torch": _maps(16)},
        {"name": "sparse cloud branch fwd 16x4096", "bench": b, "filter": "^BM_CloudFwd/16/real_time$",
         "torch": _cloud(16, False)},
        {"name": "sparse cloud branch fwd+bwd 16x4096", "bench": b, "filter": "^BM_CloudFwdBwd/16/real_time$",
         "torch": _cloud(16, True)},
    ]
