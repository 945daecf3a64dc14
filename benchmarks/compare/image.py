"""compare_torch.py rows for the MSSPlace image branch (bench_image): torchvision resnet18
conv1..layer3 + Conv2d(256, 256, 1, bias) + GeM(p=3), batch 8 of 3x256x320, as
pytorch-baseline.md §3: eval forward under no_grad, and one training step (train-mode BN,
forward, loss = mean(d^2), backward, Adam update).
"""
import torch
import torchvision


class _GeM(torch.nn.Module):
    def __init__(self):
        super().__init__()
        self.p = torch.nn.Parameter(torch.ones(1) * 3)

    def forward(self, x):
        return x.clamp(min=1e-6).pow(self.p).mean(dim=(-2, -1)).pow(1.0 / self.p)


def image_model():
    m = torchvision.models.resnet18(weights=None)
    trunk = torch.nn.Sequential(*list(m.children())[:7], torch.nn.Conv2d(256, 256, 1))
    return torch.nn.Sequential(trunk, _GeM())


def _eval(b, h, w):
    model = image_model().eval()
    x = torch.randn(b, 3, h, w)

    def step():
        with torch.no_grad():
            model(x)
    return step


def _train(b, h, w):
    model = image_model().train()
    opt = torch.optim.Adam(model.parameters(), lr=1e-4)
    x = torch.randn(b, 3, h, w)

    def step():
        opt.zero_grad()
        d = model(x)
        (d * d).mean().backward()
        opt.step()
    return step


def rows(threads):
    return [
        {"name": "image eval fwd b8 256x320", "bench": "bench_image", "filter": "^BM_ImageEvalFwd/8/256/320$",
         "torch": _eval(8, 256, 320)},
        {"name": "image train step b8 256x320", "bench": "bench_image", "filter": "^BM_ImageTrainStep/8/256/320$",
         "torch": _train(8, 256, 320)},
    ]


if __name__ == "__main__":  # peak-memory helper: /usr/bin/time -v /usr/bin/python3 image.py eval|train N
    import sys
    torch.set_num_threads(2)
    f = (_eval if sys.argv[1] == "eval" else _train)(8, 256, 320)
    for _ in range(int(sys.argv[2]) if len(sys.argv) > 2 else 3):
        f()
