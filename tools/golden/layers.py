"""Golden values for the dense layers (tests/layers/*.test.cpp, tests/compose/*.test.cpp).

Run with /usr/bin/python3 (Debian's torch 1.13). Writes tests/golden/layers.safetensors.
Every case runs a torch module in float64 on a fixed input, contracts the output
with a fixed random tensor R (loss = sum(y * R), i.e. backward seeded with R)
and stores, under "<case>:<what>":
  x, R, y, dx            input, seed gradient, output, input gradient
  p:<name>               every state-dict entry before the forward (weights and buffers)
  g:<name>               gradient of every trainable parameter
  b:<name>               buffers after the forward (BatchNorm running statistics)
The C++ side copies p:* into its layer by state-dict name, so both run the
same weights. Metadata "keys:<module>" holds torch state_dict key lists
(newline separated) for name checks of composites.
"""
import os
import sys
from collections import OrderedDict

import torch
from torch import nn
import torchvision

sys.path.insert(0, os.path.dirname(__file__))
import st  # noqa: E402

torch.manual_seed(0)
torch.set_default_dtype(torch.float64)
out = {}
meta = {}


def run(name, module, x, train=True):
    module.train(train)
    state = {k: v.detach().clone() for k, v in module.state_dict().items()}
    x = x.clone().requires_grad_(True)
    y = module(x)
    R = torch.rand(y.shape) * 2 - 1
    (y * R).sum().backward()
    out[f"{name}:x"] = x.detach()
    out[f"{name}:R"] = R
    out[f"{name}:y"] = y.detach()
    out[f"{name}:dx"] = x.grad.detach()
    for k, v in state.items():
        out[f"{name}:p:{k}"] = v.double() if v.dtype == torch.int64 else v
    for k, p in module.named_parameters():
        out[f"{name}:g:{k}"] = p.grad.detach().clone()  # a later run of the same module adds to .grad
    for k, b in module.named_buffers():
        out[f"{name}:b:{k}"] = b.detach().double()


def randomize(module):
    """Non-trivial affine / running statistics so BatchNorm and LayerNorm tests see them."""
    with torch.no_grad():
        for n, p in module.named_parameters():
            if n.endswith("weight") and p.dim() == 1:
                p.uniform_(0.5, 1.5)
            elif n.endswith("bias") and p.dim() == 1:
                p.uniform_(-0.5, 0.5)
        for n, b in module.named_buffers():
            if n.endswith("running_mean"):
                b.uniform_(-0.3, 0.3)
            elif n.endswith("running_var"):
                b.uniform_(0.5, 2.0)
    return module


def rand(*shape, lo=-1.0, hi=1.0):
    return torch.rand(shape) * (hi - lo) + lo


# ---- single layers ---------------------------------------------------------
run("linear", nn.Linear(5, 3), rand(4, 5))
run("linear_nobias", nn.Linear(5, 3, bias=False), rand(4, 5))
run("conv3x3", nn.Conv2d(3, 4, 3, stride=1, padding=1, bias=False), rand(2, 3, 7, 6))
run("conv3x3_s2_bias", nn.Conv2d(3, 4, 3, stride=2, padding=1, bias=True), rand(2, 3, 7, 6))
run("conv7x7_s2", nn.Conv2d(2, 3, 7, stride=2, padding=3, bias=False), rand(1, 2, 11, 9))
run("bn2d_train", randomize(nn.BatchNorm2d(4)), rand(3, 4, 5, 5) * 2 + 0.3)
run("bn2d_eval", randomize(nn.BatchNorm2d(4)), rand(3, 4, 5, 5) * 2 + 0.3, train=False)
run("bn1d_train", randomize(nn.BatchNorm1d(6, momentum=0.2, eps=1e-3)), rand(8, 6) * 3)
run("bn1d_eval", randomize(nn.BatchNorm1d(6)), rand(8, 6) * 3, train=False)
run("relu", nn.ReLU(), rand(3, 7))
run("gelu", nn.GELU(), rand(3, 7) * 3)
run("sigmoid", nn.Sigmoid(), rand(3, 7) * 3)
run("maxpool", nn.MaxPool2d(3, stride=2, padding=1), rand(2, 3, 9, 8))
run("layer_norm", randomize(nn.LayerNorm(6)), rand(4, 3, 6) * 2)


class GeM(nn.Module):
    """OPR src/opr/modules/gem.py semantics: p = Parameter(ones(1) * 3), clamp(min=eps)."""

    def __init__(self, p=3.0, eps=1e-6):
        super().__init__()
        self.p = nn.Parameter(torch.ones(1) * p)
        self.eps = eps

    def forward(self, x):
        return x.clamp(min=self.eps).pow(self.p).mean(dim=(-2, -1)).pow(1.0 / self.p)


x = rand(2, 4, 5, 6, lo=0.05, hi=2.0)
x[0, 0, 0, :3] = -0.5  # exercises the clamp
run("gem", GeM(), x)


class MLP(nn.Module):
    """OPR src/opr/modules/mlp.py names: fc1, act, drop1, fc2, drop2."""

    def __init__(self, i, h, o, drop):
        super().__init__()
        self.fc1 = nn.Linear(i, h)
        self.act = nn.GELU()
        self.drop1 = nn.Dropout(drop)
        self.fc2 = nn.Linear(h, o)
        self.drop2 = nn.Dropout(drop)

    def forward(self, x):
        return self.drop2(self.fc2(self.drop1(self.act(self.fc1(x)))))


