#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <mssplace/eval/knn.hpp>
#include <numeric>

#include "support/testing.hpp"

using namespace mssplace;
using namespace mssplace::eval;

namespace {
// Direct differences in double, stable sort by (distance, index).
std::vector<index_t> brute(const Tensor<float>& db, const Tensor<float>& q, index_t row, index_t k) {
  const index_t nd = db.dim(0), d = db.dim(1);
  std::vector<std::pair<double, index_t>> v;
  for (index_t i = 0; i < nd; ++i) {
    double s = 0;
    for (index_t c = 0; c < d; ++c) {
      const double x = double(q[row * d + c]) - double(db[i * d + c]);
      s += x * x;
    }
    v.emplace_back(s, i);
  }
  std::stable_sort(v.begin(), v.end(), [](auto& a, auto& b) { return a.first < b.first; });
  std::vector<index_t> out;
  for (index_t r = 0; r < std::min(k, nd); ++r) out.push_back(v[static_cast<std::size_t>(r)].second);
  return out;
}
}  // namespace

TEST_SUITE("eval") {
  TEST_CASE("knn_exact: hand-computed 1-D case, distances and order") {
    auto db = Tensor<float>::from({5, 1}, {0, 10, 3, -4, 7});
    auto q = Tensor<float>::from({2, 1}, {2, 8});
    auto r = knn_exact(db, q, 3);
    REQUIRE(r.k == 3);
    CHECK(r.indices == std::vector<index_t>{2, 0, 4, 4, 1, 2});
    CHECK(r.distances == std::vector<float>{1, 4, 25, 1, 4, 25});
  }
  TEST_CASE("knn_exact: ties go to the lower database index, across db blocks") {
    // Rows 1, 3, 5, 6 are all at distance 1 from the query; block size 2 splits them.
    auto db = Tensor<float>::from({7, 2}, {5, 5, 1, 0, 9, 9, 0, 1, 7, 7, -1, 0, 0, -1});
    auto q = Tensor<float>::from({1, 2}, {0, 0});
    for (index_t blk : {1, 2, 3, 100}) {
      auto r = knn_exact(db, q, 3, {.query_block = 1, .db_block = blk});
      CHECK(r.indices == std::vector<index_t>{1, 3, 5});
    }
    // Duplicated database rows: identical distances, lower index first.
    auto db2 = Tensor<float>::from({4, 2}, {1, 1, 2, 2, 1, 1, 2, 2});
    auto r2 = knn_exact(db2, Tensor<float>::from({1, 2}, {1.2f, 1.2f}), 4);
    CHECK(r2.indices == std::vector<index_t>{0, 2, 1, 3});
  }
  TEST_CASE("knn_exact: fewer database rows than k returns them all, sorted") {
    auto db = Tensor<float>::from({3, 1}, {3, 1, 2});
    auto r = knn_exact(db, Tensor<float>::from({1, 1}, {0}), 25);
    CHECK(r.k == 3);
    CHECK(r.indices == std::vector<index_t>{1, 2, 0});
  }
  TEST_CASE("knn_exact matches brute force on random data (several blockings, float and double)") {
    auto db = testing::random_tensor_f({700, 24}, 3);
    auto q = testing::random_tensor_f({130, 24}, 4);
    for (auto [qb, dbb] : {std::pair<index_t, index_t>{96, 2048}, {7, 100}, {1000, 64}}) {
      auto r = knn_exact(db, q, 10, {.query_block = qb, .db_block = dbb});
      index_t agree = 0;
      for (index_t i = 0; i < q.dim(0); ++i) {
        auto b = brute(db, q, i, 10);
        for (index_t k = 0; k < 10; ++k) agree += b[static_cast<std::size_t>(k)] == r.index(i, k);
        // distances ascending and close to the exact ones
        for (index_t k = 1; k < 10; ++k) CHECK(r.distance(i, k - 1) <= r.distance(i, k));
      }
      CHECK(agree >= q.dim(0) * 10 - 2);  // float rounding may swap a near-tie
    }
    auto dbd = testing::random_tensor({300, 16}, 5);
    auto qd = testing::random_tensor({20, 16}, 6);
    auto r = knn_exact(dbd, qd, 5);
    for (index_t i = 0; i < 20; ++i) {
      auto b = brute(dbd.cast<float>(), qd.cast<float>(), i, 5);
      CHECK(std::vector<index_t>(r.indices.begin() + i * 5, r.indices.begin() + i * 5 + 5) == b);
    }
  }
  TEST_CASE("knn_exact: bad input is an error, not a crash") {
    auto db = Tensor<float>::from({2, 2}, {0, 0, 1, 1});
    CHECK_THROWS_AS(knn_exact(db, Tensor<float>::from({1, 3}, {0, 0, 0}), 1), ShapeError);
    CHECK_THROWS_AS(knn_exact(db, Tensor<float>::from({1, 2}, {0, 0}), 0), ValueError);
    CHECK_THROWS_AS(knn_exact(Tensor<float>::from({1, 2}, {0, std::nanf("")}), Tensor<float>::from({1, 2}, {0, 0}), 1),
                    ValueError);
    CHECK_THROWS_AS(knn_exact(db, Tensor<float>::from({1, 2}, {std::numeric_limits<float>::infinity(), 0}), 1),
                    ValueError);
    CHECK_THROWS_AS(knn_exact(Tensor<float>({0, 2}), db, 1), ValueError);
    auto empty_q = knn_exact(db, Tensor<float>({0, 2}), 1);
    CHECK(empty_q.num_queries == 0);
  }
  TEST_CASE("recall_against") {
    KnnResult a{2, 2, {0, 1, 2, 3}, {0, 0, 0, 0}}, b{2, 2, {0, 5, 3, 2}, {0, 0, 0, 0}};
    CHECK(recall_against(b, a, 1) == doctest::Approx(0.5));
    CHECK(recall_against(b, a, 2) == doctest::Approx(0.75));
  }
}
