"""compare_torch.py rows for the smaller dense ops (bench_dense): GELU, softmax, bmm, layer_norm,
transpose, concat, GeM forward. Each torch callable does the work of the matching BM_* case in
benchmarks/bench_dense.cpp (forward, then backward with a ones gradient, on fresh leaves' grads).
"""
import torch
import torch.nn.functional as F


def _fwd_bwd(shape, f, extra=()):
    x = torch.randn(*shape, requires_grad=True)
    others = [torch.randn(*s, requires_grad=True) for s in extra]

    def step():
        x.grad = None
        for o in others:
            o.grad = None
        y = f(x, *others)
        y.backward(torch.ones_like(y))
    return step


def _gem_fwd(c, h, w):
    x = torch.randn(8, c, h, w)
    p = torch.full((1,), 3.0)

    def step():
        with torch.no_grad():
            x.clamp(min=1e-6).pow(p).mean(dim=(2, 3)).pow(1.0 / p)
    return step


def rows(threads):
    r = []
    for n, d in ((256, 512), (64, 4096)):
        r.append({"name": f"gelu fwd+bwd {n}x{d}", "bench": "bench_dense", "filter": f"^BM_GeluFwdBwd/{n}/{d}$",
                  "torch": _fwd_bwd((n, d), F.gelu)})
    for b, n, m in ((64, 64, 64), (8, 256, 256)):
        r.append({"name": f"softmax(-1) fwd+bwd {b}x{n}x{m}", "bench": "bench_dense",
                  "filter": f"^BM_SoftmaxFwdBwd/{b}/{n}/{m}$", "torch": _fwd_bwd((b, n, m), lambda x: torch.softmax(x, -1))})
    for b, n, d in ((64, 64, 256), (128, 4, 256)):
        r.append({"name": f"bmm fwd+bwd [{b},{n},{d}]x[{b},{d},{n}]", "bench": "bench_dense",
                  "filter": f"^BM_BmmFwdBwd/{b}/{n}/{d}$", "torch": _fwd_bwd((b, n, d), torch.bmm, [(b, d, n)])})
    r.append({"name": "layer_norm fwd+bwd 1024x256", "bench": "bench_dense", "filter": "^BM_LayerNormFwdBwd/1024/256$",
              "torch": _fwd_bwd((1024, 256), lambda x, w, b: F.layer_norm(x, (256,), w, b, 1e-5), [(256,), (256,)])})
    r.append({"name": "transpose(1,2) fwd+bwd 8x256x280", "bench": "bench_dense",
              "filter": "^BM_TransposeFwdBwd/8/256/280$",
              "torch": _fwd_bwd((8, 256, 280), lambda x: x.transpose(1, 2).contiguous())})
    r.append({"name": "concat(dim 1) fwd+bwd 2x[8,256,280]", "bench": "bench_dense",
              "filter": "^BM_ConcatFwdBwd/8/256/280$",
              "torch": _fwd_bwd((8, 256, 280), lambda x, o: torch.cat([x, o], 1), [(8, 256, 280)])})
    r.append({"name": "gem fwd (eval) 256x14x20 b8", "bench": "bench_dense", "filter": "^BM_GeMFwd/256/14/20$",
              "torch": _gem_fwd(256, 14, 20)})
    return r
