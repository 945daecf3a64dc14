#include <doctest/doctest.h>

#include <mssplace/data/cloud_batch.hpp>

using namespace mssplace;

TEST_SUITE("data") {
  TEST_CASE("cloud_batch: clouds of a batch become batch-indexed voxel coordinates with unit features") {
    // sample 0: two points in one voxel and a negative one (floors downward); sample 1: one point
    auto a = Tensor<float>::from({3, 3}, {0.011f, 0.012f, 0.0f, 0.019f, 0.015f, 0.005f, -0.001f, 0.0f, 0.0f});
    auto b = Tensor<float>::from({1, 3}, {0.505f, -0.495f, 0.255f});
    auto [coords, feats] = data::quantize_clouds(std::vector<Tensor<float>>{a, b}, 0.01);
    REQUIRE(coords.shape() == Shape{3, 4});
    CHECK(feats.shape() == Shape{3, 1});
    CHECK(feats[0] == 1.0f);
    int rows0 = 0;
    bool neg = false;
    for (index_t r = 0; r < 3; ++r) {
      if (coords[r * 4] == 0) ++rows0;
      if (coords[r * 4] == 0 && coords[r * 4 + 1] == -1) neg = true;
      if (coords[r * 4] == 1) {
        CHECK(coords[r * 4 + 1] == 50);
        CHECK(coords[r * 4 + 2] == -50);
        CHECK(coords[r * 4 + 3] == 25);
      }
    }
    CHECK(rows0 == 2);
    CHECK(neg);
    CHECK_THROWS_AS(data::quantize_clouds(std::vector<Tensor<float>>{Tensor<float>({2, 4})}, 0.01), ShapeError);
  }
}
