#include <doctest/doctest.h>

#include <mssplace/ops/reduce.hpp>

#include "ops/dense_golden.hpp"

using namespace mssplace;
using V = std::vector<Var<double>>;

TEST_SUITE("ops") {
  TEST_CASE("sum and mean over one dim") {
    Context<float> ctx;
    auto x = ctx.input(Tensor<float>::from({2, 3}, {1, 2, 3, 4, 5, 6}));
    CHECK(ops::sum(x, 0).value().to_vector() == std::vector<float>{5, 7, 9});
    CHECK(ops::sum(x, -1).value().to_vector() == std::vector<float>{6, 15});
    CHECK(ops::mean(x, 1).value().to_vector() == std::vector<float>{2, 5});
    CHECK(ops::mean(x, -2).shape() == Shape{3});
    auto v = ctx.input(Tensor<float>::from({3}, {1, 2, 6}));
    CHECK(ops::sum(v, 0).shape() == Shape{});
    CHECK(ops::mean(v, 0).item() == 3.0f);
    CHECK_THROWS_AS(ops::sum(x, 2), ShapeError);
    CHECK_THROWS_AS(ops::mean(x, -3), ShapeError);
    CHECK_THROWS_AS(ops::mean(ctx.input(Tensor<float>({2, 0})), 1), ShapeError);
  }

  TEST_CASE("reduction gradients (finite differences, double)") {
    for (int d : {0, 1, 2, -1, -2}) {
      CAPTURE(d);
      testing::expect_gradcheck([d](const V& v) { return ops::sum(v[0], d); }, {testing::random_tensor({3, 4, 5}, 1)});
      testing::expect_gradcheck([d](const V& v) { return ops::mean(v[0], d); }, {testing::random_tensor({3, 4, 5}, 2)});
    }
    testing::expect_gradcheck([](const V& v) { return ops::mean(v[0], 0); }, {testing::random_tensor({7}, 3)});
    GradcheckOptions o;
    o.max_elems = 200;
    testing::expect_gradcheck([](const V& v) { return ops::mean(v[0], 1); }, {testing::random_tensor({64, 30, 40}, 4)},
                              o);
  }

  TEST_CASE("reductions match PyTorch (float32 golden)") {
    using testing::FloatVars;
    testing::check_dense_golden("sum_1", 1, [](const FloatVars& x, const FloatVars&) { return FloatVars{ops::sum(x[0], 1)}; });
    testing::check_dense_golden("mean_last", 1,
                                [](const FloatVars& x, const FloatVars&) { return FloatVars{ops::mean(x[0], -1)}; });
    testing::check_dense_golden("mean_0", 1, [](const FloatVars& x, const FloatVars&) { return FloatVars{ops::mean(x[0], 0)}; });
  }
}
