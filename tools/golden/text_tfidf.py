#!/usr/bin/python3
"""Golden outputs for mssplace::text (TfidfVectorizer() + PCA(svd_solver="full")).

Writes two corpora (UTF-8 text, one description per line) into tests/golden/text/
and tests/golden/text_tfidf.safetensors with scikit-learn's results:
  * cov_*  : 150 training descriptions (n_features <= n_samples: covariance route), K = 6
  * gram_* : the first 30 training descriptions (n_samples < n_features: Gram route), K = 5
The generator checks that the singular values are well separated and that the
largest |U| entry of every component is unique (svd_flip's sign rule is
ill-posed on ties), so the golden values are stable.
The corpora cover punctuation, digits, repeated words, accents (composed and
decomposed), underscores, capital sigma, dotted capital I, CJK, empty lines and
one invalid UTF-8 byte sequence (decoded with errors="replace", like mssplace's
Utf8Errors::replace). Line splitting follows text/tfidf_pca.hpp: '\n', one
trailing '\r' dropped, no extra line after a final newline.
Run: /usr/bin/python3 tools/golden/text_tfidf.py
"""
import os
import random
import sys

import numpy as np
import sklearn
from sklearn.decomposition import PCA
from sklearn.feature_extraction.text import TfidfVectorizer

sys.path.insert(0, os.path.dirname(__file__))
import st  # noqa: E402

ROOT = os.path.join(os.path.dirname(__file__), "..", "..", "tests", "golden")

SPECIAL = [
    "A red car is parked near the old building, the car is RED!",
    "Trees, trees and more trees... 3 trees; 42 cars & 7 bikes.",
    "",
    "Café au lait near the café: naïve façade, résumé on the Straße.",
    "Cafe\u0301 with a decomposed accent, and ÉCOLE / École / école.",
    "snake_case_words and __dunder__ mixed with e-mail foo@bar.com 2024-05-01",
    "ΟΔΟΣ ΣΙΓΜΑ Σ: greek capital sigma ΣΑΣ, and İstanbul İ.",
    "東京 タワー 中文 words 12 34 5 x y near a road",
    "a b c d e f single letters are dropped I o u; tree tree car",
    "invalid \xff\xfe bytes between words and \xc3( broken \xe2\x82 sequences",
    "   leading and trailing spaces   ",
    "road road road road road junction",
    "\t tabs\tand\tpunctuation!!! ??? (parentheses) [brackets] {braces}",
    "The pedestrian crossing near the traffic lights; the lights are green.",
]

WORDS = ("road street car bus building tree sky cloud sidewalk pedestrian bicycle sign traffic light "
         "crossing parked white black grey wall window shop fence grass lamp post bridge river "
         "truck van intersection roundabout station church park bench house roof").split()


def make_corpus(rng, n, extra_words):
    lines = []
    for _ in range(n):
        k = rng.randint(4, 14)
        words = [rng.choice(WORDS + extra_words) for _ in range(k)]
        if rng.random() < 0.3:
            words.insert(rng.randrange(len(words) + 1), str(rng.randint(0, 12)))
        if rng.random() < 0.3:
            words[0] = words[0].capitalize()
        sep = rng.choice([" ", ", ", " ", "; "])
        lines.append(sep.join(words) + rng.choice([".", "", "!", " ."]))
    return lines


def write_lines(path, lines, crlf_every=0):
    data = bytearray()
    for i, ln in enumerate(lines):
        b = ln.encode("utf-8", errors="surrogateescape")
        data += b + (b"\r\n" if crlf_every and i % crlf_every == 1 else b"\n")
    with open(path, "wb") as f:
        f.write(bytes(data))


def read_lines(path):
    data = open(path, "rb").read()
    lines = data.split(b"\n")
    if lines and lines[-1] == b"":
        lines.pop()
    lines = [ln[:-1] if ln.endswith(b"\r") else ln for ln in lines]
    return [ln.decode("utf-8", errors="replace") for ln in lines]


