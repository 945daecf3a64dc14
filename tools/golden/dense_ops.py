"""Golden values for the dense ops (activation, softmax, gem, shape, layer_norm, bmm, reduce, rot90, maximum).

Run with /usr/bin/python3 (Debian's torch 1.13):
    /usr/bin/python3 tools/golden/dense_ops.py tests/golden/dense_ops.safetensors
For each case "<case>" it stores float32 tensors:
    <case>.in<k>   inputs (and <case>.p for GeM's exponent)
    <case>.out<k>  forward outputs (PyTorch, float32)
    <case>.gout<k> the fixed upstream gradient for output k
    <case>.gin<k>  d(sum_k <out_k, gout_k>) / d in<k>  (and <case>.gp for GeM's p)
Read by tests/ops/*.test.cpp. Dropout has no golden values: torch's RNG stream cannot be matched.
"""
import os
import sys

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import st  # noqa: E402

torch.manual_seed(0)
gen = np.random.default_rng(1234)
out = {}


def uni(shape, lo=-1.0, hi=1.0):
    return torch.tensor(gen.uniform(lo, hi, size=shape).astype(np.float32))


def case(name, inputs, fn, extra=None):
    """inputs: list of float32 tensors; fn(*leaves) -> tensor or list of tensors."""
    leaves = [t.clone().requires_grad_(True) for t in inputs]
    extra_leaves = {k: v.clone().requires_grad_(True) for k, v in (extra or {}).items()}
    res = fn(*leaves, **extra_leaves)
    outs = list(res) if isinstance(res, (list, tuple)) else [res]
    gouts = [uni(tuple(o.shape)) for o in outs]
    total = sum((o * g).sum() for o, g in zip(outs, gouts))
    total.backward()
    for k, t in enumerate(inputs):
        out[f"{name}.in{k}"] = t
        out[f"{name}.gin{k}"] = leaves[k].grad
    for k, v in (extra or {}).items():
        out[f"{name}.{k}"] = v
        out[f"{name}.g{k}"] = extra_leaves[k].grad
    for k, (o, g) in enumerate(zip(outs, gouts)):
        out[f"{name}.out{k}"] = o.detach()
        out[f"{name}.gout{k}"] = g


def away_from_zero(shape, lo, hi, gap=0.05):
    x = uni(shape, lo, hi)
    return torch.where(x.abs() < gap, torch.full_like(x, 0.3), x)


# activations
case("relu", [away_from_zero((3, 5, 7), -1, 1)], torch.relu)
case("gelu", [uni((4, 9), -4, 4)], lambda x: torch.nn.functional.gelu(x))
case("sigmoid", [uni((4, 9), -8, 8)], torch.sigmoid)

# softmax
case("softmax_last", [uni((3, 4, 7), -3, 3)], lambda x: torch.softmax(x, -1))
case("softmax_mid", [uni((3, 4, 7), -3, 3)], lambda x: torch.softmax(x, 1))
case("softmax_first", [uni((5, 6), -3, 3)], lambda x: torch.softmax(x, 0))


# GeM, as OPR's GeM module: clamp(min=eps).pow(p) -> avg_pool2d over HxW -> pow(1/p)
def gem(x, p, eps=1e-6):
    return torch.nn.functional.avg_pool2d(x.clamp(min=eps).pow(p), (x.size(-2), x.size(-1))).pow(1.0 / p).flatten(1)


def gem1d(x, p, eps=1e-6):
    return x.clamp(min=eps).pow(p).mean(dim=-1).pow(1.0 / p)


def gem_input(shape):
    x = uni(shape, -0.5, 2.0)
    return torch.where((x - 1e-6).abs() < 0.02, torch.full_like(x, 0.5), x)


case("gem_p3", [gem_input((2, 3, 5, 7))], lambda x, p: gem(x, p), {"p": torch.tensor([3.0])})
case("gem_p23", [gem_input((3, 4, 6, 5))], lambda x, p: gem(x, p), {"p": torch.tensor([2.3])})
case("gem1d", [gem_input((3, 4, 5))], lambda x, p: gem1d(x, p), {"p": torch.tensor([3.0])})

# shape ops
case("concat_1", [uni((2, 3, 4)), uni((2, 5, 4))], lambda a, b: torch.cat([a, b], 1))
case("concat_last", [uni((2, 3, 4)), uni((2, 3, 1)), uni((2, 3, 2))], lambda a, b, c: torch.cat([a, b, c], -1))
case("stack_1", [uni((2, 3)), uni((2, 3)), uni((2, 3))], lambda a, b, c: torch.stack([a, b, c], 1))
case("stack_last", [uni((2, 3)), uni((2, 3))], lambda a, b: torch.stack([a, b], -1))
case("split_1", [uni((2, 9, 3))], lambda x: torch.split(x, [2, 3, 4], 1))
case("transpose_1_3", [uni((2, 3, 4, 5))], lambda x: x.transpose(1, 3).contiguous())
case("transpose_0_last", [uni((3, 4, 5))], lambda x: x.transpose(0, -1).contiguous())

# layer_norm over the last dim
case("layer_norm", [uni((3, 4, 10), -2, 2), uni((10,), 0.5, 1.5), uni((10,))],
     lambda x, w, b: torch.nn.functional.layer_norm(x, (10,), w, b, 1e-5))

# bmm
case("bmm", [uni((3, 4, 5)), uni((3, 5, 6))], torch.bmm)

# reductions
case("sum_1", [uni((3, 4, 5))], lambda x: x.sum(1))
case("mean_last", [uni((3, 4, 5))], lambda x: x.mean(-1))
case("mean_0", [uni((3, 4, 5))], lambda x: x.mean(0))

# quarter turns of the last two dims, and the elementwise maximum of a list (compose/rotation_max.hpp)
case("rot90_1", [uni((2, 3, 4, 5))], lambda x: torch.rot90(x, 1, (-2, -1)))
case("rot90_2", [uni((3, 4, 5))], lambda x: torch.rot90(x, 2, (-2, -1)))
case("rot90_m1", [uni((2, 2, 5, 5))], lambda x: torch.rot90(x, -1, (-2, -1)))
case("maximum_3", [uni((2, 3, 4)), uni((2, 3, 4)), uni((2, 3, 4))], lambda a, b, c: torch.stack([a, b, c]).max(0).values)

st.save(sys.argv[1] if len(sys.argv) > 1 else "tests/golden/dense_ops.safetensors", out,
        {"generator": "tools/golden/dense_ops.py", "torch": torch.__version__})
print(len(out), "tensors")
