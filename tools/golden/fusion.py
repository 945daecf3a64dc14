"""Golden values for the fusion modules (run with /usr/bin/python3).

Reimplements OPR's fusion modules in plain torch (src/opr/modules/{fusion,gem,mlp,
self_attention}.py semantics, mssplace-reference.md §7), with small sizes, and writes
inputs, weights (in the nn.Sequential names the MSSPlace configs produce) and outputs to
tests/golden/fusion.safetensors:
  concat / add            three [2, 4] inputs
  gem                     GeMFusion, p = 2.5 (key gem.gem.p), inputs with negatives (clamped to 1e-6)
  mlp_full / mlp_half     Concat -> MLP(in 16, hidden 16, out 16 | 8), GELU, dropout 0
  sa_add / sa_concat      SelfAttention(embed 8) -> Add | Concat, three [2, 8] inputs
"""
import math
import os
import sys

import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import st  # noqa: E402


def gem1d(x, p, eps=1e-6):
    return x.clamp(min=eps).pow(p).mean(dim=-1).pow(1.0 / p)


def main():
    torch.manual_seed(0)
    out = {}
    xs = [torch.randn(2, 4, dtype=torch.float64) for _ in range(3)]
    for k, x in enumerate(xs):
        out[f"in4.{k}"] = x
    out["concat.out"] = torch.cat(xs, dim=1)
    out["add.out"] = torch.stack(xs, 0).sum(0)
    p = torch.tensor([2.5], dtype=torch.float64)
    out["gem.gem.p"] = p
    out["gem.out"] = gem1d(torch.stack(xs, dim=2), p)

    ys = [torch.randn(2, 8, dtype=torch.float64) for _ in range(2)]
    for k, y in enumerate(ys):
        out[f"in8.{k}"] = y
    cat = torch.cat(ys, dim=1)
    for name, o in (("mlp_full", 16), ("mlp_half", 8)):
        fc1 = torch.nn.Linear(16, 16).double()
        fc2 = torch.nn.Linear(16, o).double()
        for lname, lin in (("fc1", fc1), ("fc2", fc2)):
            out[f"{name}.1.{lname}.weight"] = lin.weight.detach()
            out[f"{name}.1.{lname}.bias"] = lin.bias.detach()
        with torch.no_grad():
            out[f"{name}.out"] = fc2(torch.nn.functional.gelu(fc1(cat)))

    zs = [torch.randn(2, 8, dtype=torch.float64) for _ in range(3)]
    for k, z in enumerate(zs):
        out[f"sa_in.{k}"] = z
    x = torch.stack(zs, dim=1)  # [B, n, E]
    wq, wk, wv = (torch.randn(8, 8, dtype=torch.float64) / math.sqrt(8) for _ in range(3))
    q, k_, v = x @ wq.T, x @ wk.T, x @ wv.T
    a = torch.softmax(q @ k_.transpose(1, 2) / math.sqrt(8), dim=-1)
    att = a @ v  # [B, n, E]
    parts = [att[:, i] for i in range(att.shape[1])]
    for name, res in (("sa_add", torch.stack(parts, 0).sum(0)), ("sa_concat", torch.cat(parts, dim=1))):
        out[f"{name}.0.to_q.weight"] = wq
        out[f"{name}.0.to_k.weight"] = wk
        out[f"{name}.0.to_v.weight"] = wv
        out[f"{name}.out"] = res
    path = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", "..", "tests", "golden",
                                         "fusion.safetensors"))
    st.save(path, out)
    print("wrote", path, os.path.getsize(path), "bytes")


if __name__ == "__main__":
    main()
