"""Smoke data of examples/describe_folder.cpp (run with /usr/bin/python3).

A small PyTorch image model (the example's `tiny` model: Conv-BN-ReLU blocks with max pooling,
GeM head; module names as nn.Sequential) with random weights and non-trivial BatchNorm running
statistics is saved as a .pth state dict and converted by tools/convert_checkpoint.py, exactly as
a user converts their own checkpoint. Three PNG images (two sizes) and PyTorch's float64
descriptors of them (eval mode, ImageNet normalisation as data/image_io.hpp) go next to it:
  tests/golden/describe_folder/weights.safetensors    converted state dict (backbone.*, head.p)
  tests/golden/describe_folder/images/*.png           the inputs
  tests/golden/describe_folder/reference.safetensors  final_descriptor [3, 64] F64, rows in file-name order
"""
import os
import subprocess
import sys
import tempfile

import numpy as np
import torch
from PIL import Image

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import st  # noqa: E402
from image_branch import GeM  # noqa: E402  (the same GeM head as the image-branch goldens)

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
OUT = os.path.join(ROOT, "tests", "golden", "describe_folder")
MEAN = np.array([0.485, 0.456, 0.406])
STD = np.array([0.229, 0.224, 0.225])


def block(cin, cout):
    return [torch.nn.Conv2d(cin, cout, 3, 1, 1, bias=False), torch.nn.BatchNorm2d(cout), torch.nn.ReLU()]


class TinyImageModel(torch.nn.Module):
    def __init__(self):
        super().__init__()
        self.backbone = torch.nn.Sequential(*block(3, 16), torch.nn.MaxPool2d(3, 2, 1), *block(16, 32),
                                            torch.nn.MaxPool2d(3, 2, 1), *block(32, 64))
        self.head = GeM()

    def forward(self, x):
        return self.head(self.backbone(x))


def main():
    torch.manual_seed(0)
    model = TinyImageModel()
    with torch.no_grad():
        for m in model.modules():
            if isinstance(m, torch.nn.BatchNorm2d):
                m.weight.uniform_(0.75, 1.25)
                m.bias.uniform_(-0.1, 0.3)
                m.running_mean.uniform_(-0.2, 0.2)
                m.running_var.uniform_(0.5, 1.5)
        model.head.p.fill_(2.7)
    model.eval()
    os.makedirs(os.path.join(OUT, "images"), exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        pth = os.path.join(tmp, "tiny.pth")
        torch.save(model.state_dict(), pth)
        subprocess.run([sys.executable, os.path.join(ROOT, "tools", "convert_checkpoint.py"), pth,
                        os.path.join(OUT, "weights.safetensors")], check=True)
    rng = np.random.default_rng(1)
    names, descs = [], []
    for k, (h, w) in enumerate([(48, 64), (48, 64), (37, 53)]):
        yy, xx = np.mgrid[0:h, 0:w]
        base = np.stack([np.sin(xx / (3 + k) + c) * np.cos(yy / (4 + c)) for c in range(3)], -1)
        px = np.clip(127.5 + 90 * base + rng.normal(0, 20, (h, w, 3)), 0, 255).astype(np.uint8)
        name = f"frame_{k:02d}.png"
        Image.fromarray(px, "RGB").save(os.path.join(OUT, "images", name))
        x = (px.astype(np.float64) / 255.0 - MEAN) / STD
        x = torch.from_numpy(x.transpose(2, 0, 1)[None].copy())
        with torch.no_grad():
            descs.append(model.double()(x)[0])
        names.append(name)
    st.save(os.path.join(OUT, "reference.safetensors"), {"final_descriptor": torch.stack(descs)},
            {"files": ",".join(names)})
    print("wrote", OUT, [f for f in sorted(os.listdir(OUT))])


if __name__ == "__main__":
    main()
