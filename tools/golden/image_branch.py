"""Golden values for the MSSPlace image and semantic branches (run with /usr/bin/python3).

Reference = torchvision resnet18 conv1..layer3 + Conv2d(256, 256, 1, bias) + GeM(p, eps=1e-6),
cameras summed (OPR ImageModel with ResNet18FPNFeatureExtractor(fh_num_bottom_up=4,
fh_num_top_down=0), GeM, Add), in eval mode, computed in float64.

The weights (2.8 M values, too big to check in) are not stored: every tensor is a
counter-based hash of its state-dict name, reproduced bit for bit by the C++ test
(tests/models/image_branch.test.cpp, `hash_weights`):
    x_i = splitmix64(fnv1a64(name) + i),  u_i = (x_i >> 11) * 2^-53 in [0, 1)
    value_i = float32(offset + scale * (2 u_i - 1))
with (offset, scale) per kind of tensor (see `recipe`): conv weights scale sqrt(6/fan_in),
BN gamma 1 +- 0.25, beta +- 0.1, running_mean +- 0.1, running_var 1 +- 0.5 (non-trivial
running statistics), lateral bias +- 0.05, GeM p = 3 + 0.25 u-centred (a learnt-looking p).
The file holds the inputs (odd image sizes, 1-5 cameras), the outputs, the list of
state-dict keys and shapes (metadata "keys", JSON) and parameter counts.
"""
import json
import os
import sys

import numpy as np
import torch
import torchvision

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import st  # noqa: E402

MASK64 = np.uint64(0xFFFFFFFFFFFFFFFF)


