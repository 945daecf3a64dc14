"""compare_torch.py rows for exact k-NN retrieval (bench_eval): mssplace's blocked GEMM top-k
against torch.cdist + topk (the PyTorch way of brute-force search, pytorch-baseline.md §6).

Same work on both sides: uniform random float32 descriptors, squared-L2 ranking, k nearest
database rows of every query (sorted), no index structure.
"""
import torch


def _knn(n_db, n_q, dim, k):
    g = torch.Generator().manual_seed(0)
    db = torch.rand(n_db, dim, generator=g) * 2 - 1
    q = torch.rand(n_q, dim, generator=g) * 2 - 1

    def step():
        with torch.no_grad():
            d = torch.cdist(q, db)
            torch.topk(d, k, dim=1, largest=False, sorted=True)
    return step


def rows(threads):
    return [
        {"name": "knn exact db 25000x512, 3000 queries, top 25", "bench": "bench_eval",
         "filter": "^BM_KnnExact/25000/3000/512/25/real_time$", "torch": _knn(25000, 3000, 512, 25)},
        {"name": "knn exact db 2000x64, 100 queries, top 25", "bench": "bench_eval",
         "filter": "^BM_KnnExact/2000/100/64/25/real_time$", "torch": _knn(2000, 100, 64, 25)},
    ]
