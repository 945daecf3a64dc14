// Retrieval benchmarks: exact GEMM k-NN (the evaluation's search) and HNSW for large maps.
//   BM_KnnExact/<db>/<queries>/<dim>/<k>   e.g. 25000/3000/512/25 (compare_torch.py row "knn ...")
//   BM_HnswBuild/<db>/<dim>                graph build time (M=16, ef_construction=100)
//   BM_HnswSearch/<db>/<dim>/<ef>          1,000 queries, top 10; counters recall1 / recall10 vs exact
// Data: random Gaussian clusters (1,000 centres in a random 16-D subspace of R^dim, plus a
// little isotropic noise), queries drawn from the same clusters. The 1,000,000 x 256 cases
// take minutes (build) and ~2.5 GiB: run them explicitly, e.g.
//   build/benchmarks/bench_eval --benchmark_filter='Hnsw.*/1000000/'
// smoke-filter: ^BM_(KnnExact/2000/100/64/25|HnswBuild/5000/32|HnswSearch/5000/32/64)(/iterations:1)?/real_time$
#include <benchmark/benchmark.h>

#include "bench_main.hpp"

#include <map>
#include <memory>
#include <mssplace/core/rng.hpp>
#include <mssplace/eval/hnsw.hpp>
#include <mssplace/eval/knn.hpp>

using namespace mssplace;
using namespace mssplace::eval;

namespace {

Tensor<float> clustered(index_t n, index_t d, std::uint64_t seed) {
  constexpr index_t latent = 16, clusters = 1000;
  Rng basis_rng(12345);  // same subspace and centres for database and queries
  std::vector<float> basis(static_cast<std::size_t>(latent * d)), centres(static_cast<std::size_t>(clusters * latent));
  for (auto& b : basis) b = static_cast<float>(basis_rng.normal(0, 1.0 / std::sqrt(double(latent))));
  for (auto& c : centres) c = static_cast<float>(basis_rng.normal(0, 4));
  auto t = Tensor<float>::empty({n, d});
  parallel_for(0, n, [&](index_t i) {
    Rng rng(seed * 1000003 + static_cast<std::uint64_t>(i));
    const index_t c = static_cast<index_t>(rng.below(clusters));
    float z[latent];
    for (index_t l = 0; l < latent; ++l)
      z[l] = centres[static_cast<std::size_t>(c * latent + l)] + static_cast<float>(rng.normal(0, 1));
    float* row = t.data() + i * d;
    for (index_t j = 0; j < d; ++j) {
      float v = static_cast<float>(rng.normal(0, 0.05));
      for (index_t l = 0; l < latent; ++l) v += z[l] * basis[static_cast<std::size_t>(l * d + j)];
      row[j] = v;
    }
  }, 1024);
  return t;
}

// Uniform random descriptors for the exact search (its cost does not depend on the data).
Tensor<float> random_uniform(index_t n, index_t d, std::uint64_t seed) {
  auto t = Tensor<float>::empty({n, d});
  parallel_for(0, n, [&](index_t i) {
    Rng rng(seed * 7919 + static_cast<std::uint64_t>(i));
    for (index_t j = 0; j < d; ++j) t[i * d + j] = static_cast<float>(rng.uniform(-1, 1));
  }, 1024);
  return t;
}

void BM_KnnExact(benchmark::State& st) {
  const index_t nd = st.range(0), nq = st.range(1), dim = st.range(2), k = st.range(3);
  auto db = random_uniform(nd, dim, 1), q = random_uniform(nq, dim, 2);
  for (auto _ : st) {
    auto r = knn_exact(db, q, k);
    benchmark::DoNotOptimize(r.indices.data());
  }
  st.counters["GFLOP/s"] = benchmark::Counter(2.0 * double(nd) * double(nq) * double(dim) * double(st.iterations()),
                                              benchmark::Counter::kIsRate, benchmark::Counter::kIs1000);
}

struct HnswCase {
  Tensor<float> db, q;
  KnnResult exact;
  std::unique_ptr<HnswIndex> index;
};
HnswCase& hnsw_case(index_t nd, index_t dim, bool build_index) {
  static std::map<std::pair<index_t, index_t>, HnswCase> cache;
  auto& c = cache[{nd, dim}];
  if (!c.db.defined()) {
    c.db = clustered(nd, dim, 1);
    c.q = clustered(1000, dim, 2);
  }
  if (build_index && !c.index) c.index = std::make_unique<HnswIndex>(c.db, HnswOptions{.M = 16, .ef_construction = 100});
  if (build_index && c.exact.num_queries == 0) c.exact = knn_exact(c.db, c.q, 10);
  return c;
}

void BM_HnswBuild(benchmark::State& st) {
  auto& c = hnsw_case(st.range(0), st.range(1), false);
  for (auto _ : st) {
    auto index = std::make_unique<HnswIndex>(c.db, HnswOptions{.M = 16, .ef_construction = 100});
    benchmark::DoNotOptimize(index.get());
    if (!c.index) c.index = std::move(index);  // BM_HnswSearch reuses it (a 1M build takes minutes)
  }
  st.counters["points/s"] = benchmark::Counter(double(st.range(0)) * double(st.iterations()), benchmark::Counter::kIsRate);
}

void BM_HnswSearch(benchmark::State& st) {
  auto& c = hnsw_case(st.range(0), st.range(1), true);
  c.index->set_ef_search(static_cast<int>(st.range(2)));
  KnnResult r;
  for (auto _ : st) {
    r = c.index->search(c.q, 10);
    benchmark::DoNotOptimize(r.indices.data());
  }
  st.counters["recall1"] = recall_against(r, c.exact, 1);
  st.counters["recall10"] = recall_against(r, c.exact, 10);
  st.counters["queries/s"] = benchmark::Counter(1000.0 * double(st.iterations()), benchmark::Counter::kIsRate);
}

}  // namespace

BENCHMARK(BM_KnnExact)->Args({2000, 100, 64, 25})->Args({25000, 3000, 512, 25})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_HnswBuild)->Args({5000, 32})->Args({100000, 256})->Args({1000000, 256})->Unit(benchmark::kMillisecond)
    ->UseRealTime()->Iterations(1);
BENCHMARK(BM_HnswSearch)->Args({5000, 32, 64})->Args({100000, 256, 64})->Args({100000, 256, 128})
    ->Args({1000000, 256, 64})->Args({1000000, 256, 128})->Unit(benchmark::kMillisecond)->UseRealTime();

MSSPLACE_BENCHMARK_MAIN();
