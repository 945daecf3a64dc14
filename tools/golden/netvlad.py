"""Golden values for the NetVLAD layer (tests/layers/netvlad.test.cpp).

Run with /usr/bin/python3 (Debian's torch 1.13). Writes tests/golden/netvlad.safetensors.
The torch module below computes NetVLAD the way OpenPlaceRecognition's
opr.modules.netvlad.NetVLAD does (same parameters and state-dict names: conv.weight,
conv.bias with vladv2, centroids, out_projection.*), written here independently and
vectorised (OPR loops over the clusters; the sums are the same):
  optional input L2 normalisation over channels, soft assignment softmax(conv1x1(x))
  over the clusters, residuals sum_p a (x - c_k), intra-normalisation, flatten, L2,
  out_projection Linear(K*C -> C) (here optional, to test the bare VLAD vector too).
Each case stores, like tools/golden/layers.py, "<case>:x, R, y, dx, p:<name>, g:<name>"
(float64; loss = sum(y * R)).
"""
import os
import sys

import torch
from torch import nn
from torch.nn import functional as F

sys.path.insert(0, os.path.dirname(__file__))
import st  # noqa: E402

torch.manual_seed(14)
torch.set_default_dtype(torch.float64)


class NetVLAD(nn.Module):
    def __init__(self, num_clusters, dim, normalize_input=True, vladv2=False, projection=True):
        super().__init__()
        self.num_clusters, self.dim, self.normalize_input = num_clusters, dim, normalize_input
        self.conv = nn.Conv2d(dim, num_clusters, kernel_size=(1, 1), bias=vladv2)
        self.centroids = nn.Parameter(torch.rand(num_clusters, dim))
        self.out_projection = nn.Linear(num_clusters * dim, dim) if projection else None

    def forward(self, x):
        n, c = x.shape[:2]
        if self.normalize_input:
            x = F.normalize(x, p=2, dim=1)
        a = F.softmax(self.conv(x).view(n, self.num_clusters, -1), dim=1)       # [N, K, P]
        xf = x.view(n, c, -1)                                                  # [N, C, P]
        resid = xf.unsqueeze(1) - self.centroids.unsqueeze(0).unsqueeze(-1)    # [N, K, C, P]
        vlad = (resid * a.unsqueeze(2)).sum(dim=-1)                            # [N, K, C]
        vlad = F.normalize(vlad, p=2, dim=2)
        vlad = F.normalize(vlad.reshape(n, -1), p=2, dim=1)
        return self.out_projection(vlad) if self.out_projection is not None else vlad


out, meta = {}, {}


def run(name, module, x):
    state = {k: v.detach().clone() for k, v in module.state_dict().items()}
    x = x.clone().requires_grad_(True)
    y = module(x)
    R = torch.rand(y.shape) * 2 - 1
    (y * R).sum().backward()
    out[f"{name}:x"], out[f"{name}:R"], out[f"{name}:y"] = x.detach(), R, y.detach()
    out[f"{name}:dx"] = x.grad.detach()
    for k, v in state.items():
        out[f"{name}:p:{k}"] = v
    for k, p in module.named_parameters():
        out[f"{name}:g:{k}"] = p.grad.detach()
    meta[f"keys:{name}"] = "\n".join(state.keys())


def rand(*shape, lo=-1.0, hi=1.0):
    return torch.rand(shape) * (hi - lo) + lo


# OPR's defaults (input normalisation, no conv bias, projection) on C = 8, K = 4
run("netvlad", NetVLAD(4, 8), rand(2, 8, 5, 6))
# vladv2 (conv bias), raw input, the bare [N, K*C] VLAD vector; non-square map
run("netvlad_v2_noproj", NetVLAD(3, 6, normalize_input=False, vladv2=True, projection=False), rand(3, 6, 2, 7))
# one spatial location (a 1x1 map: the assignment still sums to one over clusters)
run("netvlad_1x1", NetVLAD(5, 4), rand(2, 4, 1, 1))

path = os.path.join(os.path.dirname(__file__), "..", "..", "tests", "golden", "netvlad.safetensors")
st.save(path, out, meta)
print("wrote", os.path.normpath(path), len(out), "tensors")
