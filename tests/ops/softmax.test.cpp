#include <doctest/doctest.h>

#include <cmath>
#include <mssplace/ops/softmax.hpp>

#include "ops/dense_golden.hpp"

using namespace mssplace;
using V = std::vector<Var<double>>;

TEST_SUITE("ops") {
  TEST_CASE("softmax forward: lanes sum to one, stable for large inputs") {
    Context<double> ctx;
    auto x = ctx.input(testing::random_tensor({3, 4, 5}, 11, -3, 3));
    for (int dim : {0, 1, 2, -1, -3}) {
      CAPTURE(dim);
      const auto y = ops::softmax(x, dim).value();
      const int d = dim < 0 ? dim + 3 : dim;
      // Sum along d equals 1 everywhere.
      for (index_t a = 0; a < 3; ++a)
        for (index_t b = 0; b < 4; ++b)
          for (index_t c = 0; c < 5; ++c) {
            index_t idx[3] = {a, b, c};
            if (idx[d] != 0) continue;
            double s = 0;
            for (index_t k = 0; k < x.dim(d); ++k) {
              idx[d] = k;
              s += y.at(idx[0], idx[1], idx[2]);
            }
            CHECK(s == doctest::Approx(1.0).epsilon(1e-12));
          }
    }
    Context<float> cf;
    auto big = cf.input(Tensor<float>::from({1, 3}, {1000.0f, 1001.0f, 1002.0f}));
    const auto y = ops::softmax(big).value();
    const double z = 1 + std::exp(-1.0) + std::exp(-2.0);
    CHECK(y[2] == doctest::Approx(1 / z).epsilon(1e-6));
    CHECK(y[0] == doctest::Approx(std::exp(-2.0) / z).epsilon(1e-5));
    CHECK_THROWS_AS(ops::softmax(big, 2), ShapeError);
    CHECK_THROWS_AS(ops::softmax(big, -3), ShapeError);
  }

  TEST_CASE("softmax gradients (finite differences, double)") {
    testing::expect_gradcheck([](const V& v) { return ops::softmax(v[0]); }, {testing::random_tensor({7}, 1, -2, 2)});
    for (int dim : {0, 1, 2, -1, -2}) {
      CAPTURE(dim);
      testing::expect_gradcheck([dim](const V& v) { return ops::softmax(v[0], dim); },
                                {testing::random_tensor({3, 5, 7}, 2 + dim, -2, 2)});
    }
    // attention-shaped [B, n, n] and a 4-D tensor along a middle dim
    testing::expect_gradcheck([](const V& v) { return ops::softmax(v[0], -1); },
                              {testing::random_tensor({2, 4, 4}, 9, -3, 3)});
    testing::expect_gradcheck([](const V& v) { return ops::softmax(v[0], 2); },
                              {testing::random_tensor({2, 3, 5, 3}, 10, -3, 3)});
  }

  TEST_CASE("softmax matches PyTorch (float32 golden)") {
    using testing::FloatVars;
    testing::check_dense_golden("softmax_last", 1,
                                [](const FloatVars& x, const FloatVars&) { return FloatVars{ops::softmax(x[0], -1)}; });
    testing::check_dense_golden("softmax_mid", 1,
                                [](const FloatVars& x, const FloatVars&) { return FloatVars{ops::softmax(x[0], 1)}; });
    testing::check_dense_golden("softmax_first", 1,
                                [](const FloatVars& x, const FloatVars&) { return FloatVars{ops::softmax(x[0], 0)}; });
  }
}
