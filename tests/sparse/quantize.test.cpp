#include <doctest/doctest.h>

#include <limits>
#include <mssplace/sparse/coordinate_manager.hpp>
#include <mssplace/sparse/quantize.hpp>

#include "support/testing.hpp"

using namespace mssplace;

TEST_SUITE("sparse") {
  TEST_CASE("quantisation floors toward minus infinity, merges duplicates, keeps real features") {
    auto pts = Tensor<float>::from({5, 3}, {-0.005f, 0.015f, 0.0f,   0.004f, -0.0101f, 0.999f,  -0.001f, 0.019f, 0.009f,
                                            -1.0f, 1.0f, -0.5f,      0.0f, 0.0f, 0.0f});
    auto feats = Tensor<float>::from({5, 1}, {1, 2, 3, 4, 5});
    auto q = sparse::quantize<3>(pts, feats, 0.01);
    REQUIRE(q.coords.dim(0) == 4);  // point 2 falls into point 0's voxel (-1, 1, 0)
    CHECK(q.coords.to_vector() == std::vector<std::int32_t>{-1, 1, 0, 0, -2, 99, -100, 100, -50, 0, 0, 0});
    CHECK(q.feats.to_vector() == std::vector<float>{1, 2, 4, 5});
    CHECK(q.source == std::vector<index_t>{0, 1, 3, 4});
    auto [c, f] = sparse::collate<3, float>({q, q});
    CHECK(c.shape() == Shape{8, 4});
    CHECK(c[4 * 4] == 1);
    CHECK(c[4 * 4 + 1] == -1);
  }

  TEST_CASE("bad clouds give clear errors naming the sample") {
    auto f1 = Tensor<float>::full({1, 1}, 1.0f);
    auto nan = Tensor<float>::from({1, 3}, {0.f, std::numeric_limits<float>::quiet_NaN(), 0.f});
    CHECK_THROWS_WITH_AS(sparse::quantize<3>(nan, f1, 0.01, 4), doctest::Contains("sample 4"), ValueError);
    auto inf = Tensor<float>::from({1, 3}, {0.f, std::numeric_limits<float>::infinity(), 0.f});
    CHECK_THROWS_AS(sparse::quantize<3>(inf, f1, 0.01), ValueError);
    auto big = Tensor<float>::from({1, 3}, {1e8f, 0.f, 0.f});
    CHECK_THROWS_WITH_AS(sparse::quantize<3>(big, f1, 0.01, 2), doctest::Contains("overflows"), ValueError);
    CHECK_THROWS_AS(sparse::quantize<3>(Tensor<float>({0, 3}), Tensor<float>({0, 1}), 0.01), ValueError);
    auto badf = Tensor<float>::from({1, 1}, {std::numeric_limits<float>::quiet_NaN()});
    CHECK_THROWS_AS(sparse::quantize<3>(Tensor<float>({1, 3}), badf, 0.01), ValueError);
  }

  TEST_CASE("coordinate manager validates its input") {
    using M = sparse::CoordinateManager<3>;
    CHECK_THROWS_WITH_AS(M(Tensor<std::int32_t>::from({2, 4}, {0, 1, 2, 3, 0, 1, 2, 3})),
                         doctest::Contains("sample 0: duplicate voxel (1, 2, 3)"), ValueError);
    CHECK_THROWS_WITH_AS(M(Tensor<std::int32_t>::from({2, 4}, {0, 1, 2, 3, 2, 1, 2, 3})),
                         doctest::Contains("sample 1 has no points"), ValueError);
    CHECK_THROWS_AS(M(Tensor<std::int32_t>::from({1, 4}, {-1, 1, 2, 3})), ValueError);
    CHECK_THROWS_AS(M(Tensor<std::int32_t>(Shape{0, 4})), ValueError);
    CHECK_THROWS_AS(M(Tensor<std::int32_t>(Shape{3, 3})), ShapeError);
    CHECK_THROWS_AS(M(Tensor<std::int32_t>::from({1, 4}, {0, 1 << 30, 0, 0})), ValueError);
    M ok(Tensor<std::int32_t>::from({3, 4}, {1, -1000, 999, 0, 0, 1000, -1000, 5, 1, 0, 0, 0}));
    CHECK(ok.batch_size() == 2);
    CHECK(ok.map(1).find(std::array<std::int32_t, 4>{0, 1000, -1000, 5}) == 1);
  }
}
