#include <doctest/doctest.h>

#include <cmath>
#include <mssplace/ops/normalize.hpp>

#include "ops/dense_golden.hpp"

using namespace mssplace;
using V = std::vector<Var<double>>;

TEST_SUITE("ops") {
  TEST_CASE("l2_normalize forward: unit lanes along any dim, x / ||x|| exactly, eps clamp") {
    Context<double> ctx;
    const auto xt = testing::random_tensor({3, 4, 5}, 21);
    auto x = ctx.input(xt);
    for (int dim : {0, 1, 2, -1}) {
      CAPTURE(dim);
      const int d = dim < 0 ? dim + 3 : dim;
      const auto y = ops::l2_normalize(x, dim).value();
      for (index_t a = 0; a < 3; ++a)
        for (index_t b = 0; b < 4; ++b)
          for (index_t c = 0; c < 5; ++c) {
            index_t idx[3] = {a, b, c};
            if (idx[d] != 0) continue;
            double ss = 0;
            for (index_t k = 0; k < x.dim(d); ++k) idx[d] = k, ss += xt.at(idx[0], idx[1], idx[2]) * xt.at(idx[0], idx[1], idx[2]);
            for (index_t k = 0; k < x.dim(d); ++k) {
              idx[d] = k;
              CHECK(y.at(idx[0], idx[1], idx[2]) == doctest::Approx(xt.at(idx[0], idx[1], idx[2]) / std::sqrt(ss)).epsilon(1e-14));
            }
          }
    }
    // a zero lane stays zero (divided by eps, like torch), and its gradient is g / eps
    Context<double> c2;
    auto z = c2.input(Tensor<double>::from({2, 2}, {0, 0, 3, 4}), true);
    auto y = ops::l2_normalize(z, 1, 1e-3);
    CHECK(y.value().to_vector() == std::vector<double>{0, 0, 0.6, 0.8});
    c2.backward(y, Tensor<double>::from({2, 2}, {1, 2, 1, 0}));
    CHECK(z.grad().at(0, 0) == doctest::Approx(1e3));
    CHECK(z.grad().at(0, 1) == doctest::Approx(2e3));
    // lane (3, 4): (g - y (y.g)) / 5 with g = (1, 0), y.g = 0.6
    CHECK(z.grad().at(1, 0) == doctest::Approx((1 - 0.6 * 0.6) / 5));
    CHECK(z.grad().at(1, 1) == doctest::Approx((0 - 0.8 * 0.6) / 5));
    CHECK_THROWS_AS(ops::l2_normalize(x, 3), ShapeError);
    CHECK_THROWS_AS(ops::l2_normalize(x, 1, 0.0), ValueError);
  }

  TEST_CASE("l2_normalize gradients (finite differences, double)") {
    for (int dim : {0, 1, 2, -1}) {
      CAPTURE(dim);
      testing::expect_gradcheck([dim](const V& v) { return ops::l2_normalize(v[0], dim); },
                                {testing::random_tensor({3, 4, 5}, 30 + dim)});
    }
    testing::expect_gradcheck([](const V& v) { return ops::l2_normalize(v[0], 1); },
                              {testing::random_tensor({2, 6, 3, 2}, 41)});
  }
}
