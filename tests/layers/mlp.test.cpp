#include <doctest/doctest.h>

#include <mssplace/layers/mlp.hpp>

#include "layers/layer_golden.hpp"

using namespace mssplace;

TEST_SUITE("layers") {
  TEST_CASE("MLP matches OPR's MLP in torch (eval: dropout off) with OPR's state-dict names") {
    Rng rng(1);
    MLP<6, 6, 4, double> mlp(rng, {.drop = 0.5});
    CHECK(testing::state_dict_keys(mlp) == testing::golden_keys("mlp"));
    testing::check_layer_case(mlp, "mlp", Mode::eval);
  }
  TEST_CASE("MLP parameter count (MSSPlace text MLP 512 -> 512 -> 256)") {
    Rng rng(1);
    MLP<512, 512, 256> mlp(rng, {.drop = 0.5});
    CHECK(parameter_count(mlp) == 393984);  // mssplace-reference.md section 1.4
    static_assert(decltype(mlp)::in_channels == 512 && decltype(mlp)::out_channels == 256);
  }
  TEST_CASE("MLP dropout is active in train mode only") {
    Rng rng(1);
    MLP<8, 8, 8> mlp(rng, {.drop = 0.5});
    auto x = testing::random_tensor_f({16, 8}, 3);
    Context<float> eval(Mode::eval), train(Mode::train, 5);
    auto ye = mlp.forward(eval, eval.input(x));
    auto yt = mlp.forward(train, train.input(x));
    index_t zeros = 0;
    for (index_t i = 0; i < yt.value().numel(); ++i) zeros += yt.value()[i] == 0.0f;
    CHECK(zeros > 16);  // about half of 128 dropped by drop2
    for (index_t i = 0; i < ye.value().numel(); ++i) CHECK(ye.value()[i] != 0.0f);
    MLP<8, 4, 2> relu_mlp(rng, {.act = Activation::relu, .bias = false});
    CHECK(testing::state_dict_keys(relu_mlp) == std::vector<std::string>{"fc1.weight", "fc2.weight"});
  }
}