run("mlp", MLP(6, 6, 4, 0.5), rand(5, 6) * 2, train=False)  # eval: dropout is the identity
meta["keys:mlp"] = "\n".join(MLP(6, 6, 4, 0.5).state_dict().keys())


class SelfAttention(nn.Module):
    """OPR src/opr/modules/self_attention.py (single head), generalised to H heads
    exactly as the C++ layer does: split q, k, v columns into H blocks, scale 1/sqrt(E/H)."""

    def __init__(self, e, heads=1, bias=False):
        super().__init__()
        self.e, self.h = e, heads
        self.to_v = nn.Linear(e, e, bias=bias)
        self.to_k = nn.Linear(e, e, bias=bias)
        self.to_q = nn.Linear(e, e, bias=bias)

    def forward(self, x):
        B, n, E = x.shape
        H, d = self.h, E // self.h

        def split(t):
            return t.reshape(B, n, H, d).transpose(1, 2).reshape(B * H, n, d)

        v, k, q = split(self.to_v(x)), split(self.to_k(x)), split(self.to_q(x))
        a = torch.softmax(torch.bmm(q, k.transpose(1, 2)) / d ** 0.5, dim=2)
        o = torch.bmm(a, v)
        return o.reshape(B, H, n, d).transpose(1, 2).reshape(B, n, E)


run("self_attention", SelfAttention(8), rand(2, 3, 8))
run("self_attention_h2", SelfAttention(8, heads=2, bias=True), rand(2, 4, 8))
meta["keys:self_attention"] = "\n".join(SelfAttention(8).state_dict().keys())

# ---- composites --------------------------------------------------------------
BasicBlock = torchvision.models.resnet.BasicBlock
block = BasicBlock(4, 8, stride=2, downsample=nn.Sequential(nn.Conv2d(4, 8, 1, stride=2, bias=False),
                                                            nn.BatchNorm2d(8)))
run("basic_block", randomize(block), rand(2, 4, 6, 5))
meta["keys:basic_block"] = "\n".join(block.state_dict().keys())



class RotationMaxBlock(BasicBlock):
    """RotationMax<DownBlock> (compose/rotation_max.hpp): the block over R quarter-turn steps of the
    input as one batch (batch-norm statistics over all), each output turned back, the maximum."""

    def __init__(self, rotations, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.rotations = rotations

    def forward(self, x):
        s, B = 4 // self.rotations, x.shape[0]
        y = super().forward(torch.cat([torch.rot90(x, r * s, (-2, -1)) for r in range(self.rotations)], 0))
        back = [torch.rot90(y[r * B:(r + 1) * B], -r * s, (-2, -1)) for r in range(self.rotations)]
        return torch.stack(back).max(0).values


for R, shape in ((4, (2, 2, 7, 7)), (2, (2, 2, 6, 5))):
    rm = RotationMaxBlock(R, 2, 4, stride=2, downsample=nn.Sequential(nn.Conv2d(2, 4, 1, stride=2, bias=False),
                                                                      nn.BatchNorm2d(4)))
    run(f"rotation_max_{R}", randomize(rm), rand(*shape))
    rm.zero_grad(set_to_none=True)  # the eval case's gradients alone
    run(f"rotation_max_{R}_eval", rm, rand(*shape), train=False)


class CircularWrapBlock(BasicBlock):
    """CircularWrap<DownBlock> (compose/circular_wrap.hpp): the last `wrap` columns put before the
    input and the first `wrap` after it, the block, then the output columns of the margins cut off."""

    def __init__(self, wrap, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.wrap = wrap

    def forward(self, x):
        k = self.wrap
        xw = torch.cat([x[..., x.shape[-1] - k:], x, x[..., :k]], -1)
        y = super().forward(xw)
        c = k * y.shape[-1] // xw.shape[-1]
        return y[..., c:y.shape[-1] - c]


cw = CircularWrapBlock(2, 2, 4, stride=2, downsample=nn.Sequential(nn.Conv2d(2, 4, 1, stride=2, bias=False),
                                                                   nn.BatchNorm2d(4)))
run("circular_wrap_2", randomize(cw), rand(2, 2, 5, 8))
cw.zero_grad(set_to_none=True)
run("circular_wrap_2_eval", cw, rand(2, 2, 5, 8), train=False)

r18 = torchvision.models.resnet18()
stem = nn.Sequential(OrderedDict([("conv1", r18.conv1), ("bn1", r18.bn1), ("relu", r18.relu),
                                  ("maxpool", r18.maxpool), ("layer1", r18.layer1), ("layer2", r18.layer2)]))
meta["keys:resnet18_to_layer2"] = "\n".join(stem.state_dict().keys())
meta["count:resnet18_to_layer2"] = str(sum(p.numel() for p in stem.parameters()))

seq = nn.Sequential(nn.Linear(4, 8), nn.ReLU(), nn.Dropout(0.1), nn.Linear(8, 2, bias=False))
meta["keys:sequential_mlp"] = "\n".join(seq.state_dict().keys())

path = os.path.join(os.path.dirname(__file__), "..", "..", "tests", "golden", "layers.safetensors")
st.save(path, out, metadata=meta)
print(f"wrote {len(out)} tensors to {os.path.normpath(path)} ({os.path.getsize(path)} bytes)")
