"""Golden values for optim/{adam,sgd,schedule}.hpp (tests/optim/*.test.cpp).

Run with /usr/bin/python3 (torch 1.13). Two float64 parameters "w" [3, 4] and
"b" [4] get fixed gradients g<step>:<name> for 3 steps; after each step we store
the parameters, for several optimizer settings, plus Adam's final moments and
MultiStepLR's learning rates for 70 epochs. Writes tests/golden/optim.safetensors.
"""
import os
import sys

import torch

sys.path.insert(0, os.path.dirname(__file__))
import st  # noqa: E402

torch.manual_seed(0)
torch.set_default_dtype(torch.float64)
out = {}
w0 = torch.rand(3, 4) * 2 - 1
b0 = torch.rand(4) * 2 - 1
out["w0"], out["b0"] = w0, b0
grads = []
for s in range(3):
    g = {"w": torch.rand(3, 4) * 2 - 1, "b": torch.rand(4) * 2 - 1}
    grads.append(g)
    for k, v in g.items():
        out[f"g{s}:{k}"] = v

configs = {
    "adam": lambda ps: torch.optim.Adam(ps, lr=1e-2),
    "adam_wd": lambda ps: torch.optim.Adam(ps, lr=1e-3, betas=(0.8, 0.99), eps=1e-6, weight_decay=1e-1),
    "sgd": lambda ps: torch.optim.SGD(ps, lr=0.1),
    "sgd_momentum": lambda ps: torch.optim.SGD(ps, lr=0.1, momentum=0.9, dampening=0.1, weight_decay=1e-2),
    "sgd_nesterov": lambda ps: torch.optim.SGD(ps, lr=0.05, momentum=0.8, nesterov=True),
}
for name, make in configs.items():
    w = torch.nn.Parameter(w0.clone())
    b = torch.nn.Parameter(b0.clone())
    opt = make([w, b])
    for s in range(3):
        w.grad = grads[s]["w"].clone()
        b.grad = grads[s]["b"].clone()
        opt.step()
        out[f"{name}:step{s}:w"] = w.detach().clone()
        out[f"{name}:step{s}:b"] = b.detach().clone()
    if name.startswith("adam"):
        out[f"{name}:w.exp_avg"] = opt.state[w]["exp_avg"]
        out[f"{name}:w.exp_avg_sq"] = opt.state[w]["exp_avg_sq"]

p = torch.nn.Parameter(torch.zeros(1))
opt = torch.optim.Adam([p], lr=1e-3)
sched = torch.optim.lr_scheduler.MultiStepLR(opt, milestones=[40, 60], gamma=0.1)
lrs = []
for epoch in range(70):
    lrs.append(opt.param_groups[0]["lr"])
    opt.step()
    sched.step()
out["multistep:lr"] = torch.tensor(lrs)

path = os.path.join(os.path.dirname(__file__), "..", "..", "tests", "golden", "optim.safetensors")
st.save(path, out)
print(f"wrote {len(out)} tensors to {os.path.normpath(path)} ({os.path.getsize(path)} bytes)")
