#include <doctest/doctest.h>

#include <cmath>
#include <mssplace/layers/linear.hpp>

#include "layers/layer_golden.hpp"

using namespace mssplace;

TEST_SUITE("layers") {
  TEST_CASE("Linear matches torch nn.Linear (forward, input and parameter gradients)") {
    Rng rng(1);
    Linear<5, 3, double> lin(rng);
    testing::check_layer_case(lin, "linear", Mode::train);
    Linear<5, 3, double> nobias(rng, {.bias = false});
    testing::check_layer_case(nobias, "linear_nobias", Mode::train);
    CHECK(testing::state_dict_keys(nobias) == std::vector<std::string>{"weight"});
  }
  TEST_CASE("Linear initialises like PyTorch: U(+-1/sqrt(in))") {
    Rng rng(2);
    Linear<64, 128> lin(rng);
    CHECK(lin.weight.shape() == Shape{128, 64});
    CHECK(lin.bias.shape() == Shape{128});
    testing::check_uniform_init(lin.weight.value, 1.0 / std::sqrt(64.0));
    testing::check_uniform_init(lin.bias.value, 1.0 / std::sqrt(64.0));
    CHECK(parameter_count(lin) == 64 * 128 + 128);
    Rng a(3), b(3);
    CHECK(Linear<4, 4>(a).weight.value.to_vector() == Linear<4, 4>(b).weight.value.to_vector());
  }
  TEST_CASE("Linear rejects a wrong feature count") {
    Rng rng(4);
    Linear<5, 3> lin(rng);
    Context<float> ctx;
    CHECK_THROWS_AS(lin.forward(ctx, ctx.input(Tensor<float>({2, 4}))), ShapeError);
    CHECK_THROWS_AS(lin.forward(ctx, ctx.input(Tensor<float>({2, 3, 4}))), ShapeError);
  }
  TEST_CASE("Linear on [B, n, In] acts on the last dimension (like nn.Linear), gradients included") {
    Rng rng(5);
    Linear<5, 3, double> lin(rng);
    auto x3 = testing::random_tensor({2, 4, 5}, 6);
    Context<double> ctx(Mode::train);
    auto a = ctx.input(x3, true);
    auto y3 = lin.forward(ctx, a);
    CHECK(y3.shape() == Shape{2, 4, 3});
    auto y2 = lin.forward(ctx, ctx.input(x3.reshape({8, 5})));
    CHECK(y3.value().to_vector() == y2.value().to_vector());
    ctx.backward(y3);
    CHECK(a.grad().shape() == Shape{2, 4, 5});
    CHECK(a.grad().array().abs().sum() > 0);
  }
}
