#include <doctest/doctest.h>

#include <mssplace/layers/pool2d.hpp>

#include "layers/layer_golden.hpp"

using namespace mssplace;

TEST_SUITE("layers") {
  TEST_CASE("MaxPool2d (3, 2, 1) matches torch") {
    Rng rng(1);
    MaxPool2d<double> pool(rng);
    testing::check_layer_case(pool, "maxpool", Mode::train);
  }
  TEST_CASE("MaxPool2d options") {
    Rng rng(1);
    MaxPool2d<float> pool(rng, {.kernel = 2, .stride = 2, .padding = 0});
    Context<float> ctx;
    auto y = pool.forward(ctx, ctx.input(Tensor<float>::from({1, 1, 2, 4}, {1, 5, 2, 0, 3, 4, 7, 6})));
    CHECK(y.shape() == Shape{1, 1, 1, 2});
    CHECK(y.value().to_vector() == std::vector<float>{5, 7});
  }
}
