#include <doctest/doctest.h>

#include <mssplace/fusion/gem_fusion.hpp>
#include <mssplace/io/state_dict.hpp>

#include "fusion/fusion_support.hpp"

using namespace mssplace;

TEST_SUITE("fusion") {
  TEST_CASE("GeMFusion against golden values (p = 2.5, negatives clamped), with gradients") {
    auto g = testing::golden("fusion");
    Rng rng(0);
    GeMFusion<double> gem(rng);
    CHECK(gem.p.value[0] == 3.0);  // OPR's initial p
    io::load_state_dict(gem, g, {.prefix = "gem.", .allow_unexpected = true});
    CHECK(gem.p.value[0] == 2.5);
    auto xs = fusion_test::inputs(g, "in4", 3);
    // finite differences away from the clamp kink: shift the inputs positive for the gradient check
    fusion_test::check(gem, xs, g.get<double>("gem.out"));
    std::vector<Tensor<double>> pos;
    for (auto& x : xs) {
      Tensor<double> t = x.clone();
      t.array() = t.array().abs() + 0.1;
      pos.push_back(t);
    }
    auto r = gradcheck([&](Context<double>& c, const std::vector<Var<double>>& v) { return gem.forward(c, v); }, pos,
                       {&gem.p});
    CHECK_MESSAGE(r.ok, r.report);
    CHECK(named_parameters<double>(gem).front().first == "gem.p");
    CHECK(parameter_count(gem) == 1);
  }
}