def fnv1a64(s):
    h = 0xCBF29CE484222325
    for b in s.encode():
        h ^= b
        h = (h * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def splitmix64(x):
    with np.errstate(over="ignore"):
        z = x + np.uint64(0x9E3779B97F4A7C15)
        z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        return z ^ (z >> np.uint64(31))


def recipe(name, shape):
    """(offset, scale) of the hashed values of one state-dict tensor."""
    leaf = name.rsplit(".", 1)[-1]
    if name == "head.p":
        return 3.0, 0.25
    if len(shape) == 4:  # conv weight
        fan_in = shape[1] * shape[2] * shape[3]
        return 0.0, float(np.sqrt(6.0 / fan_in))
    if leaf == "bias" and "fh_conv1x1" in name:
        return 0.0, 0.05
    return {"weight": (1.0, 0.25), "bias": (0.0, 0.1), "running_mean": (0.0, 0.1),
            "running_var": (1.0, 0.5)}[leaf]


def hash_values(name, shape):
    n = int(np.prod(shape)) if len(shape) else 1
    with np.errstate(over="ignore"):
        x = np.uint64(fnv1a64(name)) + np.arange(n, dtype=np.uint64)
    u = (splitmix64(x) >> np.uint64(11)).astype(np.float64) * 2.0 ** -53
    off, sc = recipe(name, shape)
    return (off + sc * (2.0 * u - 1.0)).astype(np.float32).reshape(shape)


class GeM(torch.nn.Module):
    def __init__(self):
        super().__init__()
        self.p = torch.nn.Parameter(torch.ones(1) * 3)

    def forward(self, x):
        return x.clamp(min=1e-6).pow(self.p).mean(dim=(-2, -1)).pow(1.0 / self.p)


class Backbone(torch.nn.Module):
    """Module names as OPR's ResNetFPNFeatureExtractor (resnet_fe list, fh_conv1x1 dict)."""

    def __init__(self, in_channels):
        super().__init__()
        m = torchvision.models.resnet18(weights=None)
        self.resnet_fe = torch.nn.ModuleList(list(m.children())[:7])
        if in_channels != 3:
            self.resnet_fe[0] = torch.nn.Conv2d(in_channels, 64, 7, 2, 3, bias=False)
        self.fh_conv1x1 = torch.nn.ModuleDict({"4": torch.nn.Conv2d(256, 256, 1)})

    def forward(self, x):
        for layer in self.resnet_fe:
            x = layer(x)
        return self.fh_conv1x1["4"](x)


class ImageModel(torch.nn.Module):
    def __init__(self, in_channels):
        super().__init__()
        self.backbone = Backbone(in_channels)
        self.head = GeM()

    def forward(self, cams):
        return sum(self.head(self.backbone(x)) for x in cams)


def build(in_channels):
    model = ImageModel(in_channels)
    sd = model.state_dict()
    new = {k: torch.from_numpy(hash_values(k, tuple(v.shape))) if v.is_floating_point() else v
           for k, v in sd.items()}
    model.load_state_dict(new)
    return model.double().eval()


def export(folder):
    """Full hashed weights (OPR names) and per-case infer inputs / references, for checking
    `mssplace infer` end to end (not checked in: the weights are 11 MB)."""
    os.makedirs(folder, exist_ok=True)
    for c, kind in ((3, "image"), (1, "semantic")):
        st.save(os.path.join(folder, f"{kind}_weights.safetensors"),
                {k: v for k, v in build(c).float().state_dict().items()})
    path = os.path.join(os.path.dirname(__file__), "..", "..", "tests", "golden", "image_branch.safetensors")
    t, meta = st.load(path)
    for name in json.loads(meta["cases"]):
        ins = {k[len(name) + 1:]: v for k, v in t.items() if k.startswith(name + ".") and
               (".images_" in k or ".masks_" in k)}
        st.save(os.path.join(folder, f"{name}_input.safetensors"), ins)
        st.save(os.path.join(folder, f"{name}_reference.safetensors"),
                {"final_descriptor": t[name + ".final_descriptor_f64"]})
    print("exported to", folder)


def main():
    if len(sys.argv) == 3 and sys.argv[1] == "--export":
        return export(sys.argv[2])
    torch.manual_seed(0)
    out = {}
    meta = {}
    # (name, in_channels, batch, camera image sizes (H, W))
    cases = [
        ("image_b2_cam2", 3, 2, [(45, 61), (45, 61)]),
        ("image_b1_cam5", 3, 1, [(33, 47)] * 5),
        ("image_b2_cam3_mixed", 3, 2, [(37, 53), (41, 35), (49, 33)]),
        ("image_b1_cam1", 3, 1, [(35, 43)]),
        ("semantic_b2_cam2", 1, 2, [(41, 57), (41, 57)]),
        ("semantic_b1_cam4", 1, 1, [(39, 33)] * 4),
    ]
    models = {3: build(3), 1: build(1)}
    for c, m in models.items():
        kind = "image" if c == 3 else "semantic"
        sd = m.state_dict()
        meta[f"{kind}_keys"] = json.dumps([[k, list(v.shape)] for k, v in sd.items()])
        meta[f"{kind}_params"] = str(sum(p.numel() for p in m.parameters()))
    cams_oxford = ["stereo_centre", "mono_left", "mono_rear", "mono_right"]
    cams_nclt = ["Cam1", "Cam2", "Cam3", "Cam4", "Cam5"]
    for ci, (name, c, b, sizes) in enumerate(cases):
        names = cams_nclt if len(sizes) == 5 or ci % 2 else cams_oxford
        xs = []
        for k, (h, w) in enumerate(sizes):
            if c == 3:
                x = torch.randn(b, 3, h, w, dtype=torch.float64)
            else:  # class id / 255, as the semantic-mask loader produces
                x = torch.randint(0, 65, (b, 1, h, w)).double() / 255.0
            x = x.float()  # the C++ side reads float32; the reference sees the same values
            prefix = "images_" if c == 3 else "masks_"
            out[f"{name}.{prefix}{names[k]}"] = x
            xs.append(x.double())
        with torch.no_grad():
            y = models[c](xs)
            if ci == 0:
                out[f"{name}.features0"] = models[c].backbone(xs[0]).float()
        out[f"{name}.final_descriptor"] = y.float()
        out[f"{name}.final_descriptor_f64"] = y
        print(name, tuple(y.shape), float(y.abs().min()), float(y.abs().max()))
    meta["cases"] = json.dumps([c[0] for c in cases])
    path = os.path.join(os.path.dirname(__file__), "..", "..", "tests", "golden", "image_branch.safetensors")
    st.save(os.path.normpath(path), out, meta)
    print("wrote", os.path.normpath(path), os.path.getsize(path), "bytes;", meta["image_params"],
          meta["semantic_params"])


if __name__ == "__main__":
    main()
