#include <doctest/doctest.h>

#include <mssplace/fusion/add.hpp>
#include <mssplace/fusion/concat.hpp>

#include "fusion/fusion_support.hpp"

using namespace mssplace;

TEST_SUITE("fusion") {
  TEST_CASE("Concat and Add against golden values, with gradients") {
    auto g = testing::golden("fusion");
    auto xs = fusion_test::inputs(g, "in4", 3);
    Rng rng(0);
    Concat<double> cat(rng);
    Add<double> add(rng);
    fusion_test::check(cat, xs, g.get<double>("concat.out"));
    fusion_test::check(add, xs, g.get<double>("add.out"));
    CHECK(parameter_count(cat) == 0);
    CHECK(parameter_count(add) == 0);
  }
  TEST_CASE("Concat and Add: one input passes through, shape errors name the input") {
    Context<float> ctx;
    Concat<float> cat;
    Add<float> add;
    auto a = ctx.input(Tensor<float>::from({1, 2}, {1, 2}));
    auto b = ctx.input(Tensor<float>::from({1, 3}, {3, 4, 5}));
    CHECK(cat.forward(ctx, {a}).shape() == Shape{1, 2});
    CHECK(add.forward(ctx, {a}).value().to_vector() == std::vector<float>{1, 2});
    CHECK(cat.forward(ctx, {a, b}).value().to_vector() == std::vector<float>{1, 2, 3, 4, 5});
    CHECK_THROWS_AS(add.forward(ctx, {a, b}), ShapeError);
    CHECK_THROWS_AS(cat.forward(ctx, {}), ShapeError);
    auto c = ctx.input(Tensor<float>(Shape{2, 2}));
    try {
      cat.forward(ctx, {a, c});
      FAIL("expected a ShapeError");
    } catch (const ShapeError& e) {
      CHECK(std::string(e.what()).find("input 1 has shape [2, 2], expected [1, D]") != std::string::npos);
    }
  }
}