def main():
    rng = random.Random(1234)
    train = SPECIAL + make_corpus(rng, 150 - len(SPECIAL), ["café", "naïve"])
    test = ["", "unseen vocabulary xyzzy plugh", "RED car, red CAR; road ROAD", "Café ÉCOLE Σ ΣΑΣ",
            "trees " * 5, "bridge over the river near the church", "!!!", "1 22 333"]
    os.makedirs(os.path.join(ROOT, "text"), exist_ok=True)
    train_path = os.path.join(ROOT, "text", "tfidf_train.txt")
    test_path = os.path.join(ROOT, "text", "tfidf_test.txt")
    # The invalid-UTF-8 line is written as raw bytes.
    def enc(lines):
        out = []
        for ln in lines:
            if "\xff" in ln:
                out.append(ln.encode("latin-1").decode("utf-8", errors="surrogateescape"))
            else:
                out.append(ln)
        return out
    write_lines(train_path, enc(train), crlf_every=7)
    write_lines(test_path, test)
    train_docs = read_lines(train_path)
    test_docs = read_lines(test_path)
    assert len(train_docs) == 150 and len(test_docs) == len(test)

    out = {}
    for tag, docs, k in (("cov", train_docs, 6), ("gram", train_docs[:30], 5)):
        vec = TfidfVectorizer()
        x = vec.fit_transform(docs).toarray()
        pca = PCA(n_components=k, svd_solver="full")
        y = pca.fit_transform(x.copy())
        y2 = pca.transform(vec.transform(test_docs).toarray())
        vocab = vec.get_feature_names_out().tolist()
        assert vocab == sorted(vocab)
        out[f"{tag}_vocabulary"] = np.frombuffer("".join(w + "\n" for w in vocab).encode(), dtype=np.uint8)
        out[f"{tag}_idf"] = vec.idf_
        out[f"{tag}_tfidf"] = x
        out[f"{tag}_mean"] = pca.mean_
        out[f"{tag}_components"] = pca.components_
        out[f"{tag}_explained_variance"] = pca.explained_variance_
        out[f"{tag}_explained_variance_ratio"] = pca.explained_variance_ratio_
        out[f"{tag}_singular_values"] = pca.singular_values_
        out[f"{tag}_train_embeddings"] = y
        out[f"{tag}_test_embeddings"] = y2
        sv = pca.singular_values_
        if tag == "cov":
            assert len(vocab) <= len(docs), (len(vocab), len(docs))
        else:
            assert len(vocab) > len(docs)
        assert np.min(np.diff(-sv) / sv[:-1]) > 1e-3
        u = np.abs(y) / sv  # |U| columns
        top2 = np.sort(u, axis=0)[-2:]
        assert np.all(top2[1] - top2[0] > 1e-6), top2
        print(tag, "docs", len(docs), "vocab", len(vocab), "K", k, "singular values", np.round(sv, 4),
              "min rel gap", np.min(np.diff(-sv) / sv[:-1]) if k > 1 else None)
    # Exhaustive check of the Unicode tables: FNV-1a 64 over, for every code point c
    # (surrogates excluded): UTF-32LE of chr(c).lower(), then 1 byte (c is a word char).
    h = 0xCBF29CE484222325
    for c in range(0x110000):
        if 0xD800 <= c <= 0xDFFF:
            continue
        ch = chr(c)
        for byte in ch.lower().encode("utf-32-le") + bytes([1 if (ch.isalnum() or ch == "_") else 0]):
            h = ((h ^ byte) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    out["unicode_fnv1a"] = np.frombuffer(h.to_bytes(8, "little"), dtype=np.uint8)
    st.save(os.path.join(ROOT, "text_tfidf.safetensors"), out,
            {"generator": "tools/golden/text_tfidf.py", "sklearn": sklearn.__version__})


if __name__ == "__main__":
    main()
