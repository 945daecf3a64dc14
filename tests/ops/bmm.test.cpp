#include <doctest/doctest.h>

#include <mssplace/ops/bmm.hpp>

#include "ops/dense_golden.hpp"

using namespace mssplace;
using V = std::vector<Var<double>>;

TEST_SUITE("ops") {
  TEST_CASE("bmm forward equals per-item matmul") {
    Context<double> ctx;
    const auto at = testing::random_tensor({3, 4, 5}, 1), bt = testing::random_tensor({3, 5, 2}, 2);
    const auto y = ops::bmm(ctx.input(at), ctx.input(bt)).value();
    REQUIRE(y.shape() == Shape{3, 4, 2});
    for (index_t i = 0; i < 3; ++i)
      for (index_t m = 0; m < 4; ++m)
        for (index_t n = 0; n < 2; ++n) {
          double s = 0;
          for (index_t k = 0; k < 5; ++k) s += at.at(i, m, k) * bt.at(i, k, n);
          CHECK(y.at(i, m, n) == doctest::Approx(s).epsilon(1e-13));
        }
    auto a = ctx.input(Tensor<double>({3, 4, 5}));
    CHECK_THROWS_AS(ops::bmm(a, ctx.input(Tensor<double>({3, 4, 2}))), ShapeError);
    CHECK_THROWS_AS(ops::bmm(a, ctx.input(Tensor<double>({2, 5, 2}))), ShapeError);
    CHECK_THROWS_AS(ops::bmm(a, ctx.input(Tensor<double>({5, 2}))), ShapeError);
  }

  TEST_CASE("bmm gradients (finite differences, double)") {
    for (auto [B, M, K, N] : std::vector<std::array<index_t, 4>>{{1, 1, 1, 1}, {3, 4, 5, 2}, {2, 7, 3, 5}, {5, 1, 6, 1}}) {
      CAPTURE(B);
      CAPTURE(M);
      testing::expect_gradcheck([](const V& v) { return ops::bmm(v[0], v[1]); },
                                {testing::random_tensor({B, M, K}, 1), testing::random_tensor({B, K, N}, 2)});
    }
    // a batch big enough for the parallel split
    GradcheckOptions o;
    o.max_elems = 200;
    o.eps = 1e-4;  // bmm is linear in each operand: central differences are exact, a larger step cuts roundoff
    testing::expect_gradcheck([](const V& v) { return ops::bmm(v[0], v[1]); },
                              {testing::random_tensor({16, 32, 24}, 3), testing::random_tensor({16, 24, 20}, 4)}, o);
    // a value used as both operands (attention's Q K^T with Q = K)
    testing::expect_gradcheck([](const V& v) { return ops::bmm(v[0], v[0]); }, {testing::random_tensor({2, 3, 3}, 5)});
  }

  TEST_CASE("bmm matches PyTorch (float32 golden)") {
    using testing::FloatVars;
    testing::check_dense_golden("bmm", 2, [](const FloatVars& x, const FloatVars&) { return FloatVars{ops::bmm(x[0], x[1])}; });
  }
}
