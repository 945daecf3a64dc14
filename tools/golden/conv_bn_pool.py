"""Golden values for ops::conv2d, ops::batch_norm and ops::max_pool2d (float32).

Each case stores its inputs, a random upstream gradient "gy", the forward output
"y" and the gradients torch.autograd gives ("dx", "dw", "db"); batch-norm train
cases also store the running statistics after the one step. Keys: "<case>.<name>".
Run: /usr/bin/python3 tools/golden/conv_bn_pool.py
"""
import os
import sys

import torch
import torch.nn.functional as F

sys.path.insert(0, os.path.dirname(__file__))
import st  # noqa: E402

torch.manual_seed(20261212)
out = {}


def put(case, **kw):
    for k, v in kw.items():
        out[f"{case}.{k}"] = v.detach().contiguous().float()


def conv_case(name, n, cin, h, w, cout, k, stride, pad, bias):
    x = torch.randn(n, cin, h, w, requires_grad=True)
    wt = (torch.randn(cout, cin, k, k) / (cin * k * k) ** 0.5).requires_grad_()
    b = torch.randn(cout, requires_grad=True) if bias else None
    y = F.conv2d(x, wt, b, stride=stride, padding=pad)
    gy = torch.randn_like(y)
    y.backward(gy)
    put(name, x=x, w=wt, y=y, gy=gy, dx=x.grad, dw=wt.grad)
    if bias:
        put(name, b=b, db=b.grad)


def bn_case(name, shape, train):
    c = shape[1]
    x = (torch.randn(*shape) * 2 + 0.5).requires_grad_()
    wt = (torch.rand(c) + 0.5).requires_grad_()
    b = torch.randn(c).requires_grad_()
    rm0 = torch.randn(c) * 0.1
    rv0 = torch.rand(c) + 0.5
    rm, rv = rm0.clone(), rv0.clone()
    y = F.batch_norm(x, rm, rv, wt, b, training=train, momentum=0.1, eps=1e-5)
    gy = torch.randn_like(y)
    y.backward(gy)
    put(name, x=x, w=wt, b=b, rm0=rm0, rv0=rv0, y=y, gy=gy, dx=x.grad, dw=wt.grad, db=b.grad, rm=rm, rv=rv)


def pool_case(name, shape, k, stride, pad):
    # A random permutation of distinct values: no ties inside a window.
    n = 1
    for d in shape:
        n *= d
    x = (torch.randperm(n).float() / n * 4 - 2).reshape(*shape).requires_grad_()
    y = F.max_pool2d(x, k, stride, pad)
    gy = torch.randn_like(y)
    y.backward(gy)
    put(name, x=x, y=y, gy=gy, dx=x.grad)


conv_case("conv_k3s1p1_bias", 2, 3, 9, 11, 4, 3, 1, 1, True)
conv_case("conv_k3s2p1_nobias", 2, 4, 9, 7, 5, 3, 2, 1, False)
conv_case("conv_k7s2p3_nobias", 2, 3, 17, 15, 8, 7, 2, 3, False)  # ResNet conv1 shape, odd size
conv_case("conv_k1s1p0_bias", 3, 6, 5, 7, 4, 1, 1, 0, True)      # lateral 1x1: plain GEMM path
conv_case("conv_k1s2p0_nobias", 2, 6, 9, 9, 8, 1, 2, 0, False)   # ResNet downsample
conv_case("conv_k3s1p0_bias", 1, 2, 6, 5, 3, 3, 1, 0, True)
bn_case("bn2d_train", (3, 4, 5, 7), True)
bn_case("bn2d_eval", (2, 3, 4, 5), False)
bn_case("bn1d_train", (9, 5), True)
bn_case("bn1d_eval", (6, 5), False)
pool_case("pool_k3s2p1", (2, 3, 9, 11), 3, 2, 1)
pool_case("pool_k2s2p0", (1, 2, 7, 8), 2, 2, 0)
pool_case("pool_k3s1p1", (1, 2, 6, 5), 3, 1, 1)

path = os.path.join(os.path.dirname(__file__), "..", "..", "tests", "golden", "conv_bn_pool.safetensors")
st.save(path, out, {"generator": "tools/golden/conv_bn_pool.py", "torch": torch.__version__})
print("wrote", os.path.normpath(path), len(out), "tensors")
