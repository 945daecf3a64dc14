#!/usr/bin/python3
"""Converts OpenPlaceRecognition / MSSPlace text embeddings (torch .pt files, one per
(frame, camera): <track>/<dirname>/<cam>/<timestamp>.pt) into files mssplace reads
(include/mssplace/text/text_inputs.hpp). Offline; needs python3-torch and numpy only.

    /usr/bin/python3 tools/convert_text_embeddings.py SRC DST [--format npy|safetensors|pack]

SRC is a .pt file or a folder searched recursively; DST mirrors it:
  npy          every X.pt -> X.npy, float32 [D]                     (default)
  safetensors  every X.pt -> X.safetensors, key "embedding" float32 [D]
  pack         every folder holding .pt files -> <folder>.safetensors with one float32 [D]
               tensor per timestamp (file stem), e.g. .../clip-vit-base-patch32/stereo_centre.safetensors
               (read by mssplace::text::EmbeddingPack)
Each tensor is squeezed like the MSSPlace dataset does (torch.load(...).squeeze()) and must
then be 1-D and floating point; anything else stops the run with the file named.
Files are written atomically (temporary file + rename). Existing outputs are replaced.
"""
import argparse
import os
import sys

import numpy as np
import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "golden"))
import st  # noqa: E402  (safetensors writer shared with the golden generators)


def load_vector(path):
    try:
        t = torch.load(path, map_location="cpu")
    except Exception as e:  # noqa: BLE001
        raise SystemExit(f"convert_text_embeddings: {path}: cannot load: {e}")
    if isinstance(t, np.ndarray):
        t = torch.from_numpy(t)
    if not isinstance(t, torch.Tensor):
        raise SystemExit(f"convert_text_embeddings: {path}: holds {type(t).__name__}, expected a tensor")
    t = t.detach().squeeze()
    if t.dim() != 1 or not t.is_floating_point() or t.numel() == 0:
        raise SystemExit(f"convert_text_embeddings: {path}: tensor {tuple(t.shape)} {t.dtype} "
                         "is not a non-empty floating vector after squeeze()")
    a = t.to(torch.float32).numpy()
    if not np.isfinite(a).all():
        raise SystemExit(f"convert_text_embeddings: {path}: contains NaN or infinity")
    return a


def atomic(path, write):
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    tmp = f"{path}.tmp.{os.getpid()}"
    write(tmp)
    os.replace(tmp, path)


def save_npy(path, a):
    def w(tmp):
        with open(tmp, "wb") as f:
            np.save(f, a)
    atomic(path, w)


def pt_files(src):
    if os.path.isfile(src):
        return [("", os.path.basename(src))], os.path.dirname(src)
    out = []
    for d, _, files in os.walk(src):
        for f in sorted(files):
            if f.endswith(".pt"):
                out.append((os.path.relpath(d, src), f))
    return sorted(out), src


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("src")
    ap.add_argument("dst")
    ap.add_argument("--format", choices=["npy", "safetensors", "pack"], default="npy")
    a = ap.parse_args()
    files, root = pt_files(a.src)
    if not files:
        raise SystemExit(f"convert_text_embeddings: no .pt files under {a.src}")
    single = os.path.isfile(a.src)
    dims = set()
    if a.format == "pack":
        groups = {}
        for rel, f in files:
            groups.setdefault(rel, []).append(f)
        for rel, names in groups.items():
            tensors = {}
            for f in names:
                v = load_vector(os.path.join(root, rel, f))
                dims.add(v.shape[0])
                tensors[f[:-3]] = v
            out = (a.dst if single else os.path.join(a.dst, rel)).rstrip("/") + ".safetensors"
            if rel in ("", ".") and not single:
                out = os.path.join(a.dst, "embeddings.safetensors")
            atomic(out, lambda tmp, t=tensors: st.save(tmp, t, {"format": "mssplace.text_embedding_pack"}))
            print(f"{out}: {len(tensors)} embeddings")
    else:
        for rel, f in files:
            v = load_vector(os.path.join(root, rel, f))
            dims.add(v.shape[0])
            stem = f[:-3]
            if single:
                out = a.dst
            else:
                out = os.path.join(a.dst, rel, stem + (".npy" if a.format == "npy" else ".safetensors"))
            if a.format == "npy":
                save_npy(out, v)
            else:
                atomic(out, lambda tmp, v=v: st.save(tmp, {"embedding": v}))
        print(f"converted {len(files)} files to {a.format} under {a.dst}")
    if len(dims) > 1:
        print(f"convert_text_embeddings: warning: embeddings have different sizes {sorted(dims)}", file=sys.stderr)


if __name__ == "__main__":
    main()
