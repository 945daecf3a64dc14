#include <doctest/doctest.h>

#include <cmath>
#include <mssplace/layers/conv2d.hpp>

#include "layers/layer_golden.hpp"

using namespace mssplace;

TEST_SUITE("layers") {
  TEST_CASE("Conv2d matches torch nn.Conv2d") {
    Rng rng(1);
    Conv2d<3, 4, double> c3(rng);  // k3, s1, padding -1 -> 1, no bias
    CHECK(c3.opt.padding == 1);
    testing::check_layer_case(c3, "conv3x3", Mode::train);
    Conv2d<3, 4, double> c3s2(rng, {.stride = 2, .bias = true});
    testing::check_layer_case(c3s2, "conv3x3_s2_bias", Mode::train);
    Conv2d<2, 3, double> c7(rng, {.kernel = 7, .stride = 2});
    testing::check_layer_case(c7, "conv7x7_s2", Mode::eval);
  }
  TEST_CASE("Conv2d initialises like PyTorch: U(+-1/sqrt(Cin k k))") {
    Rng rng(2);
    Conv2d<16, 32> c(rng, {.bias = true});
    CHECK(c.weight.shape() == Shape{32, 16, 3, 3});
    testing::check_uniform_init(c.weight.value, 1.0 / std::sqrt(16.0 * 9));
    testing::check_uniform_init(c.bias.value, 1.0 / std::sqrt(16.0 * 9));
    CHECK(testing::state_dict_keys(c) == std::vector<std::string>{"weight", "bias"});
    Conv2d<16, 32> nb(rng, {.kernel = 1});
    CHECK(nb.weight.shape() == Shape{32, 16, 1, 1});
    CHECK(nb.opt.padding == 0);
    CHECK(parameter_count(nb) == 32 * 16);
    CHECK_THROWS_AS((Conv2d<1, 1>(rng, {.kernel = 0})), ValueError);
  }
  TEST_CASE("Conv2d output size follows the floor rule") {
    Rng rng(3);
    Conv2d<3, 8> c(rng, {.kernel = 7, .stride = 2, .padding = 3});
    Context<float> ctx;
    auto y = c.forward(ctx, ctx.input(Tensor<float>({1, 3, 224, 320})));
    CHECK(y.shape() == Shape{1, 8, 112, 160});
    CHECK_THROWS_AS(c.forward(ctx, ctx.input(Tensor<float>({1, 4, 8, 8}))), ShapeError);
  }
}
