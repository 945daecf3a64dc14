"""Golden values for the batch-hard miner and the triplet margin loss.

Reimplements OpenPlaceRecognition's BatchHardTripletMiner + pytorch-metric-
learning's TripletMarginLoss(margin=0.2, swap=True, AvgNonZeroReducer) in plain
torch (pml is not packaged in Debian), following reference §8.2 exactly:
torch.cdist distances, masked max/min (first index on ties), torch.min swap.
Cases: a generic batch, ties (duplicate embeddings / equidistant negatives),
anchors without positives or negatives, and an all-zero-loss batch.
Run: /usr/bin/python3 tools/golden/triplet.py
"""
import os
import sys

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(__file__))
import st  # noqa: E402


def masks(pos):
    d = torch.cdist(pos, pos)
    return (d > 0) & (d < 10), d > 50


def mine(emb, pm, nm):
    dist = torch.cdist(emb.detach(), emb.detach())
    mp = dist.clone(); mp[~pm] = 0
    mn = dist.clone(); mn[~nm] = float("inf")
    _, pi = torch.max(mp, dim=1)
    _, ni = torch.min(mn, dim=1)
    keep = torch.where(pm.any(1) & nm.any(1))
    a = torch.arange(dist.size(0))[keep]
    return a, pi[keep], ni[keep]


def loss_fn(emb, a, p, n, margin=0.2):
    mat = torch.cdist(emb, emb)
    ap, an, pn = mat[a, p], mat[a, n], mat[p, n]
    an = torch.min(an, pn)
    l = torch.relu(ap - an + margin)
    nz = l > 0
    return (l[nz].mean() if nz.any() else l.sum() * 0), int(nz.sum())


def case(name, emb, pos, out):
    emb = emb.clone().requires_grad_(True)
    pm, nm = masks(pos)
    a, p, n = mine(emb, pm, nm)
    loss, nz = loss_fn(emb, a, p, n)
    loss.backward()
    out[f"{name}.emb"] = emb.detach().numpy().astype(np.float64)
    out[f"{name}.pos"] = pos.numpy().astype(np.float64)
    out[f"{name}.a"] = a.numpy().astype(np.int64)
    out[f"{name}.p"] = p.numpy().astype(np.int64)
    out[f"{name}.n"] = n.numpy().astype(np.int64)
    out[f"{name}.loss"] = np.array([loss.item()])
    out[f"{name}.non_zero"] = np.array([nz], dtype=np.int64)
    out[f"{name}.grad"] = emb.grad.numpy().astype(np.float64)


def main():
    g = torch.Generator().manual_seed(0)
    out = {}
    # generic: 6 places x 2 views, places 100 m apart, views 5 m apart
    pos = torch.tensor([[100.0 * (i // 2), 5.0 * (i % 2)] for i in range(12)], dtype=torch.float64)
    emb = torch.randn(12, 8, generator=g, dtype=torch.float64)
    case("generic", emb, pos, out)
    # ties: duplicated embeddings and places
    emb2 = emb.clone(); emb2[3] = emb2[1]; emb2[5] = emb2[1]
    case("ties", emb2, pos, out)
    # anchors without positives (isolated places) and without negatives (all near)
    pos3 = pos.clone(); pos3[10] = torch.tensor([1000.0, 1000.0]); pos3[11] = torch.tensor([2000.0, 0.0])
    case("dropped", emb, pos3, out)
    # all zero: well-separated embeddings per place
    emb4 = torch.zeros(12, 8, dtype=torch.float64)
    for i in range(12):
        emb4[i, i // 2] = 10.0
        emb4[i, 7] = 0.01 * (i % 2)
    case("zero", emb4, pos, out)
    st.save(os.path.join(os.path.dirname(__file__), "../../tests/golden/triplet.safetensors"), out)


if __name__ == "__main__":
    main()
