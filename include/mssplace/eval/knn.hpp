#pragma once
// Exact k-nearest-neighbour search in Euclidean descriptor space, by GEMM:
//   ||q - d||^2 = ||q||^2 - 2 q.d + ||d||^2
// The query set is cut into blocks of rows (one block per task of the OpenMP
// pool); for each block the database is walked in blocks, the q.d block comes
// from one single-threaded Eigen GEMM, and every query keeps a sorted partial
// top-k that only admits candidates strictly better than its current k-th.
// Because the database is walked in increasing index order and an equal
// distance never displaces an earlier entry, ties are broken by the lower
// database index: the result is the first k of the (distance, index) order.
//
// Distances are squared L2 (as faiss IndexFlatL2 reports them), clamped at 0
// (the expansion can round slightly below zero for near-duplicates). When the
// database has fewer than k rows, k is lowered to the database size (every row
// is returned, sorted). Non-finite inputs are rejected with ValueError.
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <vector>

#include "mssplace/core/dispatch.hpp"
#include "mssplace/core/error.hpp"
#include "mssplace/core/parallel.hpp"
#include "mssplace/core/tensor.hpp"
#include "mssplace/kernels/gemm.hpp"

namespace mssplace::eval {

/// k nearest database rows for each query, nearest first.
struct KnnResult {
  index_t num_queries = 0;
  index_t k = 0;                 ///< neighbours per query (min(requested k, database size))
  std::vector<index_t> indices;  ///< [num_queries * k], row-major: query q's r-th neighbour at q*k + r
  std::vector<float> distances;  ///< squared L2 distances, same layout

