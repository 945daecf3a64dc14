#!/usr/bin/python3
"""Golden values for mssplace::TextModel (tests/models/text_model.test.cpp).

Builds MSSPlace's TextModel(model=OPR MLP(128, 128, 128, drop=0.5), fusion=Add) in
PyTorch (the same module structure, so state-dict names are the real ones),
runs it in eval mode on two cameras, B = 3, and backpropagates sum(out * R).
Writes tests/golden/text_model.safetensors:
  model.fc1.weight/bias, model.fc2.weight/bias   the weights (state-dict names)
  texts_a, texts_b [3, 128]   inputs,  seed [3, 128] = R,  final_descriptor [3, 128]
  grad.<param name>, grad.texts_a, grad.texts_b
Run: /usr/bin/python3 tools/golden/text_model.py
"""
import os
import sys

import torch
from torch import nn

sys.path.insert(0, os.path.dirname(__file__))
import st  # noqa: E402


class MLP(nn.Module):  # OPR src/opr/modules/mlp.py structure
    def __init__(self, i, h, o, drop):
        super().__init__()
        self.fc1 = nn.Linear(i, h)
        self.act = nn.GELU()
        self.drop1 = nn.Dropout(drop)
        self.fc2 = nn.Linear(h, o)
        self.drop2 = nn.Dropout(drop)

    def forward(self, x):
        return self.drop2(self.fc2(self.drop1(self.act(self.fc1(x)))))


class TextModel(nn.Module):  # MSSPlace src/mssplace/models.py structure, Add fusion
    def __init__(self, model):
        super().__init__()
        self.model = model

    def forward(self, batch):
        outs = [self.model(v) for k, v in batch.items() if k.startswith("texts_")]
        return sum(outs[1:], outs[0])


def main():
    torch.manual_seed(7)
    m = TextModel(MLP(128, 128, 128, 0.5)).eval()
    assert sum(p.numel() for p in m.parameters()) == 33024
    a = torch.randn(3, 128, requires_grad=True)
    b = torch.randn(3, 128, requires_grad=True)
    r = torch.randn(3, 128)
    out = m({"texts_a": a, "texts_b": b})
    (out * r).sum().backward()
    t = {k: v.detach() for k, v in m.state_dict().items()}
    t.update({"texts_a": a.detach(), "texts_b": b.detach(), "seed": r, "final_descriptor": out.detach()})
    for k, p in m.named_parameters():
        t["grad." + k] = p.grad
    t["grad.texts_a"], t["grad.texts_b"] = a.grad, b.grad
    path = os.path.join(os.path.dirname(__file__), "..", "..", "tests", "golden", "text_model.safetensors")
    st.save(path, t, {"generator": "tools/golden/text_model.py", "torch": torch.__version__})
    print("wrote", path, sorted(t))


if __name__ == "__main__":
    main()
