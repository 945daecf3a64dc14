#include <doctest/doctest.h>

#include <mssplace/fusion/mlp_fusion.hpp>
#include <mssplace/io/state_dict.hpp>

#include "fusion/fusion_support.hpp"

using namespace mssplace;

TEST_SUITE("fusion") {
  TEST_CASE("MLP fusion (full and half) against golden values, with gradients") {
    auto g = testing::golden("fusion");
    auto xs = fusion_test::inputs(g, "in8", 2);
    Rng rng(0);
    MLPFusionFull<16, double> full(rng);
    MLPFusionHalf<16, double> half(rng);
    io::load_state_dict(full, g, {.prefix = "mlp_full.", .allow_unexpected = true});
    io::load_state_dict(half, g, {.prefix = "mlp_half.", .allow_unexpected = true});
    std::vector<std::string> names;
    for (auto& [n, p] : named_parameters<double>(half)) names.push_back(n);
    CHECK(names == std::vector<std::string>{"1.fc1.weight", "1.fc1.bias", "1.fc2.weight", "1.fc2.bias"});
    CHECK(half.mlp.fc2.weight.shape() == Shape{8, 16});
    std::vector<Param<double>*> params;
    for (auto& [n, p] : named_parameters<double>(full)) params.push_back(p);
    fusion_test::check(full, xs, g.get<double>("mlp_full.out"), params);
    fusion_test::check(half, xs, g.get<double>("mlp_half.out"));
    // MSSPlace's sizes: two 256-D cameras -> 512 -> 512 (full) or 256 (half)
    MLPFusionHalf<512> mss(rng);
    CHECK(parameter_count(mss) == 512 * 512 + 512 + 512 * 256 + 256);
    Context<float> ctx;
    auto a = ctx.input(Tensor<float>(Shape{1, 256}));
    CHECK(mss.forward(ctx, {a, a}).shape() == Shape{1, 256});
    CHECK_THROWS_AS(mss.forward(ctx, {a}), ShapeError);  // 256 features, 512 expected
  }
}
