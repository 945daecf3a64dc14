#include <doctest/doctest.h>

#include <mssplace/layers/self_attention.hpp>

#include "layers/layer_golden.hpp"

using namespace mssplace;

TEST_SUITE("layers") {
  TEST_CASE("SelfAttention (single head, bias-free: OPR's fusion) matches torch") {
    Rng rng(1);
    SelfAttention<8, 1, double> sa(rng);
    CHECK(testing::state_dict_keys(sa) == testing::golden_keys("self_attention"));
    testing::check_layer_case(sa, "self_attention", Mode::train);
  }
  TEST_CASE("SelfAttention with 2 heads and biases matches the torch reference") {
    Rng rng(1);
    SelfAttention<8, 2, double> sa(rng, {.bias = true});
    testing::check_layer_case(sa, "self_attention_h2", Mode::train);
  }
  TEST_CASE("SelfAttention shape check") {
    Rng rng(1);
    SelfAttention<8> sa(rng);
    Context<float> ctx;
    CHECK_THROWS_AS(sa.forward(ctx, ctx.input(Tensor<float>({2, 8}))), ShapeError);
    CHECK_THROWS_AS(sa.forward(ctx, ctx.input(Tensor<float>({2, 3, 6}))), ShapeError);
  }
}
