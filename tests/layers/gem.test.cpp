#include <doctest/doctest.h>

#include <mssplace/layers/gem.hpp>

#include "layers/layer_golden.hpp"

using namespace mssplace;

TEST_SUITE("layers") {
  TEST_CASE("GeM matches OPR's GeM in torch (clamp, learnable p, its gradient)") {
    Rng rng(1);
    GeM<double> gem(rng);
    CHECK(gem.p.value[0] == 3.0);
    testing::check_layer_case(gem, "gem", Mode::train);
  }
  TEST_CASE("GeM: name p, shape [1], fixed p when not learnt") {
    Rng rng(1);
    GeM<float> gem(rng);
    CHECK(testing::state_dict_keys(gem) == std::vector<std::string>{"p"});
    CHECK(gem.p.shape() == Shape{1});
    CHECK(parameter_count(gem) == 1);
    GeM<float> fixed(rng, {.p = 2.0, .learn_p = false});
    CHECK(parameter_count(fixed) == 0);
    Context<float> ctx;
    auto y = fixed.forward(ctx, ctx.input(Tensor<float>::full({2, 3, 4, 5}, 2.0f)));
    CHECK(y.shape() == Shape{2, 3});
    CHECK(y.value()[0] == doctest::Approx(2.0f));
  }
}
