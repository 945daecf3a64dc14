#include <doctest/doctest.h>

#include <mssplace/layers/batch_norm.hpp>

#include "layers/layer_golden.hpp"

using namespace mssplace;

TEST_SUITE("layers") {
  TEST_CASE("BatchNorm2d matches torch in train mode (batch stats, running update) and eval mode") {
    Rng rng(1);
    BatchNorm2d<4, double> train(rng);
    testing::check_layer_case(train, "bn2d_train", Mode::train);
    CHECK(train.num_batches_tracked.value[0] == 1.0);
    BatchNorm2d<4, double> eval(rng);
    testing::check_layer_case(eval, "bn2d_eval", Mode::eval);
    CHECK(eval.num_batches_tracked.value[0] == 0.0);
  }
  TEST_CASE("BatchNorm1d matches torch (momentum 0.2, eps 1e-3 options, eval)") {
    Rng rng(1);
    BatchNorm1d<6, double> train(rng, {.momentum = 0.2, .eps = 1e-3});
    testing::check_layer_case(train, "bn1d_train", Mode::train);
    BatchNorm1d<6, double> eval(rng);
    testing::check_layer_case(eval, "bn1d_eval", Mode::eval);
  }
  TEST_CASE("BatchNorm initial values, names and buffers") {
    Rng rng(2);
    BatchNorm2d<3> bn(rng);
    CHECK(bn.weight.value.to_vector() == std::vector<float>{1, 1, 1});
    CHECK(bn.bias.value.to_vector() == std::vector<float>{0, 0, 0});
    CHECK(bn.running_mean.value.to_vector() == std::vector<float>{0, 0, 0});
    CHECK(bn.running_var.value.to_vector() == std::vector<float>{1, 1, 1});
    CHECK(testing::state_dict_keys(bn) ==
          std::vector<std::string>{"weight", "bias", "running_mean", "running_var", "num_batches_tracked"});
    CHECK(parameter_count(bn) == 6);  // buffers are not parameters
    CHECK_FALSE(bn.running_mean.trainable);
    Context<float> ctx(Mode::train);
    CHECK_THROWS_AS(bn.forward(ctx, ctx.input(Tensor<float>({2, 3}))), ShapeError);  // 2d wants rank 4
    BatchNorm1d<3> bn1(rng);
    CHECK_THROWS_AS(bn1.forward(ctx, ctx.input(Tensor<float>({2, 3, 4, 4}))), ShapeError);
  }
}
