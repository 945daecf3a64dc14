#!/usr/bin/python3
"""Small .npy files written by numpy itself, for tests/io/npy.test.cpp and
tests/text/text_inputs.test.cpp (tests/golden/npy/*.npy).
Run: /usr/bin/python3 tools/golden/npy_files.py
"""
import os

import numpy as np
from numpy.lib import format as npf

D = os.path.join(os.path.dirname(__file__), "..", "..", "tests", "golden", "npy")
os.makedirs(D, exist_ok=True)
np.save(os.path.join(D, "f4_vec.npy"), np.arange(5, dtype="<f4") / 4)
np.save(os.path.join(D, "f8_row.npy"), np.array([[1.5, -2.25, 3.0]], dtype="<f8"))
np.save(os.path.join(D, "i8_mat.npy"), np.arange(6, dtype="<i8").reshape(2, 3))
np.save(os.path.join(D, "u1_scalar.npy"), np.array(7, dtype="u1"))
np.save(os.path.join(D, "f4_empty.npy"), np.zeros((0, 4), dtype="<f4"))
np.save(os.path.join(D, "big_endian.npy"), np.arange(3, dtype=">f4"))
np.save(os.path.join(D, "fortran.npy"), np.asfortranarray(np.arange(6, dtype="<f4").reshape(2, 3)))
with open(os.path.join(D, "v2_f4.npy"), "wb") as f:
    npf.write_array(f, np.arange(4, dtype="<f4").reshape(1, 4, 1), version=(2, 0))
with open(os.path.join(D, "c8.npy"), "wb") as f:
    np.save(f, np.zeros(2, dtype="<c8"))
# A CLIP-like embedding as OPR stores it after torch.load(...).squeeze() -> [512]
rng = np.random.default_rng(0)
np.save(os.path.join(D, "clip_1x512.npy"), rng.standard_normal((1, 512)).astype("<f4"))
print(sorted(os.listdir(D)))
