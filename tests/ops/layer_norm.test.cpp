#include <doctest/doctest.h>

#include <cmath>
#include <mssplace/ops/layer_norm.hpp>

#include "ops/dense_golden.hpp"

using namespace mssplace;
using V = std::vector<Var<double>>;

TEST_SUITE("ops") {
  TEST_CASE("layer_norm forward: zero mean, unit variance rows, then affine") {
    Context<double> ctx;
    auto x = ctx.input(testing::random_tensor({4, 6}, 1, -3, 3));
    auto w = ctx.input(Tensor<double>::full({6}, 1.0));
    auto b = ctx.input(Tensor<double>::full({6}, 0.0));
    const auto y = ops::layer_norm(x, w, b).value();
    for (index_t r = 0; r < 4; ++r) {
      double m = 0, v = 0;
      for (index_t j = 0; j < 6; ++j) m += y.at(r, j) / 6;
      for (index_t j = 0; j < 6; ++j) v += (y.at(r, j) - m) * (y.at(r, j) - m) / 6;
      CHECK(m == doctest::Approx(0.0).epsilon(1e-12).scale(1));
      CHECK(v == doctest::Approx(1.0).epsilon(1e-4));  // var / (var + eps)
    }
    auto w2 = ctx.input(Tensor<double>::full({6}, 2.0));
    auto b2 = ctx.input(Tensor<double>::full({6}, 0.5));
    const auto y2 = ops::layer_norm(x, w2, b2).value();
    for (index_t i = 0; i < y.numel(); ++i) CHECK(y2[i] == doctest::Approx(2 * y[i] + 0.5));
    CHECK_THROWS_AS(ops::layer_norm(x, ctx.input(Tensor<double>({5})), b), ShapeError);
    CHECK_THROWS_AS(ops::layer_norm(x, w, ctx.input(Tensor<double>({6, 1}))), ShapeError);
  }

  TEST_CASE("layer_norm gradients for x, weight and bias (finite differences, double)") {
    for (const Shape& s : {Shape{5}, Shape{3, 7}, Shape{2, 3, 4}, Shape{2, 1, 1}}) {
      CAPTURE(s);
      const index_t D = s[s.rank() - 1];
      testing::expect_gradcheck([](const V& v) { return ops::layer_norm(v[0], v[1], v[2]); },
                                {testing::random_tensor(s, 1, -2, 2), testing::random_tensor({D}, 2, 0.5, 1.5),
                                 testing::random_tensor({D}, 3)});
    }
    GradcheckOptions o;
    o.max_elems = 300;
    testing::expect_gradcheck([](const V& v) { return ops::layer_norm(v[0], v[1], v[2], 1e-3); },
                              {testing::random_tensor({64, 256}, 4, -2, 2), testing::random_tensor({256}, 5, 0.5, 1.5),
                               testing::random_tensor({256}, 6)},
                              o);
  }

  TEST_CASE("layer_norm matches PyTorch (float32 golden)") {
    using testing::FloatVars;
    testing::check_dense_golden("layer_norm", 3, [](const FloatVars& x, const FloatVars&) {
      return FloatVars{ops::layer_norm(x[0], x[1], x[2])};
    });
  }
}