  index_t index(index_t q, index_t r) const { return indices[static_cast<std::size_t>(q * k + r)]; }
  float distance(index_t q, index_t r) const { return distances[static_cast<std::size_t>(q * k + r)]; }
};

/// Blocking of the exact search (defaults tuned on the 2-core Zen 4 machine, 512-D).
struct KnnOptions {
  index_t query_block = 384;  ///< query rows per GEMM block (one task; lowered so every thread gets one)
  index_t db_block = 2048;    ///< database rows per GEMM block
};

/// A row-major [rows, dim] matrix of descriptors, not owned.
template <class T>
struct DescriptorView {
  const T* data = nullptr;
  index_t rows = 0;
  index_t dim = 0;
  DescriptorView() = default;
  DescriptorView(const T* d, index_t r, index_t c) : data(d), rows(r), dim(c) {}
  /// A rank-2 tensor [rows, dim] (rank-1 [n] is seen as n rows of dimension 1).
  DescriptorView(const Tensor<T>& t)  // NOLINT: implicit on purpose
      : data(t.data()), rows(t.rank() == 0 ? 1 : t.dim(0)), dim(t.rank() <= 1 ? 1 : t.numel() / std::max<index_t>(1, t.dim(0))) {
    MSSPLACE_CHECK(t.rank() <= 2, ShapeError, "knn: descriptors have shape ", t.shape().str(), ", expected [N, D]");
  }
  const T* row(index_t i) const { return data + i * dim; }
};

namespace detail {

template <class T>
void check_finite(const DescriptorView<T>& v, const char* what) {
  for (index_t i = 0; i < v.rows; ++i)
    for (index_t c = 0; c < v.dim; ++c)
      if (!std::isfinite(v.data[i * v.dim + c]))
        fail<ValueError>("knn: ", what, " row ", i, " has a non-finite value (", v.data[i * v.dim + c], ") in column ",
                         c);
}

/// Sorted bounded list of (distance, index): admits only strictly better candidates.
template <class T>
struct TopK {
  T* dist;
  index_t* idx;
  index_t k;
  index_t size = 0;
  T worst() const { return size < k ? std::numeric_limits<T>::infinity() : dist[k - 1]; }
  void push(T d, index_t i) {
    // Insert after every entry with distance <= d (earlier index wins ties).
    index_t p = std::min(size, k - 1);
    while (p > 0 && dist[p - 1] > d) {
      dist[p] = dist[p - 1];
      idx[p] = idx[p - 1];
      --p;
    }
    dist[p] = d;
    idx[p] = i;
    if (size < k) ++size;
  }
};

}  // namespace detail

/// Exact k-NN of every query row among the database rows (squared L2, ties by lower index).
template <class T>
KnnResult knn_exact(DescriptorView<T> db, DescriptorView<T> queries, index_t k, KnnOptions opt = {}) {
  MSSPLACE_CHECK(k >= 1, ValueError, "knn_exact: k must be >= 1, got ", k);
  MSSPLACE_CHECK(db.rows >= 1, ValueError, "knn_exact: the database is empty");
  MSSPLACE_CHECK(queries.rows == 0 || queries.dim == db.dim, ShapeError, "knn_exact: queries have dimension ",
                 queries.dim, ", database has ", db.dim);
  MSSPLACE_CHECK(opt.query_block >= 1 && opt.db_block >= 1, ValueError, "knn_exact: block sizes must be >= 1");
  detail::check_finite(db, "database");
  detail::check_finite(queries, "query");

  KnnResult res;
  res.num_queries = queries.rows;
  res.k = std::min(k, db.rows);
  const index_t kk = res.k, nq = queries.rows, nd = db.rows, dim = db.dim;
  res.indices.assign(static_cast<std::size_t>(nq * kk), -1);
  res.distances.assign(static_cast<std::size_t>(nq * kk), 0.f);
  if (nq == 0) return res;

  using Mat = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  using CMap = Eigen::Map<const Mat>;
  using Vec = Eigen::Matrix<T, Eigen::Dynamic, 1>;
  const CMap D(db.data, nd, dim), Q(queries.data, nq, dim);
  Vec dn(nd), qn(nq);
  parallel_for(0, nd, [&](index_t i) { dn[i] = D.row(i).squaredNorm(); }, 4096);
  parallel_for(0, nq, [&](index_t i) { qn[i] = Q.row(i).squaredNorm(); }, 4096);

  const index_t nthreads = in_parallel() ? 1 : num_threads();
  const index_t qb = std::max<index_t>(1, std::min(opt.query_block, std::max<index_t>(16, (nq + nthreads - 1) / nthreads)));
  const index_t dbb = std::min(opt.db_block, nd);
  const index_t nblocks = (nq + qb - 1) / qb;
  // Work in T precision; a per-query scratch top-k (T), copied to float at the end.
  std::vector<T> best_d(static_cast<std::size_t>(nq * kk));
  auto run_block = [&](index_t b) {
    const index_t q0 = b * qb, q1 = std::min(nq, q0 + qb), m = q1 - q0;
    Mat G(m, dbb);
    std::vector<detail::TopK<T>> tops;
    tops.reserve(static_cast<std::size_t>(m));
    for (index_t q = q0; q < q1; ++q)
      tops.push_back({best_d.data() + q * kk, res.indices.data() + q * kk, kk});
    for (index_t d0 = 0; d0 < nd; d0 += dbb) {
      const index_t n = std::min(dbb, nd - d0);
      // G[:, :n] = Q[q0:q1] * D[d0:d0+n]^T (OpenBLAS or Eigen; single-threaded inside the pool)
      kernels::gemm(false, true, m, n, dim, T(1), queries.row(q0), dim, db.row(d0), dim, T(0), G.data(),
                        static_cast<index_t>(G.cols()));
      for (index_t r = 0; r < m; ++r) {
        auto& top = tops[static_cast<std::size_t>(r)];
        const T base = qn[q0 + r];
        const T* grow = G.data() + r * G.cols();
        const T* dnp = dn.data() + d0;
        T worst = top.worst();
        for (index_t c = 0; c < n; ++c) {
          const T dist = base + dnp[c] - T(2) * grow[c];
          if (dist < worst) {
            top.push(dist, d0 + c);
            worst = top.worst();
          }
        }
      }
    }
  };
  if (nblocks > 1 && num_threads() > 1 && !in_parallel()) {
#ifdef MSSPLACE_OMP
#pragma omp parallel for schedule(dynamic, 1)
#endif
    for (index_t b = 0; b < nblocks; ++b) dispatch([&] { run_block(b); });  // core/dispatch.hpp
  } else {
    for (index_t b = 0; b < nblocks; ++b) dispatch([&] { run_block(b); });
  }
  for (std::size_t i = 0; i < best_d.size(); ++i) res.distances[i] = static_cast<float>(std::max(best_d[i], T(0)));
  return res;
}

/// Tensor convenience overload: db [N, D], queries [M, D].
template <class T>
KnnResult knn_exact(const Tensor<T>& db, const Tensor<T>& queries, index_t k, KnnOptions opt = {}) {
  return knn_exact(DescriptorView<T>(db), DescriptorView<T>(queries), k, opt);
}

/// The search interface the evaluation uses: any exact or approximate index.
/// search(database, queries, k) -> k nearest (fewer when the database is smaller).
using SearchFn = std::function<KnnResult(DescriptorView<float> db, DescriptorView<float> queries, index_t k)>;

/// Exact search as a SearchFn.
inline SearchFn exact_search(KnnOptions opt = {}) {
  return [opt](DescriptorView<float> db, DescriptorView<float> q, index_t k) { return knn_exact(db, q, k, opt); };
}

/// Fraction of queries whose top-1 (or any of the first n) agree with a reference result.
inline double recall_against(const KnnResult& approx, const KnnResult& exact, index_t n = 1) {
  MSSPLACE_CHECK(approx.num_queries == exact.num_queries, ValueError, "recall_against: ", approx.num_queries,
                 " vs ", exact.num_queries, " queries");
  n = std::min({n, approx.k, exact.k});
  if (exact.num_queries == 0 || n == 0) return 0.0;
  index_t hit = 0;
  for (index_t q = 0; q < exact.num_queries; ++q) {
    // recall@n: share of the exact top-n found among the approximate top-n.
    for (index_t r = 0; r < n; ++r) {
      const index_t want = exact.index(q, r);
      for (index_t s = 0; s < n; ++s)
        if (approx.index(q, s) == want) {
          ++hit;
          break;
        }
    }
  }
  return static_cast<double>(hit) / static_cast<double>(exact.num_queries * n);
}

}  // namespace mssplace::eval
