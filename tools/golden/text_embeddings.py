#!/usr/bin/python3
"""Golden files for the .pt converter (tools/convert_text_embeddings.py) and the C++
readers (tests/text/text_inputs.test.cpp): writes two tiny torch .pt embeddings per camera
like OPR's <track>/<dirname>/<cam>/<ts>.pt ([1, 8] tensors, one float64), converts them
with the converter (npy and pack formats) into tests/golden/text/converted/, and stores
the expected float32 vectors in tests/golden/text_embeddings.safetensors (keys <cam>/<ts>).
Run: /usr/bin/python3 tools/golden/text_embeddings.py
"""
import os
import shutil
import subprocess
import sys
import tempfile

import torch

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import st  # noqa: E402

ROOT = os.path.join(HERE, "..", "..")
OUT = os.path.join(ROOT, "tests", "golden", "text", "converted")


def main():
    torch.manual_seed(3)
    expected = {}
    with tempfile.TemporaryDirectory() as tmp:
        src = os.path.join(tmp, "src")
        for cam in ("stereo_centre", "mono_rear"):
            d = os.path.join(src, "clip", cam)
            os.makedirs(d)
            for i, ts in enumerate(("1400505794141322", "1400505794641322")):
                t = torch.randn(1, 8, dtype=torch.float64 if i else torch.float32)
                torch.save(t, os.path.join(d, ts + ".pt"))
                expected[f"{cam}/{ts}"] = t.squeeze().to(torch.float32)
        shutil.rmtree(OUT, ignore_errors=True)
        conv = os.path.join(ROOT, "tools", "convert_text_embeddings.py")
        for fmt in ("npy", "pack"):
            subprocess.run([sys.executable, conv, src, os.path.join(OUT, fmt), "--format", fmt], check=True)
    st.save(os.path.join(ROOT, "tests", "golden", "text_embeddings.safetensors"), expected,
            {"generator": "tools/golden/text_embeddings.py"})


if __name__ == "__main__":
    main()
