"""compare_torch.py rows for the dense ops (bench_ops): SGEMM, conv2d, batch_norm, max_pool2d, GeM.

Each torch callable does exactly the work of the matching BM_* case in benchmarks/bench_ops.cpp.
"""
import torch
import torch.nn.functional as F


def _sgemm(n):
    a, b = torch.randn(n, n), torch.randn(n, n)
    return lambda: torch.mm(a, b)


def _conv(c, h, w, k=3, pad=1, backward=True, batch=8):
    x = torch.randn(batch, c, h, w)
    wt = torch.randn(c, c, k, k) * 0.05
    if not backward:
        def fwd():
            with torch.no_grad():
                F.conv2d(x, wt, None, 1, pad)
        return fwd
    x.requires_grad_(True)
    wt.requires_grad_(True)

    def fwd_bwd():
        x.grad = None
        wt.grad = None
        y = F.conv2d(x, wt, None, 1, pad)
        y.backward(torch.ones_like(y))
    return fwd_bwd


def _bn(c, h, w):
    x = torch.randn(8, c, h, w, requires_grad=True)
    wt = torch.ones(c, requires_grad=True)
    b = torch.zeros(c, requires_grad=True)
    rm, rv = torch.zeros(c), torch.ones(c)
    g = torch.randn(8, c, h, w)

    def step():
        x.grad = wt.grad = b.grad = None
        F.batch_norm(x, rm, rv, wt, b, training=True, momentum=0.1, eps=1e-5).backward(g)
    return step


def _pool(c, h, w):
    x = torch.randn(8, c, h, w, requires_grad=True)

    def step():
        x.grad = None
        y = F.max_pool2d(x, 3, 2, 1)
        y.backward(torch.ones_like(y))
    return step


def _gem(c, h, w):
    x = torch.randn(8, c, h, w, requires_grad=True)
    p = torch.full((1,), 3.0, requires_grad=True)

    def step():
        x.grad = p.grad = None
        y = x.clamp(min=1e-6).pow(p).mean(dim=(2, 3)).pow(1.0 / p)  # MinkLoc/OPR GeM
        y.backward(torch.ones_like(y))
    return step


def rows(threads):
    r = []
    for n in (512, 1024, 2048):
        r.append({"name": f"sgemm {n}", "bench": "bench_ops", "filter": f"^BM_Sgemm/{n}$", "torch": _sgemm(n)})
    for c, h, w in ((64, 64, 80), (128, 32, 40), (256, 16, 20)):
        r.append({"name": f"conv2d 3x3 fwd {c}x{h}x{w} b8", "bench": "bench_ops",
                  "filter": f"^BM_Conv2dFwd/{c}/{h}/{w}$", "torch": _conv(c, h, w, backward=False)})
        r.append({"name": f"conv2d 3x3 fwd+bwd {c}x{h}x{w} b8", "bench": "bench_ops",
                  "filter": f"^BM_Conv2dFwdBwd/{c}/{h}/{w}$", "torch": _conv(c, h, w)})
    r.append({"name": "conv2d 1x1 fwd+bwd 256x14x20 b8", "bench": "bench_ops",
              "filter": "^BM_Conv2d1x1FwdBwd/256/14/20$", "torch": _conv(256, 14, 20, k=1, pad=0)})
    for c, h, w in ((64, 64, 80), (64, 32, 40)):
        r.append({"name": f"batch_norm train fwd+bwd {c}x{h}x{w} b8", "bench": "bench_ops",
                  "filter": f"^BM_BatchNormFwdBwd/{c}/{h}/{w}$", "torch": _bn(c, h, w)})
    for c, h, w in ((64, 112, 160), (64, 64, 80)):
        r.append({"name": f"max_pool2d 3x3s2 fwd+bwd {c}x{h}x{w} b8", "bench": "bench_ops",
                  "filter": f"^BM_MaxPool2dFwdBwd/{c}/{h}/{w}$", "torch": _pool(c, h, w)})
    r.append({"name": "gem fwd+bwd 256x14x20 b8", "bench": "bench_ops", "filter": "^BM_GeMFwdBwd/256/14/20$",
              "torch": _gem(256, 14, 20)})
    return r
