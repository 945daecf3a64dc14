"""Reference of the OpenPlaceRecognition ModelTester protocol (mssplace-reference.md §10), in numpy.

Writes tests/golden/recall_ref.safetensors with two cases:
  toy_*:    5 random tracks (sizes chosen to hit the 1% rounding: 50 -> 1, 150 -> 2, 250 -> 2,
            251 -> 3, 350 -> 4), 8-D random descriptors, random positions and in_query flags;
            ranking by exact squared L2 with a stable sort (ties -> lower database index).
  oxford_*: the real PointNetVLAD evaluation locations (../shared/data/pointnetvlad_oxford_eval_csv,
            23 runs, 9,492 rows), in_query from the region boxes, descriptors = centred position
            + N(0, 8 m) noise (float32); neighbours by sklearn KDTree (OPR's fallback search).
Per case: descriptors, northing/easting (f64), track id (i64; names "t<id>" / the run order),
in_query (u8), expected ar_at_n [25], ar_at_1_percent, recall@1 and recall@1% per ordered pair
(NaN for skipped pairs), num_pairs.

Run: /usr/bin/python3 tools/golden/recall_ref.py   (numpy, sklearn)
"""
import csv
import itertools
import os
import sys

import numpy as np
from sklearn.neighbors import KDTree

sys.path.insert(0, os.path.dirname(__file__))
import st  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
OUT = os.path.join(ROOT, "tests", "golden", "recall_ref.safetensors")
DATA = os.path.join(ROOT, "..", "shared", "data", "pointnetvlad_oxford_eval_csv")


def model_tester(desc, coords, track, in_query, search, at_n=25, thresh=25.0):
    """Returns ar_at_n, ar_1p, per-pair R@1 and R@1% matrices (NaN = skipped)."""
    tracks = sorted(set(track.tolist()))
    db = [np.nonzero(track == t)[0] for t in tracks]
    qs = [d[in_query[d]] for d in db]
    n = len(tracks)
    rn = np.full((n, n, at_n), np.nan)
    r1p = np.full((n, n), np.nan)
    for i, j in itertools.permutations(range(n), 2):
        q, d = qs[i], db[j]
        if len(q) == 0:
            continue
        geo = np.linalg.norm(coords[q][:, None, :] - coords[d][None, :, :], axis=2)
        pos = geo <= thresh
        matchable = pos.any(axis=1)
        if matchable.sum() == 0:
            continue
        T = max(int(round(len(d) / 100.0)), 1)  # Python round: half to even
        K = min(max(at_n, T), len(d))
        idx = search(desc[d], desc[q], K)
        hits = np.zeros(max(at_n, T))
        for a in range(len(q)):
            m = pos[a][idx[a]]
            if m.any():
                hits[int(np.argmax(m)):] += 1
        rec = hits / matchable.sum()
        rn[i, j] = rec[:at_n]
        r1p[i, j] = rec[T - 1]
    off = ~np.eye(n, dtype=bool)
    valid = ~np.isnan(r1p) & off
    ar = np.nanmean(rn[valid], axis=0)
    ar1p = float(np.nanmean(r1p[valid]))
    return ar, ar1p, rn[:, :, 0][off], r1p[off], int(valid.sum())


def brute_stable(dbd, qd, k):
    d2 = ((qd[:, None, :].astype(np.float64) - dbd[None, :, :].astype(np.float64)) ** 2).sum(axis=2)
    return np.argsort(d2, axis=1, kind="stable")[:, :k]


def kdtree(dbd, qd, k):
    return KDTree(dbd.astype(np.float64)).query(qd.astype(np.float64), k=k)[1]


def toy():
    rng = np.random.default_rng(7)
    sizes = [50, 150, 250, 251, 350]
    track = np.concatenate([np.full(s, t) for t, s in enumerate(sizes)]).astype(np.int64)
    n = len(track)
    coords = rng.uniform(0, 400, size=(n, 2))
    in_query = rng.uniform(size=n) < 0.4
    in_query[track == 1] = False  # a track without queries: its pairs (1, j) are skipped
    # descriptors correlated with position so recalls are neither 0 nor 1
    desc = np.concatenate([coords / 40.0, rng.normal(size=(n, 6))], axis=1).astype(np.float32)
    return desc, coords, track, in_query, brute_stable


BOXES = [(5735712.768124, 620084.402381), (5735611.299219, 620540.270327),
         (5735237.358209, 620543.094379), (5734749.303802, 619932.693364)]


def in_box(n, e):
    return any(p - 150 < n < p + 150 and q - 150 < e < q + 150 for p, q in BOXES)


def oxford():
    base = os.path.join(DATA, "benchmark_datasets", "oxford")
    runs = sorted(os.listdir(base))
    rows = []
    for t, run in enumerate(runs):
        with open(os.path.join(base, run, "pointcloud_locations_20m.csv")) as f:
            for r in csv.DictReader(f):
                rows.append((t, float(r["northing"]), float(r["easting"])))
    track = np.array([r[0] for r in rows], dtype=np.int64)
    coords = np.array([[r[1], r[2]] for r in rows])
    in_query = np.array([in_box(n, e) for _, n, e in rows])
    rng = np.random.default_rng(11)
    centred = coords - coords.mean(axis=0)
    desc = (centred + rng.normal(scale=8.0, size=coords.shape)).astype(np.float32)
    return desc, coords, track, in_query, kdtree


def main():
    out = {}
    for name, make in (("toy", toy), ("oxford", oxford)):
        if name == "oxford" and not os.path.isdir(DATA):
            print("skipping oxford: no", DATA)
            continue
        desc, coords, track, in_query, search = make()
        ar, ar1p, r1, r1p, npairs = model_tester(desc, coords, track, in_query, search)
        out.update({f"{name}_descriptors": desc, f"{name}_northing": coords[:, 0], f"{name}_easting": coords[:, 1],
                    f"{name}_track": track, f"{name}_in_query": in_query.astype(np.uint8),
                    f"{name}_ar_at_n": ar, f"{name}_ar_at_1_percent": np.array([ar1p]),
                    f"{name}_pair_recall_at_1": r1, f"{name}_pair_recall_at_1_percent": r1p,
                    f"{name}_num_pairs": np.array([npairs], dtype=np.int64)})
        print(name, "rows", len(track), "queries", int(in_query.sum()), "pairs", npairs,
              "AR@1 %.6f AR@25 %.6f AR@1%% %.6f" % (ar[0], ar[24], ar1p))
    st.save(OUT, out, {"generator": "tools/golden/recall_ref.py"})


if __name__ == "__main__":
    main()
