#!/usr/bin/python3
"""Convert PyTorch weights to safetensors for mssplace (run with /usr/bin/python3).

Accepted inputs (.pth / .pt, read with torch.load on the CPU):
  * an OpenPlaceRecognition / MSSPlace training checkpoint: a dict with "model_state_dict"
    (also "state_dict" or "model"); the other entries (epoch, optimizer...) are dropped;
  * a bare state dict (e.g. the authors' released weights), already in OPR names
    ("backbone.resnet_fe.0.weight", "image_module.backbone...", "head.p");
  * torchvision's ImageNet resnet18 weights (resnet18-f37072fd.pth: "conv1.weight",
    "layer1.0.conv1.weight", ..., "fc.weight"): renamed to the MSSPlace image trunk,
    conv1 -> backbone.resnet_fe.0, bn1 -> .1, layer1..3 -> .4..6; layer4 and fc are dropped
    (the image branch stops at layer3). Load it with the image branch's trunk initialiser
    (ImageBranch::load_trunk / `mssplace::io::load_state_dict(..., {.allow_missing = true})`).

Options: --prefix adds a module prefix to every key (e.g. "image_module." to place a unimodal
image checkpoint inside a late-fusion file), --strip removes a leading prefix (default
"module.", the DataParallel wrapper), --drop-num-batches-tracked removes BatchNorm's counters
(mssplace ignores them either way). Floating tensors are written as F32 (F64 stays F64 with
--keep-f64), integer tensors as I64/I32. Prints a summary (keys, parameter count).

Example:
  /usr/bin/python3 tools/convert_checkpoint.py resnet18-f37072fd.pth imagenet_trunk.safetensors
  /usr/bin/python3 tools/convert_checkpoint.py mssplace_list.pth list.safetensors
"""
import argparse
import os
import re
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "golden"))
import st  # noqa: E402  (tools/golden/st.py: the minimal safetensors writer)

TORCHVISION_KEYS = ("conv1.weight", "bn1.weight", "layer1.0.conv1.weight")
_TV_TOP = {"conv1": "0", "bn1": "1", "layer1": "4", "layer2": "5", "layer3": "6"}


def extract_state_dict(obj):
    """The state dict inside a checkpoint object (dict of name -> tensor)."""
    if isinstance(obj, dict):
        for k in ("model_state_dict", "state_dict", "model"):
            if k in obj and isinstance(obj[k], dict):
                return obj[k]
        return obj
    if hasattr(obj, "state_dict"):  # a whole pickled nn.Module
        return obj.state_dict()
    raise ValueError(f"unsupported checkpoint object of type {type(obj).__name__}")


def is_torchvision_resnet(sd):
    return all(k in sd for k in TORCHVISION_KEYS) and not any(k.startswith("backbone.") for k in sd)


def torchvision_to_mssplace(sd, trunk_prefix="backbone.resnet_fe."):
    """torchvision resnet18 names -> MSSPlace image trunk names (layer4 and fc dropped)."""
    out = {}
    for k, v in sd.items():
        top, _, rest = k.partition(".")
        if top in ("layer4", "fc"):
            continue
        if top not in _TV_TOP:
            raise ValueError(f"unexpected torchvision resnet key {k!r}")
        out[trunk_prefix + _TV_TOP[top] + "." + rest] = v
    return out


def to_numpy(v, keep_f64=False):
    if hasattr(v, "detach"):
        v = v.detach().cpu()
        if v.is_floating_point() and not (keep_f64 and str(v.dtype) == "torch.float64"):
            v = v.float()  # also F16/BF16, which numpy cannot take
        v = v.numpy()
    a = np.ascontiguousarray(np.asarray(v))
    if a.dtype.kind == "f" and not (keep_f64 and a.dtype == np.float64):
        a = a.astype(np.float32)
    elif a.dtype == np.bool_:
        a = a.astype(np.uint8)
    elif a.dtype.kind in "iu" and a.dtype not in (np.int32, np.int64, np.uint8):
        a = a.astype(np.int64)
    return a


def convert(obj, prefix="", strip="module.", drop_nbt=False, keep_f64=False):
    """Checkpoint object -> (dict name -> numpy array, metadata)."""
    sd = extract_state_dict(obj)
    if strip:
        sd = {(k[len(strip):] if k.startswith(strip) else k): v for k, v in sd.items()}
    source = "opr"
    if is_torchvision_resnet(sd):
        sd = torchvision_to_mssplace(sd)
        source = "torchvision-resnet18"
    out = {}
    for k, v in sd.items():
        if drop_nbt and k.endswith("num_batches_tracked"):
            continue
        if not hasattr(v, "shape") and not isinstance(v, (np.ndarray, int, float)):
            continue  # non-tensor entries (e.g. _metadata)
        out[prefix + k] = to_numpy(v, keep_f64)
    return out, {"source": source, "converter": "tools/convert_checkpoint.py"}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("input", help="PyTorch .pth/.pt checkpoint or state dict")
    ap.add_argument("output", help="output .safetensors")
    ap.add_argument("--prefix", default="", help="prefix added to every key (e.g. image_module.)")
    ap.add_argument("--strip", default="module.", help="leading prefix removed from keys (default: module.)")
    ap.add_argument("--drop-num-batches-tracked", action="store_true", help="omit BatchNorm num_batches_tracked")
    ap.add_argument("--keep-f64", action="store_true", help="keep float64 tensors as F64 (default: F32)")
    args = ap.parse_args(argv)

    import torch

    try:
        obj = torch.load(args.input, map_location="cpu")
    except Exception as e:  # noqa: BLE001
        sys.exit(f"convert_checkpoint: cannot read {args.input}: {e}")
    try:
        tensors, meta = convert(obj, args.prefix, args.strip, args.drop_num_batches_tracked, args.keep_f64)
    except ValueError as e:
        sys.exit(f"convert_checkpoint: {args.input}: {e}")
    if not tensors:
        sys.exit(f"convert_checkpoint: {args.input}: no tensors found")
    tmp = args.output + ".tmp"
    st.save(tmp, tensors, meta)
    os.replace(tmp, args.output)
    n = sum(int(a.size) for k, a in tensors.items()
            if a.dtype.kind == "f" and not re.search(r"running_(mean|var)$", k))
    print(f"{args.output}: {len(tensors)} tensors ({meta['source']}), {n} parameters")


if __name__ == "__main__":
    main()
