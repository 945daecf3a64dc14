#!/usr/bin/python3
"""Probe how informative each modality of a `mssplace synth` output is, with
hand-made descriptors (no learning): AR@1 over ordered track pairs of the test
split (queries = in_query rows, true match <= 25 m), as in reference §10.

  /usr/bin/python3 tools/synth/probe.py DIR

Descriptors: LiDAR = coarse BEV occupancy 8x8 + (range, height) histogram 16x8; image = 8x10
thumbnail per camera, each channel standardised (removes brightness and
colour cast); mask = class histogram over a 4x5 grid per camera; text =
bag of words per camera. Several cameras = descriptors concatenated.
This is only a sanity check of the world design; the trained branches are the
real test.
"""
import csv, sys, os, re
import numpy as np
from PIL import Image

root = sys.argv[1]
rows = list(csv.DictReader(open(os.path.join(root, 'test.csv'))))
cams = ['stereo_centre', 'mono_left', 'mono_rear', 'mono_right']
desc_text = {}
for tr in sorted({r['track'] for r in rows}):
    for c in cams:
        for d in csv.DictReader(open(os.path.join(root, tr, 'descriptions', c + '.csv'))):
            desc_text[(tr, c, d['timestamp'])] = d['description']
vocab = {}
for t in desc_text.values():
    for w in re.findall(r'[a-z]+(?:-[a-z]+)?', t):
        vocab.setdefault(w, len(vocab))

def lidar(r):
    p = np.fromfile(os.path.join(root, r['track'], 'pointcloud_20m', r['pointcloud'] + '.bin'), dtype=np.float64).reshape(-1, 3)
    h, _, _ = np.histogram2d(p[:, 0], p[:, 1], bins=8, range=[[-1, 1], [-1, 1]])
    rz, _, _ = np.histogram2d(np.hypot(p[:, 0], p[:, 1]), p[:, 2], bins=[16, 8], range=[[0, 1.2], [-1, 1]])
    return np.concatenate([h.ravel(), rz.ravel()]) / len(p)

def image(r, c):
    im = np.asarray(Image.open(os.path.join(root, r['track'], 'images_small', c, r[c] + '.png')).convert('RGB'), dtype=np.float32)
    H, W, _ = im.shape
    t = im.reshape(8, H // 8, 10, W // 10, 3).mean(axis=(1, 3))
    t = (t - t.mean(axis=(0, 1))) / (t.std(axis=(0, 1)) + 1e-6)
    return t.ravel()

def mask(r, c):
    m = np.asarray(Image.open(os.path.join(root, r['track'], 'segmentation_masks_small', c, r[c] + '.png')))
    H, W = m.shape
    out = []
    for cl in [13, 15, 17, 24, 27, 29, 30, 45, 50, 55]:
        out.append((m == cl).reshape(4, H // 4, 5, W // 5).mean(axis=(1, 3)).ravel())
    return np.concatenate(out)

def text(r, c):
    v = np.zeros(len(vocab))
    for w in re.findall(r'[a-z]+(?:-[a-z]+)?', desc_text[(r['track'], c, r[c])]):
        v[vocab[w]] += 1
    return v / (np.linalg.norm(v) + 1e-6)

def norm(x):
    return x / (np.linalg.norm(x, axis=1, keepdims=True) + 1e-9)

D = {}
D['lidar'] = norm(np.stack([lidar(r) for r in rows]))
for name, f in [('image', image), ('mask', mask), ('text', text)]:
    per = {c: norm(np.stack([f(r, c) for r in rows])) for c in cams}
    D[name + ' F'] = per['stereo_centre']
    D[name + ' A'] = norm(np.concatenate([per[c] for c in cams], 1))
D['lidar+image A'] = np.concatenate([D['lidar'], D['image A']], 1)
D['lidar+image A+mask A+text A'] = np.concatenate([D['lidar'], D['image A'], D['mask A'], D['text A']], 1)

utm = np.array([[float(r['northing']), float(r['easting'])] for r in rows])
track = np.array([r['track'] for r in rows])
q = np.array([r['in_query'] == 'True' for r in rows])
tracks = sorted(set(track))

def ar1(X):
    rs = []
    for ti in tracks:
        for tj in tracks:
            if ti == tj: continue
            qi = np.where((track == ti) & q)[0]; dj = np.where(track == tj)[0]
            geo = np.linalg.norm(utm[qi][:, None] - utm[dj][None], axis=2)
            ok = (geo <= 25).any(1)
            d = np.linalg.norm(X[qi][:, None] - X[dj][None], axis=2)
            nn = d.argmin(1)
            hit = geo[np.arange(len(qi)), nn] <= 25
            if ok.sum(): rs.append(hit[ok].mean())
    return 100 * np.mean(rs)

for k, X in D.items():
    print(f'{k:32s} AR@1 {ar1(X):6.2f}')
