#include <doctest/doctest.h>

#include <mssplace/layers/layer_norm.hpp>

#include "layers/layer_golden.hpp"

using namespace mssplace;

TEST_SUITE("layers") {
  TEST_CASE("LayerNorm matches torch over the last dim of [B, n, D]") {
    Rng rng(1);
    LayerNorm<6, double> ln(rng);
    testing::check_layer_case(ln, "layer_norm", Mode::train);
  }
  TEST_CASE("LayerNorm init and shape check") {
    Rng rng(1);
    LayerNorm<4> ln(rng);
    CHECK(ln.weight.value.to_vector() == std::vector<float>{1, 1, 1, 1});
    CHECK(ln.bias.value.to_vector() == std::vector<float>{0, 0, 0, 0});
    Context<float> ctx;
    CHECK_THROWS_AS(ln.forward(ctx, ctx.input(Tensor<float>({2, 5}))), ShapeError);
  }
}
