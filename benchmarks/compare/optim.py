"""compare_torch.py rows for optimizer steps (bench_optim): torch.optim.Adam with
MSSPlace's settings (lr 1e-3, weight_decay 1e-4) and SGD with momentum, on the same
tensor counts and sizes as the BM_* cases of benchmarks/bench_optim.cpp."""
import torch


def _step(make, tensors, elems):
    ps = [torch.nn.Parameter(torch.rand(elems) * 2 - 1) for _ in range(tensors)]
    for p in ps:
        p.grad = (torch.rand(elems) * 2 - 1) * 1e-2
    opt = make(ps)

    def step():
        opt.step()
    return step


def rows(threads):
    adam = lambda ps: torch.optim.Adam(ps, lr=1e-3, weight_decay=1e-4)  # noqa: E731
    sgd = lambda ps: torch.optim.SGD(ps, lr=1e-3, momentum=0.9, weight_decay=1e-4)  # noqa: E731
    return [
        {"name": "adam step 1x2848577", "bench": "bench_optim", "filter": "^BM_AdamStep/1/2848577/real_time$",
         "torch": _step(adam, 1, 2848577)},
        {"name": "adam step 64x44509", "bench": "bench_optim", "filter": "^BM_AdamStep/64/44509/real_time$",
         "torch": _step(adam, 64, 44509)},
        {"name": "sgd momentum step 64x44509", "bench": "bench_optim",
         "filter": "^BM_SgdMomentumStep/64/44509/real_time$", "torch": _step(sgd, 64, 44509)},
    ]
