#pragma once
// Approximate k-NN for very large maps: an HNSW graph (Debian libhnswlib-dev,
// header-only hnswlib 0.6) behind the same interface as knn_exact: squared L2
// distances, nearest first, ties by lower database index, k lowered to the
// database size. Points are inserted and queried from the one OpenMP pool
// (hnswlib's addPoint and searchKnn are thread-safe). The graph is random
// (seeded) and the parallel insertion order varies, so results are approximate
// and may vary slightly between runs with more than one thread; measure recall
// against knn_exact (tests/eval/hnsw.test.cpp, benchmarks/bench_eval.cpp).
// NOTE: include this header from one translation unit only: Debian's hnswlib
// (0.6/0.7) defines its SIMD distance-function pointers as non-inline globals,
// so two TUs that include it fail to link (duplicate symbols). For that reason
// it is not part of the mssplace/eval.hpp and mssplace/mssplace.hpp umbrellas.
// hnswlib is an optional dependency of the package: link mssplace::hnswlib (defined,
// with MSSPLACE_HAS_HNSWLIB=1, where CMake found it) in the program that includes this.
#if !__has_include(<hnswlib/hnswlib.h>)
#error "mssplace/eval/hnsw.hpp needs hnswlib (Debian libhnswlib-dev): install it and link mssplace::hnswlib"
#endif
#include <hnswlib/hnswlib.h>

#include <algorithm>
#include <memory>
#include <utility>
#include <vector>

#include "mssplace/eval/knn.hpp"

namespace mssplace::eval {

struct HnswOptions {
  int M = 16;                   ///< graph degree (hnswlib M)
  int ef_construction = 200;    ///< candidate list while building
  int ef_search = 64;           ///< candidate list while searching (raised to k when smaller)
  std::uint64_t seed = 100;     ///< level generator seed
};

class HnswIndex {
 public:
  HnswIndex() = default;
  /// Builds the graph over db [N, D] (copied into the index).
  explicit HnswIndex(DescriptorView<float> db, HnswOptions opt = {}) : opt_(opt) { build(db); }

  void build(DescriptorView<float> db) {
    MSSPLACE_CHECK(db.rows >= 1, ValueError, "HnswIndex: the database is empty");
    MSSPLACE_CHECK(opt_.M >= 2 && opt_.ef_construction >= 1 && opt_.ef_search >= 1, ValueError,
                   "HnswIndex: M must be >= 2 and ef >= 1 (M=", opt_.M, ", ef_construction=", opt_.ef_construction,
                   ", ef_search=", opt_.ef_search, ")");
    detail::check_finite(db, "database");
    dim_ = db.dim;
    rows_ = db.rows;
    space_ = std::make_unique<hnswlib::L2Space>(static_cast<std::size_t>(dim_));
    graph_ = std::make_unique<hnswlib::HierarchicalNSW<float>>(
        space_.get(), static_cast<std::size_t>(rows_), static_cast<std::size_t>(opt_.M),
        static_cast<std::size_t>(opt_.ef_construction), static_cast<std::size_t>(opt_.seed));
    // The first point alone (entry point), then the rest in parallel.
    graph_->addPoint(db.row(0), 0);
    parallel_for(1, rows_, [&](index_t i) { graph_->addPoint(db.row(i), static_cast<hnswlib::labeltype>(i)); }, 256);
  }

  index_t size() const { return rows_; }
  index_t dim() const { return dim_; }
  const HnswOptions& options() const { return opt_; }
  void set_ef_search(int ef) {
    MSSPLACE_CHECK(ef >= 1, ValueError, "HnswIndex: ef_search must be >= 1, got ", ef);
    opt_.ef_search = ef;
  }

  /// Approximate k nearest of each query [M, D].
  KnnResult search(DescriptorView<float> queries, index_t k) const {
    MSSPLACE_CHECK(graph_, ValueError, "HnswIndex::search: the index has not been built");
    MSSPLACE_CHECK(k >= 1, ValueError, "HnswIndex::search: k must be >= 1, got ", k);
    MSSPLACE_CHECK(queries.rows == 0 || queries.dim == dim_, ShapeError, "HnswIndex::search: queries have dimension ",
                   queries.dim, ", index has ", dim_);
    detail::check_finite(queries, "query");
    KnnResult res;
    res.num_queries = queries.rows;
    res.k = std::min(k, rows_);
    const index_t kk = res.k;
    res.indices.assign(static_cast<std::size_t>(queries.rows * kk), -1);
    res.distances.assign(static_cast<std::size_t>(queries.rows * kk), 0.f);
    graph_->setEf(static_cast<std::size_t>(std::max<index_t>(opt_.ef_search, kk)));
    parallel_for(0, queries.rows, [&](index_t q) {
      auto pq = graph_->searchKnn(queries.row(q), static_cast<std::size_t>(kk));
      std::vector<std::pair<float, index_t>> found;
      found.reserve(pq.size());
      while (!pq.empty()) {
        found.emplace_back(pq.top().first, static_cast<index_t>(pq.top().second));
        pq.pop();
      }
      std::sort(found.begin(), found.end());  // (distance, index): ties by lower index
      for (std::size_t r = 0; r < found.size() && static_cast<index_t>(r) < kk; ++r) {
        res.indices[static_cast<std::size_t>(q * kk) + r] = found[r].second;
        res.distances[static_cast<std::size_t>(q * kk) + r] = found[r].first;
      }
    }, 16);
    return res;
  }

 private:
  HnswOptions opt_;
  index_t dim_ = 0, rows_ = 0;
  std::unique_ptr<hnswlib::L2Space> space_;
  std::unique_ptr<hnswlib::HierarchicalNSW<float>> graph_;
};

/// HNSW as a SearchFn (builds one graph per database; for maps too large for exact search).
inline SearchFn hnsw_search(HnswOptions opt = {}) {
  return [opt](DescriptorView<float> db, DescriptorView<float> q, index_t k) {
    return HnswIndex(db, opt).search(q, k);
  };
}

}  // namespace mssplace::eval
