#include <doctest/doctest.h>

#include <mssplace/eval/hnsw.hpp>

#include "support/testing.hpp"

using namespace mssplace;
using namespace mssplace::eval;

namespace {
// Gaussian clusters in a random 8-D subspace of R^d: low intrinsic dimension, like real
// descriptors (isotropic 64-D noise has no usable neighbourhood structure for any index).
Tensor<float> clustered(index_t n, index_t d, index_t clusters, std::uint64_t seed) {
  constexpr index_t latent = 8;
  Rng basis_rng(99);  // the same subspace for database and queries
  std::vector<float> basis(static_cast<std::size_t>(latent * d));
  for (auto& b : basis) b = static_cast<float>(basis_rng.normal(0, 1));
  std::vector<float> centres(static_cast<std::size_t>(clusters * latent));
  for (auto& c : centres) c = static_cast<float>(basis_rng.normal(0, 3));
  Rng rng(seed);
  auto t = Tensor<float>::zeros({n, d});
  for (index_t i = 0; i < n; ++i) {
    const index_t c = static_cast<index_t>(rng.below(static_cast<std::uint64_t>(clusters)));
    for (index_t l = 0; l < latent; ++l) {
      const float z = centres[static_cast<std::size_t>(c * latent + l)] + static_cast<float>(rng.normal(0, 1));
      for (index_t j = 0; j < d; ++j) t[i * d + j] += z * basis[static_cast<std::size_t>(l * d + j)];
    }
  }
  return t;
}
}  // namespace

TEST_SUITE("eval") {
  TEST_CASE("HNSW recall against exact search (20,000 x 64 clustered, 500 queries)") {
    auto db = clustered(20000, 64, 50, 1);
    auto q = clustered(500, 64, 50, 2);
    auto exact = knn_exact(db, q, 10);
    HnswIndex index(db, {.M = 16, .ef_construction = 100, .ef_search = 64});
    auto approx = index.search(q, 10);
    const double r1 = recall_against(approx, exact, 1), r10 = recall_against(approx, exact, 10);
    MESSAGE("HNSW M=16 efC=100 ef=64: recall@1 " << r1 << ", recall@10 " << r10);
    CHECK(r1 >= 0.95);
    CHECK(r10 >= 0.90);
    // Same interface: sorted ascending, squared L2 like knn_exact.
    for (index_t i = 0; i < 500; ++i)
      for (index_t r = 1; r < 10; ++r) CHECK(approx.distance(i, r - 1) <= approx.distance(i, r));
    for (index_t i = 0; i < 500; ++i)
      if (approx.index(i, 0) == exact.index(i, 0))
        CHECK(approx.distance(i, 0) == doctest::Approx(exact.distance(i, 0)).epsilon(1e-3));
    index.set_ef_search(256);
    CHECK(recall_against(index.search(q, 10), exact, 1) >= r1 - 1e-9);
  }
  TEST_CASE("HNSW: small database, k larger than the database, bad input") {
    auto db = Tensor<float>::from({3, 2}, {0, 0, 5, 5, 1, 1});
    HnswIndex index(db);
    auto r = index.search(Tensor<float>::from({1, 2}, {0.9f, 0.9f}), 25);
    CHECK(r.k == 3);
    CHECK(r.indices == std::vector<index_t>{2, 0, 1});
    CHECK_THROWS_AS(index.search(Tensor<float>::from({1, 3}, {0, 0, 0}), 1), ShapeError);
    CHECK_THROWS_AS(HnswIndex(Tensor<float>::from({1, 2}, {std::nanf(""), 0})), ValueError);
    CHECK_THROWS_AS(HnswIndex().search(db, 1), ValueError);
    auto fn = hnsw_search();
    CHECK(fn(db, db, 1).indices == std::vector<index_t>{0, 1, 2});
  }
}
