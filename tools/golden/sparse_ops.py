"""Golden values for the sparse convolution ops (tests/sparse/sparse_conv.test.cpp).

There is no MinkowskiEngine here, so "correct" is the dense reference of
mssplace-reference.md §6.8: per sample, shift the coordinates by 32 (a multiple
of every stride used), scatter the features into a dense grid (axes x, y, z),
run torch conv3d / conv_transpose3d on the sub-grid of spacing s, and read the
result at the sparse output sites. Three samples of different sizes, coordinates
in [-7, 6] (negative half the time), rows shuffled so samples are interleaved.
Double precision. Run: /usr/bin/python3 tools/golden/sparse_ops.py
"""
import os
import sys

import numpy as np
import torch
import torch.nn.functional as F

sys.path.insert(0, os.path.dirname(__file__))
import st  # noqa: E402

SHIFT = 32
G = 48  # dense grid extent (coordinates + SHIFT lie in [25, 38])


def dense_weight(w, K):
    """ME kernel (K^3, Cin, Cout) -> conv3d weight (Cout, Cin, K, K, K), W_d[o,i,a,b,c] = W[a+Kb+K^2c][i,o]."""
    V, cin, cout = w.shape
    wd = torch.zeros(cout, cin, K, K, K, dtype=torch.float64)
    for c in range(K):
        for b in range(K):
            for a in range(K):
                wd[:, :, a, b, c] = w[a + K * b + K * K * c].T
    return wd


def scatter(coords, feats, s, b):
    """Dense grid [C, G/s, G/s, G/s] of sample b from sites at stride s."""
    C = feats.shape[1]
    n = G // s
    x = torch.zeros(C, n, n, n, dtype=torch.float64)
    for r in range(coords.shape[0]):
        if coords[r, 0] != b:
            continue
        i, j, k = [(int(v) + SHIFT) // s for v in coords[r, 1:]]
        x[:, i, j, k] = feats[r]
    return x


def gather(grid, coords, s, b_rows):
    out = torch.zeros(coords.shape[0], grid.shape[0], dtype=torch.float64)
    for r in b_rows:
        i, j, k = [(int(v) + SHIFT) // s for v in coords[r, 1:]]
        out[r] = grid[:, i, j, k]
    return out


def conv_same(coords, feats, w, K, s, B):
    """Stride-1 conv at tensor stride s, evaluated at the input sites."""
    out = torch.zeros(coords.shape[0], w.shape[2], dtype=torch.float64)
    wd = dense_weight(w, K)
    for b in range(B):
        y = F.conv3d(scatter(coords, feats, s, b)[None], wd, padding=K // 2)[0]
        rows = [r for r in range(coords.shape[0]) if coords[r, 0] == b]
        out[rows] = gather(y, coords, s, rows)[rows]
    return out


def down_sites(coords, s2):
    c = coords.copy()
    c[:, 1:] = np.floor_divide(c[:, 1:], s2) * s2
    return np.unique(c, axis=0)


def conv_down(coords, feats, w, s, B):
    """k2 s2 conv from tensor stride s; returns (sorted output coords, features)."""
    oc = down_sites(coords, 2 * s)
    out = torch.zeros(oc.shape[0], w.shape[2], dtype=torch.float64)
    wd = dense_weight(w, 2)
    for b in range(B):
        y = F.conv3d(scatter(coords, feats, s, b)[None], wd, stride=2)[0]
        rows = [r for r in range(oc.shape[0]) if oc[r, 0] == b]
        out[rows] = gather(y, oc, 2 * s, rows)[rows]
    return oc, out


def conv_up(coarse, cfeats, fine, w, s, B):
    """k2 s2 transposed conv from stride s onto the existing fine sites (stride s/2)."""
    V, cin, cout = w.shape
    wt = torch.zeros(cin, cout, 2, 2, 2, dtype=torch.float64)
    for c in range(2):
        for b in range(2):
            for a in range(2):
                wt[:, :, a, b, c] = w[a + 2 * b + 4 * c]
    out = torch.zeros(fine.shape[0], cout, dtype=torch.float64)
    for b in range(B):
        y = F.conv_transpose3d(scatter(coarse, cfeats, s, b)[None], wt, stride=2)[0]
        rows = [r for r in range(fine.shape[0]) if fine[r, 0] == b]
        out[rows] = gather(y, fine, s // 2, rows)[rows]
    return out


def main():
    rng = np.random.default_rng(20261212)
    B, sizes = 3, [70, 110, 45]
    rows = []
    for b, n in enumerate(sizes):
        cells = rng.choice(14 ** 3, size=n, replace=False)
        xyz = np.stack([cells % 14, (cells // 14) % 14, cells // 196], axis=1) - 7
        rows.append(np.concatenate([np.full((n, 1), b), xyz], axis=1))
    coords = np.concatenate(rows).astype(np.int32)
    coords = coords[rng.permutation(coords.shape[0])]
    N = coords.shape[0]
    feats = torch.tensor(rng.uniform(-1, 1, (N, 3)))
    w = {name: torch.tensor(rng.uniform(-0.5, 0.5, shape)) for name, shape in
         [("w_k3", (27, 3, 4)), ("w_k5", (125, 3, 4)), ("w_k2", (8, 3, 4)), ("w_k3b", (27, 4, 4)),
          ("w_t", (8, 4, 5)), ("w_k2b", (8, 4, 6))]}
    out = {"coords": coords, "feats": feats}
    out.update(w)
    out["out_k3"] = conv_same(coords, feats, w["w_k3"], 3, 1, B)
    out["out_k5"] = conv_same(coords, feats, w["w_k5"], 5, 1, B)
    dc, df = conv_down(coords, feats, w["w_k2"], 1, B)
    out["down_coords"], out["down_feats"] = dc.astype(np.int32), df
    out["down_k3"] = conv_same(dc, df, w["w_k3b"], 3, 2, B)
    out["up"] = conv_up(dc, df, coords, w["w_t"], 2, B)
    d2c, d2f = conv_down(dc, df, w["w_k2b"], 2, B)
    out["down2_coords"], out["down2_feats"] = d2c.astype(np.int32), d2f
    path = os.path.join(os.path.dirname(__file__), "..", "..", "tests", "golden", "sparse_ops.safetensors")
    st.save(path, out, metadata={"generator": "tools/golden/sparse_ops.py"})
    print("wrote", path, {k: tuple(v.shape) for k, v in out.items()})


if __name__ == "__main__":
    main()
