#include <doctest/doctest.h>

#include <mssplace/autograd/gradcheck.hpp>

#include "compose/blocks.hpp"
#include "layers/layer_golden.hpp"

using namespace mssplace;

TEST_SUITE("compose") {
  TEST_CASE("a BasicBlock built from Residual/Sequential/Named matches torchvision's (names, values, grads)") {
    Rng rng(1);
    testing::DownBlock<4, 8, double> block(rng);
    CHECK(testing::state_dict_keys(block) == testing::golden_keys("basic_block"));
    testing::check_layer_case(block, "basic_block", Mode::train, 1e-9);
    static_assert(decltype(block)::in_channels == 4 && decltype(block)::out_channels == 8);
  }
  TEST_CASE("ResNet18 conv1..layer2 as one Sequential has torchvision's state-dict keys and parameter count") {
    using Stem = Sequential<Named<"conv1", Conv2d<3, 64>>, Named<"bn1", BatchNorm2d<64>>, Named<"relu", ReLU<>>,
                           Named<"maxpool", MaxPool2d<>>, Named<"layer1", Repeat<2, testing::IdBlock<64>>>,
                           Named<"layer2", Sequential<testing::DownBlock<64, 128>, testing::IdBlock<128>>>>;
    Rng rng(2);
    Stem stem(rng, {.kernel = 7, .stride = 2}, {}, {}, {}, {}, {});
    CHECK(stem.get<0>().weight.shape() == Shape{64, 3, 7, 7});
    CHECK(testing::state_dict_keys(stem) == testing::golden_keys("resnet18_to_layer2"));
    CHECK(std::to_string(parameter_count(stem)) == testing::layer_golden().metadata.at("count:resnet18_to_layer2"));
    static_assert(Stem::in_channels == 3 && Stem::out_channels == 128);
    Context<float> ctx(Mode::eval);
    auto y = stem.forward(ctx, ctx.input(Tensor<float>({1, 3, 32, 48})));
    CHECK(y.shape() == Shape{1, 128, 4, 6});
  }
  TEST_CASE("Residual gradients pass finite differences (double), through both paths") {
    Rng rng(3);
    // y = relu(lin2(relu(lin1 x)) + x): the identity shortcut adds the input gradient.
    Residual<Sequential<Linear<4, 6, double>, ReLU<double>, Linear<6, 4, double>>> res(rng);
    std::vector<Param<double>*> params;
    for (auto& [n, p] : named_parameters<double>(res)) params.push_back(p);
    auto r = gradcheck([&](Context<double>& ctx, const std::vector<Var<double>>& v) { return res.forward(ctx, v[0]); },
                       {testing::random_tensor({3, 4}, 9)}, params);
    CHECK_MESSAGE(r.ok, r.report);
    CHECK(testing::state_dict_keys(res) == std::vector<std::string>{"0.weight", "0.bias", "2.weight", "2.bias"});
    static_assert(decltype(res)::in_channels == 4 && decltype(res)::out_channels == 4);
  }
  TEST_CASE("DownBlock gradients pass finite differences (double, train-mode BatchNorm)") {
    Rng rng(4);
    testing::DownBlock<2, 3, double> block(rng);
    std::vector<Param<double>*> params;
    for (auto& [n, p] : named_parameters<double>(block))
      if (p->trainable) params.push_back(p);
    GradcheckOptions o;
    o.rtol = 1e-5;  // relu kinks are avoided by the random input only approximately
    auto r = gradcheck([&](Context<double>& ctx, const std::vector<Var<double>>& v) { return block.forward(ctx, v[0]); },
                       {testing::random_tensor({2, 2, 5, 4}, 10)}, params, o);
    CHECK_MESSAGE(r.ok, r.report);
  }
}
