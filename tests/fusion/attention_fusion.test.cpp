#include <doctest/doctest.h>

#include <mssplace/fusion/attention_fusion.hpp>
#include <mssplace/io/state_dict.hpp>

#include "fusion/fusion_support.hpp"

using namespace mssplace;

TEST_SUITE("fusion") {
  TEST_CASE("self-attention fusion + Add / + Concat against golden values, with gradients") {
    auto g = testing::golden("fusion");
    auto xs = fusion_test::inputs(g, "sa_in", 3);
    Rng rng(0);
    SelfAttentionFusion<8, Add<double>> sa_add(rng);
    SelfAttentionFusion<8, Concat<double>> sa_cat(rng);
    io::load_state_dict(sa_add, g, {.prefix = "sa_add.", .allow_unexpected = true});
    io::load_state_dict(sa_cat, g, {.prefix = "sa_concat.", .allow_unexpected = true});
    std::vector<std::string> names;
    for (auto& [n, p] : named_parameters<double>(sa_add)) names.push_back(n);
    CHECK(names == std::vector<std::string>{"0.to_v.weight", "0.to_k.weight", "0.to_q.weight"});
    std::vector<Param<double>*> params;
    for (auto& [n, p] : named_parameters<double>(sa_add)) params.push_back(p);
    fusion_test::check(sa_add, xs, g.get<double>("sa_add.out"), params);
    fusion_test::check(sa_cat, xs, g.get<double>("sa_concat.out"));
    // MSSPlace's size: embed 256, three bias-free 256 x 256 projections
    SelfAttentionFusion<256> mss(rng);
    CHECK(parameter_count(mss) == 3 * 256 * 256);
    Context<float> ctx;
    auto a = ctx.input(Tensor<float>(Shape{2, 128}));
    CHECK_THROWS_AS(mss.forward(ctx, {a, a}), ShapeError);
  }
}
