#!/usr/bin/python3
"""Recall@1 of KITTI-BEV descriptors split by the heading difference between each query and
its nearest database frame (BEVPlace's protocol: positives within 5 m, queries without one
skipped, exact L2 search), and optionally with test-time rotation pooling.

    /usr/bin/python3 tools/analysis/heading_breakdown.py --data ../shared/data/bevplace_kitti_bev/KITTI \
        --sequence 02 d02.safetensors [d02_rot180.safetensors ...]

The first file holds the descriptors of `mssplace describe --dataset kitti-bev ... --sequence S`;
any further files hold descriptors of the same frames rotated (for example the PNGs turned by
180 degrees), and then two more rows are printed: the minimum distance over the query's
rotations, and the mean of the L2-normalised descriptors over the rotations. Needs numpy.
"""
import argparse
import json
import struct

import numpy as np

PROTOCOL = {"00": ((0, 2999), (3200, 4540)), "02": ((0, 3399), (3600, 4660)),
            "05": ((0, 999), (1200, 2750)), "06": ((0, 599), (800, 1100))}
BINS = [(0, 30), (30, 150), (150, 181)]


def load_descriptors(path):
    try:
        raw = open(path, "rb").read()
        n = struct.unpack("<Q", raw[:8])[0]
        head = json.loads(raw[8:8 + n])
    except (OSError, struct.error, ValueError) as e:
        raise SystemExit(f"{path}: not a readable safetensors file ({e})")
    if "descriptors" not in head:
        raise SystemExit(f"{path}: no 'descriptors' tensor")
    t = head["descriptors"]
    if t["dtype"] != "F32" or len(t["shape"]) != 2:
        raise SystemExit(f"{path}: 'descriptors' is {t['dtype']} {t['shape']}, expected F32 [N, dim]")
    s, e = t["data_offsets"]
    return np.frombuffer(raw[8 + n + s:8 + n + e], dtype=np.float32).reshape(t["shape"])


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", required=True, help="kitti-bev root (<root>/<seq>/pose.txt)")
    ap.add_argument("--sequence", required=True, choices=sorted(PROTOCOL))
    ap.add_argument("descriptors", nargs="+", help="descriptors.safetensors (first: as is; more: rotated frames)")
    a = ap.parse_args()
    try:
        pose = np.loadtxt(f"{a.data}/{a.sequence}/pose.txt", ndmin=2)
    except (OSError, ValueError) as e:
        raise SystemExit(f"{a.data}/{a.sequence}/pose.txt: {e}")
    if pose.shape[1] != 12:
        raise SystemExit(f"{a.data}/{a.sequence}/pose.txt: {pose.shape[1]} columns, expected 12 (a 3x4 pose per line)")
    xy = pose[:, [3, 7]]
    yaw = np.arctan2(pose[:, 4], pose[:, 0])  # rotation column 0 in the ground plane: the heading
    Ds = [load_descriptors(p) for p in a.descriptors]
    for p, d in zip(a.descriptors, Ds):
        if d.shape[0] != len(pose):
            raise SystemExit(f"{p}: {d.shape[0]} rows, but {a.sequence}/pose.txt has {len(pose)} frames")
    (d0, d1), (q0, q1) = PROTOCOL[a.sequence]
    db, q = np.arange(d0, d1 + 1), np.arange(q0, q1 + 1)
    dist = np.linalg.norm(xy[q][:, None] - xy[db][None], axis=2)
    keep = (dist < 5).any(axis=1)
    nearest = db[np.argmin(dist, axis=1)]
    diff = np.degrees(np.abs((yaw[q] - yaw[nearest] + np.pi) % (2 * np.pi) - np.pi))

    def report(name, dfun):
        hit = np.array([dist[i][np.argmin(dfun(qi))] < 5 for i, qi in enumerate(q) if keep[i]])
        hd = diff[keep]
        cells = [f"{name}: R@1 {hit.mean():.4f} ({len(hit)} queries)"]
        for lo, hi in BINS:
            m = (hd >= lo) & (hd < hi)
            cells.append(f"heading {lo}-{min(hi, 180)}: {hit[m].mean():.3f} of {m.sum()}" if m.any() else f"{lo}-{hi}: none")
        print("; ".join(cells))

    D = Ds[0]
    report("as described", lambda qi: np.linalg.norm(D[db] - D[qi], axis=1))
    if len(Ds) > 1:
        report("min over query rotations", lambda qi: np.min([np.linalg.norm(D[db] - X[qi], axis=1) for X in Ds], axis=0))
        M = sum(X / np.linalg.norm(X, axis=1, keepdims=True) for X in Ds)
        M = M / np.linalg.norm(M, axis=1, keepdims=True)
        report("mean over rotations", lambda qi: np.linalg.norm(M[db] - M[qi], axis=1))


if __name__ == "__main__":
    main()
